"""Sweeps of the objects geometry (issue 18): the axes ``n_objects``, ``layout`` and
``objective``.

Each stored point must equal an independent ``run_montecarlo`` of the scenario written out
here (not built by the sweep code): the served object's statistics under the usual names and
the objective's aggregate. Bad objects axes are refused with one line before anything is
written. Tiny runs of the ``fixed-angle`` policy (compiled for the objects and plane
geometries by other tests too; the ``proposed`` objects design is slow).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uavisac.params import ParameterError
from uavisac.sweep import open_sweep, parse_spec, run_sweep

_SCRIPT = Path(sys.executable).with_name("uavisac")
UAVISAC = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "uavisac"]

TRIALS, SLOTS, SEED = 16, 4, 5


def _obj(x, y, vx, vy):
    return {"x_m": x, "y_m": y, "vx_mps": vx, "vy_mps": vy}


def _default_objects(n):
    """docs/objects.md's default layout, written out independently of default_layout."""
    out = [_obj(0.0, 0.0, 10.0, 0.0)]
    for k in range(1, n):
        a = 2 * math.pi * k / n
        turn = 1.0 if k % 2 else -1.0  # alternately counter-clockwise and clockwise
        out.append(_obj(40 * math.cos(a), 40 * math.sin(a), -8 * turn * math.sin(a),
                        8 * turn * math.cos(a)))
    return out


#: docs/objects.md's and benchmarks/objects_gains.py's three-object layouts.
CROSSING = [_obj(0.0, 0.0, 10.0, 0.0), _obj(-10.0, 40.0, 10.0, 0.0),
            _obj(10.0, -30.0, 0.0, 12.0)]
RANGES = [_obj(0.0, 0.0, 10.0, 0.0), _obj(25.0, 10.0, 10.0, 0.0),
          _obj(30.0, -45.0, 10.0, 0.0)]


@pytest.fixture(scope="module")
def cluster():
    """One worker process on one thread; the objects engine compiled (cached) first."""
    from distributed import Client, LocalCluster

    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.simulation.scenario import Scenario

    def warm():
        run_montecarlo(None, Scenario(geometry="objects", slots=1), "fixed-angle", trials=1,
                       threads=1)

    warm()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=50,
                      scheduler_kwargs={"dashboard": False,
                                        "dashboard_address": "127.0.0.1:0"}) as c, \
            Client(c) as client:
        client.run(warm)
        yield client


def _reference(objects, objective):
    from uavisac.engine.montecarlo import objects_stats, run_montecarlo
    from uavisac.params import SystemParams
    from uavisac.simulation.scenario import Scenario

    sc = Scenario(geometry="objects", slots=SLOTS, objects=tuple(objects), objective=objective)
    return objects_stats(run_montecarlo(SystemParams(), sc, "fixed-angle", None, trials=TRIALS,
                                        seed=SEED))


def test_layout_registry_matches_the_documented_layouts():
    from uavisac.simulation.objects_loop import LAYOUTS, OBJECT_KEYS, layout

    assert set(LAYOUTS) == {"default", "ranges", "crossing"}
    for name, want in (("crossing", CROSSING), ("ranges", RANGES),
                       ("default", _default_objects(5))):
        got = layout(name, len(want))
        assert len(got) == len(want)
        for g, w in zip(got, want, strict=True):
            row = dict(zip(OBJECT_KEYS, g, strict=True))
            np.testing.assert_allclose([row[k] for k in w], list(w.values()), atol=1e-12)
            assert row["weight"] == 1.0 and row["turn_rate_dps"] == 0.0


def test_objects_sweep_points_equal_the_engine(cluster, tmp_path):
    """n_objects × objective: every point is run_montecarlo of its scenario (bit for bit):
    the served object's statistics and the objective's aggregate."""
    spec = parse_spec({"trials": TRIALS, "slots": SLOTS, "seed": SEED, "geometry": "objects",
                       "grid": {"n_objects": [1, 3], "objective": ["sum", "max"],
                                "policy": ["fixed-angle"]}})
    store = tmp_path / "o.zarr"
    report = run_sweep(spec, store, client=cluster)
    assert report.computed == 4
    ds = open_sweep(store)
    assert list(ds["n_objects"].values) == [1, 3]
    assert list(ds["objective"].values) == ["sum", "max"]
    for n in (1, 3):
        for objective in ("sum", "max"):
            ref = _reference(_default_objects(n), objective)
            got = ds.sel(n_objects=n, objective=objective, policy="fixed-angle")
            for name in ("rmse_pos_m", "mean_pcrb_weighted_actual", "nees_mean",
                         "mean_rate_bps_hz"):
                np.testing.assert_array_equal(got[name].values,
                                              ref[name].isel(object=0).values, err_msg=name)
            for name in ("objective_pred", "objective_actual"):
                np.testing.assert_array_equal(got[name].values, ref[name].values,
                                              err_msg=name)
    # the aggregate depends on the objective at M = 3 (sum of three > their max)
    agg = ds["objective_actual"].sel(n_objects=3, policy="fixed-angle").values[:, 1:]
    assert np.all(agg[0] > agg[1])


def test_layout_axis_equals_the_engine(cluster, tmp_path):
    """A geometry axis with the layouts of docs/objects.md: each point is the engine's run
    of the layout written out in this file."""
    spec = parse_spec({"trials": TRIALS, "slots": SLOTS, "seed": SEED,
                       "grid": {"geometry": ["objects"], "layout": ["crossing", "ranges"],
                                "policy": ["fixed-angle"]}})
    run_sweep(spec, tmp_path / "l.zarr", client=cluster)
    ds = open_sweep(tmp_path / "l.zarr")
    for name, objs in (("crossing", CROSSING), ("ranges", RANGES)):
        ref = _reference(objs, "sum")
        got = ds.sel(layout=name, geometry="objects", policy="fixed-angle")
        np.testing.assert_array_equal(got["objective_actual"].values,
                                      ref["objective_actual"].values)
        np.testing.assert_array_equal(got["rmse_vel_mps"].values,
                                      ref["rmse_vel_mps"].isel(object=0).values)


def test_served_object_statistics_and_mixed_geometries(cluster, tmp_path):
    """The stored statistics are the served object's (served_object = 1 of a scenario file);
    a geometry axis mixing plane and objects stores NaN aggregates on the plane point and
    the plane's engine statistics."""
    from uavisac.engine.montecarlo import objects_stats, run_montecarlo
    from uavisac.params import SystemParams
    from uavisac.simulation.scenario import Scenario

    scen = tmp_path / "scen.toml"
    scen.write_text('geometry = "objects"\nserved_object = 1\npolicy = "fixed-angle"\n' + "".join(
        "[[objects]]\n" + "".join(f"{k} = {v}\n" for k, v in o.items()) for o in RANGES))
    spec = parse_spec({"trials": TRIALS, "slots": SLOTS, "seed": SEED, "scenario": "scen.toml",
                       "grid": {"objective": ["max"]}}, base_dir=tmp_path)
    run_sweep(spec, tmp_path / "s.zarr", client=cluster)
    got = open_sweep(tmp_path / "s.zarr").sel(objective="max")
    sc = Scenario(geometry="objects", slots=SLOTS, objects=tuple(RANGES), served_object=1,
                  objective="max")
    ref = objects_stats(run_montecarlo(SystemParams(), sc, "fixed-angle", None, trials=TRIALS,
                                       seed=SEED))
    for name in ("rmse_pos_m", "mean_rate_bps_hz", "objective_actual"):
        want = ref[name].isel(object=1) if "object" in ref[name].dims else ref[name]
        np.testing.assert_array_equal(got[name].values, want.values, err_msg=name)
    assert not np.array_equal(ref["rmse_pos_m"].isel(object=0).values,
                              ref["rmse_pos_m"].isel(object=1).values)

    spec = parse_spec({"trials": TRIALS, "slots": SLOTS, "seed": SEED,
                       "grid": {"geometry": ["plane", "objects"], "policy": ["fixed-angle"]}})
    run_sweep(spec, tmp_path / "m.zarr", client=cluster)
    ds = open_sweep(tmp_path / "m.zarr").sel(policy="fixed-angle")
    plane = run_montecarlo(SystemParams(), Scenario(geometry="plane", slots=SLOTS),
                           "fixed-angle", None, trials=TRIALS, seed=SEED)
    np.testing.assert_array_equal(ds["rmse_pos_m"].sel(geometry="plane").values,
                                  plane.stats["rmse_pos_m"].values)
    assert np.all(np.isnan(ds["objective_pred"].sel(geometry="plane").values))
    one = objects_stats(run_montecarlo(SystemParams(), Scenario(geometry="objects", slots=SLOTS),
                                       "fixed-angle", None, trials=TRIALS, seed=SEED))
    np.testing.assert_array_equal(ds["objective_pred"].sel(geometry="objects").values,
                                  one["objective_pred"].values)


@pytest.mark.parametrize("data, message", [
    ({"geometry": "plane", "grid": {"n_objects": [1, 2]}},
     "grid.n_objects = [1, 2] is not allowed with the spec geometry='plane'"),
    ({"grid": {"objective": ["sum"]}},
     "grid.objective = [sum] is not allowed with the spec geometry='line'"),
    ({"grid": {"geometry": ["plane", "objects"], "layout": ["default"]}},
     "grid.layout = [default] is not allowed with the grid point geometry='plane'"),
    ({"geometry": "objects", "grid": {"layout": ["default", "spiral"]}},
     "grid.layout value 'spiral' is not allowed; allowed: default, ranges, crossing"),
    ({"geometry": "objects", "grid": {"n_objects": [0]}},
     "grid.n_objects value 0 out of range; allowed: an integer 1..16"),
    ({"geometry": "objects", "grid": {"n_objects": [4, 17]}},
     "grid.n_objects value 17 out of range"),
    ({"geometry": "objects", "grid": {"n_objects": [2.5]}},
     "grid.n_objects value 2.5 out of range"),
    ({"geometry": "objects", "grid": {"objective": ["min"]}},
     "grid.objective value 'min' is not allowed; allowed: sum, max"),
    ({"geometry": "objects", "grid": {"n_objects": [2, 3], "layout": ["crossing"]}},
     "grid point n_objects=2, layout=crossing: layout 'crossing' with n_objects=2 is not "
     "allowed; allowed: n_objects=3"),
    ({"geometry": "objects", "grid": {"n_objects": [3, 3]}},
     "grid.n_objects repeats the value 3"),
])
def test_bad_objects_axes_are_refused(data, message):
    with pytest.raises(ParameterError) as exc:
        parse_spec({"trials": 4, "slots": 2, **data})
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)


def test_bad_objects_axis_cli_one_line_exit_2_nothing_written(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('trials = 4\ngeometry = "objects"\n[grid]\nlayout = ["spiral"]\n')
    r = subprocess.run([*UAVISAC, "sweep", str(spec), "--out", str(tmp_path / "s.zarr"),
                        "--quiet"], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, PYTHONWARNINGS="ignore"))
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "grid.layout value 'spiral'" in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "s.zarr").exists()
