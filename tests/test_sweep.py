"""Tests of parameter sweeps (uavisac.sweep, ``uavisac sweep`` and ``uavisac plot``).

A real Dask cluster (a LocalCluster of two worker processes, started in this process) serves
both as the client of in-process sweeps and as the "existing scheduler" that the CLI, run as
a subprocess, connects to. The crash test SIGKILLs a real ``uavisac sweep`` process group in
the middle of a sweep and compares the resumed store bit for bit with an uninterrupted run
made with another number of workers.
"""

from __future__ import annotations

import json
import os
import pty
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uavisac.params import ParameterError
from uavisac.sweep import SweepStoreError, open_sweep, parse_spec, run_sweep
from uavisac.sweep.store import done_mask, stat_names

_SCRIPT = Path(sys.executable).with_name("uavisac")
UAVISAC = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "uavisac"]

#: 16 points, ~0.1–0.2 s each on one core.
SPEC_TOML = """\
trials = 1280
slots = 120
seed = 7
[grid]
altitude_m = [30, 40, 50, 60]
alpha = [0.2, 0.8]
policy = ["proposed", "right-above"]
"""


def _spec_data(**changes):
    data = {"trials": 64, "slots": 20, "seed": 3,
            "grid": {"altitude_m": [30, 50], "policy": ["proposed", "right-above"]}}
    data.update(changes)
    return data


def _env():
    return dict(os.environ, PYTHONWARNINGS="ignore")


def _cli(args, timeout=120, **kw):
    return subprocess.run([*UAVISAC, *args], capture_output=True, text=True, env=_env(),
                          timeout=timeout, **kw)


def _arrays(store):
    import zarr

    g = zarr.open_group(str(store), mode="r")
    return {name: np.asarray(g[name][...]) for name in stat_names() + ["done"]}


def _assert_bit_identical(a, b):
    da, db = _arrays(a), _arrays(b)
    assert da.keys() == db.keys()
    for name in da:
        assert da[name].dtype == db[name].dtype and da[name].shape == db[name].shape, name
        assert da[name].tobytes() == db[name].tobytes(), name


# ------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def cluster():
    """Two worker processes, one thread each; the engine compiled (cached) beforehand."""
    from distributed import Client, LocalCluster

    from uavisac.sweep.worker import warm_up

    warm_up()  # compiles the engine once into numba's cache; the workers load it
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=50,
                      scheduler_kwargs={"dashboard": False,
                                        "dashboard_address": "127.0.0.1:0"}) as c, \
            Client(c) as client:
        client.run(warm_up)
        yield client


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("spec") / "sweep.toml"
    p.write_text(SPEC_TOML)
    return p


@pytest.fixture(scope="module")
def reference(cluster, spec_file, tmp_path_factory):
    """The spec's store computed in-process, uninterrupted, on the 2-worker cluster."""
    from uavisac.sweep import load_spec

    store = tmp_path_factory.mktemp("ref") / "ref.zarr"
    calls = []
    report = run_sweep(load_spec(spec_file), store, client=cluster,
                       progress=lambda *a: calls.append(a))
    assert report.computed == 16 and report.already_done == 0 and report.workers == 2
    assert [c[0] for c in calls] == list(range(17)) and all(c[1] == 16 for c in calls)
    assert calls[-1][2] == 16 * 1280 * 120
    return store


# ------------------------------------------------------------------------- spec validation
@pytest.mark.parametrize("changes, message", [
    ({"grid": {"altitud_m": [30]}}, "unknown grid axis 'altitud_m'; did you mean 'altitude_m'"),
    ({"grid": {"altitude_m": []}}, "grid.altitude_m is an empty list"),
    ({"grid": {"altitude_m": 30}}, "grid.altitude_m must be a list"),
    ({"grid": {"altitude_m": [30, -5]}}, "altitude_m=-5.0 out of range"),
    ({"grid": {"altitude_m": [30, "high"]}}, "grid.altitude_m value 'high' is not a finite"),
    ({"grid": {"n_tx": [8, 8.5]}}, "grid.n_tx value 8.5 is not an integer"),
    ({"grid": {"alpha": [0.5, 1.5]}}, "alpha=1.5 out of range"),
    ({"grid": {"policy": ["proposed", "sideways"]}}, "unknown policy 'sideways'"),
    ({"grid": {"altitude_m": [30, 30.0]}}, "repeats the value 30"),
    ({"grid": {"altitude_m": [50, 120]}}, "grid point altitude_m=120: parameter "
                                         "rate_threshold_bps_hz=11.0 cannot be met"),
    ({"grid": {}}, "non-empty [grid] table"),
    ({"trails": 5}, "unknown spec key 'trails'; did you mean 'trials'"),
    ({"trials": 0}, "trials=0 is not allowed"),
    ({"seed": -1}, "seed=-1 is not allowed"),
])
def test_bad_specs_are_refused(changes, message):
    with pytest.raises(ParameterError) as exc:
        parse_spec(_spec_data(**changes))
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)


def test_bad_spec_cli_one_line_and_nothing_created(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text("trials = 10\n[grid]\naltitude_m = [30, 120]\nalpha = [0.5]\n")
    r = _cli(["sweep", str(spec), "--out", str(tmp_path / "s.zarr"), "--quiet"], timeout=60)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("uavisac: error: grid point ")
    assert "altitude_m=120" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "s.zarr").exists()


def test_grid_points_order_and_canonical_spec(tmp_path):
    scen = tmp_path / "scen.toml"
    scen.write_text("object_vel_mps = 12\npolicy = 'right-above'\n[params]\nn_tx = 16\n")
    spec = parse_spec({"trials": 10, "scenario": "scen.toml",
                       "grid": {"altitude_m": [30, 50], "n_rx": [8, 16, 32.0]}},
                      base_dir=tmp_path)
    assert spec.shape == (2, 3) and spec.n_points == 6 and spec.slots == 100
    p = spec.point(4)
    assert p.indices == (1, 1) and p.values == {"altitude_m": 50.0, "n_rx": 16}
    assert p.params.altitude_m == 50.0 and p.params.n_rx == 16 and p.params.n_tx == 16
    assert p.policy == "right-above" and p.alpha == 0.5 and spec.scenario.object_vel_mps == 12
    assert spec.grid[1][1] == (8, 16, 32) and all(type(v) is int for v in spec.grid[1][1])
    c = json.loads(spec.canonical_json())
    assert c["grid"] == [["altitude_m", [30.0, 50.0]], ["n_rx", [8, 16, 32]]]
    assert c["base_params"]["n_tx"] == 16 and c["trials"] == 10


# --------------------------------------------------------------------- running and store
def test_store_layout_and_point_equals_engine(reference):
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.params import SystemParams

    ds = open_sweep(reference)
    assert dict(ds.sizes) == {"altitude_m": 4, "alpha": 2, "policy": 2, "slot": 121}
    assert list(ds["policy"].values) == ["proposed", "right-above"]
    assert set(stat_names()) <= set(ds.data_vars) and bool(ds["done"].all())
    assert ds["rmse_pos_m"].attrs["units"] == "m"
    assert json.loads(ds.attrs["uavisac_sweep_spec"])["trials"] == 1280
    assert ds.attrs["uavisac_version"]
    import xarray as xr

    raw = xr.open_zarr(str(reference), consolidated=False)
    assert tuple(raw["rmse_pos_m"].encoding["chunks"]) == (1, 1, 1, 121)
    assert tuple(raw["done"].encoding["chunks"]) == (1, 1, 1)
    r = run_montecarlo(SystemParams(altitude_m=50.0, alpha=0.8), None, "right-above", 0.8,
                       trials=1280, slots=120, seed=7)
    got = ds.sel(altitude_m=50.0, alpha=0.8, policy="right-above")
    for name in stat_names():
        assert got[name].values.tobytes() == r.stats[name].values.tobytes(), name


def test_resume_only_missing_and_marker_after_data(cluster, reference, spec_file, tmp_path):
    import shutil

    import zarr

    from uavisac.sweep import load_spec

    store = tmp_path / "s.zarr"
    shutil.copytree(reference, store)
    # a point whose data were (partly) overwritten but whose marker never came: recomputed
    g = zarr.open_group(str(store), mode="r+")
    g["rmse_pos_m"][2, 1, 0, :] = -1.0
    g["done"][2, 1, 0] = 0
    g["done"][0, 0, 1] = 0
    (store / "rmse_pos_m" / "c" / "0" / "0" / "0").with_suffix(".0123456789abcdef0123456789abcdef"
                                                               ".partial").write_bytes(b"junk")
    ds = open_sweep(store)
    assert np.isnan(ds["rmse_pos_m"].sel(altitude_m=50.0, alpha=0.8, policy="proposed")).all()
    report = run_sweep(load_spec(spec_file), store, client=cluster)
    assert (report.computed, report.already_done) == (2, 14)
    assert not list(store.rglob("*.partial"))
    _assert_bit_identical(store, reference)
    again = run_sweep(load_spec(spec_file), store, client=cluster)
    assert again.computed == 0 and again.workers == 0


def test_other_spec_refused_and_overwrite(cluster, tmp_path):
    store = tmp_path / "s.zarr"
    run_sweep(parse_spec(_spec_data()), store, client=cluster)
    other = parse_spec(_spec_data(trials=65, grid={"altitude_m": [30, 60],
                                                   "policy": ["proposed", "right-above"]}))
    with pytest.raises(SweepStoreError) as exc:
        run_sweep(other, store, client=cluster)
    msg = str(exc.value)
    assert "different spec" in msg and "grid: altitude_m" in msg and "trials" in msg
    assert "--overwrite" in msg
    assert bool(done_mask(store).all())  # untouched
    r = run_sweep(other, store, client=cluster, overwrite=True)
    assert r.computed == 4 and r.already_done == 0
    assert list(open_sweep(store)["altitude_m"].values) == [30.0, 60.0]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers


def test_not_a_store_refused(tmp_path):
    d = tmp_path / "data"
    d.mkdir()
    (d / "keep.txt").write_text("precious")
    with pytest.raises(SweepStoreError, match="not a uavisac sweep store"):
        run_sweep(parse_spec(_spec_data()), d, overwrite=True)
    assert (d / "keep.txt").read_text() == "precious"


def test_cli_through_existing_scheduler(cluster, reference, spec_file, tmp_path):
    store = tmp_path / "s.zarr"
    r = _cli(["sweep", str(spec_file), "--out", str(store), "--scheduler",
              cluster.scheduler.address])
    assert r.returncode == 0, r.stderr
    assert "16 points (16 computed, 0 already done) workers=2" in r.stdout
    assert r.stderr == ""  # no progress without a terminal, no cluster logs
    _assert_bit_identical(store, reference)
    r = _cli(["sweep", str(spec_file), "--out", str(store), "--scheduler", "tcp://127.0.0.1:9",
              "--workers", "2"])
    assert r.returncode == 2 and "--workers" in r.stderr


def test_sigkill_mid_sweep_then_resume_is_bit_identical(reference, spec_file, tmp_path):
    store = tmp_path / "s.zarr"
    args = ["sweep", str(spec_file), "--out", str(store), "--workers", "1"]
    proc = subprocess.Popen([*UAVISAC, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=_env(), start_new_session=True)
    n_done = 0
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            if (store / "done" / "zarr.json").exists():
                n_done = int(done_mask(store).sum())
                if n_done >= 3:
                    break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep finished before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    done = done_mask(store)
    assert 3 <= done.sum() < 16
    ds = open_sweep(store)  # the killed store is readable; done points are final
    ref = open_sweep(reference)
    for name in stat_names():
        a, b = ds[name].values[done], ref[name].values[done]
        assert a.tobytes() == b.tobytes(), name
    r = _cli(args[:-1] + ["2", "--quiet"])
    assert r.returncode == 0, r.stderr
    assert f"({16 - int(done.sum())} computed, {int(done.sum())} already done)" in r.stdout
    _assert_bit_identical(store, reference)


def test_progress_on_a_terminal_only(reference, spec_file):
    master, slave = pty.openpty()
    try:
        r = subprocess.run([*UAVISAC, "sweep", str(spec_file), "--out", str(reference)],
                           stdout=subprocess.PIPE, stderr=slave, env=_env(), timeout=60)
        os.close(slave)
        slave = -1
        out = b""
        while True:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
    finally:
        os.close(master)
        if slave >= 0:
            os.close(slave)
    assert r.returncode == 0
    assert b"points" in out and b"16/16" in out
    q = _cli(["sweep", str(spec_file), "--out", str(reference), "--quiet"])
    assert q.returncode == 0 and q.stderr == ""


# ---------------------------------------------------------------------------------- views
def test_plot_cli(reference, tmp_path):
    out = tmp_path / "fig.png"
    r = _cli(["plot", str(reference), "--x", "altitude_m", "--y", "rmse_pos_m", "--hue",
              "policy", "--facet", "alpha", "--out", str(out)], timeout=60)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 1000
    rows = out.with_suffix(".csv").read_text().splitlines()
    assert rows[0] == "alpha,policy,altitude_m,rmse_pos_m" and len(rows) == 17
    ds = open_sweep(reference)
    expect = float(ds["rmse_pos_m"].sel(altitude_m=40.0, alpha=0.2, policy="right-above")
                   .isel(slot=slice(61, 121)).mean())
    assert rows[1 + 4 + 1].split(",")[:3] == ["0.2", "right-above", "40.0"]
    assert float(rows[1 + 4 + 1].split(",")[3]) == pytest.approx(expect, rel=1e-12)
    r = _cli(["plot", str(reference), "--x", "altitude_m", "--y", "rmse_pos_m", "--hue",
              "policy", "--out", str(out)], timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "grid axis 'alpha' has 2 values (0.2, 0.8)" in r.stderr and "--sel alpha=" in r.stderr
    r = _cli(["plot", str(reference), "--x", "altitude_m", "--y", "rmse_pos", "--sel",
              "alpha=0.8", "--sel", "policy=proposed", "--out", str(out)], timeout=60)
    assert r.returncode == 2 and "did you mean 'rmse_pos_m'" in r.stderr


def test_views_select_and_partial_store(cluster, tmp_path):
    from uavisac.sweep.views import select_view, steady_slots

    assert steady_slots(300) == slice(151, 301) and steady_slots(5) == slice(3, 6)
    store = tmp_path / "s.zarr"
    run_sweep(parse_spec(_spec_data()), store, client=cluster)
    import zarr

    zarr.open_group(str(store), mode="r+")["done"][1, 0] = 0
    ds = open_sweep(store)
    v = select_view(ds, "altitude_m", "mean_elev_deg", hue="policy")
    assert v.dims == ("policy", "altitude_m")
    assert np.isnan(v.sel(policy="proposed", altitude_m=50.0))
    assert 0 < float(v.sel(policy="right-above", altitude_m=50.0)) <= 90
    v2 = select_view(ds, "altitude_m", "rmse_pos_m", sel={"policy": "right-above"})
    assert v2.dims == ("altitude_m",) and not np.isnan(v2.values).any()
    with pytest.raises(ParameterError, match="not a grid value"):
        select_view(ds, "altitude_m", "rmse_pos_m", sel={"policy": "sideways"})


def test_figure_entry_registered():
    from uavisac.experiments import FIGURES

    assert FIGURES["2b-closed-loop"] == "uavisac.experiments.fig_sweep:make_figure"


def test_fig_sweep_small(cluster, tmp_path, monkeypatch):
    import uavisac.sweep as sweep_pkg
    from uavisac.experiments import fig_sweep

    real = sweep_pkg.run_sweep
    monkeypatch.setattr(sweep_pkg, "run_sweep",
                        lambda spec, store, workers=None, **kw: real(spec, store, client=cluster,
                                                                     **kw))
    paths = fig_sweep.make_figure(tmp_path, trials=64, slots=40, altitudes_m=(20.0, 60.0))
    assert [p.name for p in paths] == ["fig2b-closed-loop.png", "fig2b-closed-loop.pdf",
                                       "fig2b-closed-loop.csv", "fig2b-closed-loop-sp1.csv"]
    rows = paths[2].read_text().splitlines()
    assert rows[0].split(",")[:3] == ["altitude_m", "phi_sim_deg_alpha_0", "phi_sp1_deg_alpha_0"]
    assert len(rows) == 3
    vals = [float(v) for v in rows[1].split(",")[1:]]
    assert all(0 < v < 180 for v in vals)  # arctan2(H, x): > 90° when x < 0
    assert vals[1] == pytest.approx(54.7356, abs=1e-3)  # SP1, α = 0: arctan sqrt(2)


def test_unreachable_scheduler_fails_before_creating_the_store(tmp_path, monkeypatch):
    from uavisac.sweep import SweepRunError, runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(SweepRunError, match="could not connect to the Dask scheduler"):
        run_sweep(parse_spec(_spec_data()), tmp_path / "s.zarr", scheduler="tcp://127.0.0.1:9")
    assert not (tmp_path / "s.zarr").exists()


def test_geometry_axis_sweep_equals_engine(cluster, tmp_path):
    """Issue 8: geometry is a grid axis; each point equals the engine run of its geometry;
    the plane refuses the paper's SCA up front."""
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.params import SystemParams
    from uavisac.simulation.scenario import Scenario

    spec = parse_spec({"trials": 64, "slots": 15, "seed": 2,
                       "grid": {"geometry": ["line", "plane"],
                                "policy": ["proposed", "right-above"]}})
    store = tmp_path / "g.zarr"
    report = run_sweep(spec, store, client=cluster)
    assert report.computed == 4
    ds = open_sweep(store)
    for g in ("line", "plane"):
        ref = run_montecarlo(SystemParams(), Scenario(geometry=g, slots=15), "right-above",
                             None, trials=64, seed=2)
        got = ds["rmse_pos_m"].sel(geometry=g, policy="right-above").values
        np.testing.assert_array_equal(got, ref.stats["rmse_pos_m"].values)
    with pytest.raises(ParameterError, match="paper-sca"):
        parse_spec({"trials": 4, "geometry": "plane", "grid": {"policy": ["paper-sca"]}})


def test_plane_receding_horizon_sweep_equals_engine(cluster, tmp_path):
    """A sweep spec with geometry plane and the receding-horizon policy runs; each point is
    the engine's run (bit for bit)."""
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.params import SystemParams
    from uavisac.simulation.scenario import Scenario

    spec = parse_spec({"trials": 64, "slots": 8, "seed": 3, "geometry": "plane",
                       "grid": {"policy": ["receding-horizon"], "alpha": [0.0, 0.5]}})
    report = run_sweep(spec, tmp_path / "rh.zarr", client=cluster)
    assert report.computed == 2
    ds = open_sweep(tmp_path / "rh.zarr")
    for a in (0.0, 0.5):
        ref = run_montecarlo(SystemParams(), Scenario(geometry="plane", slots=8),
                             "receding-horizon", a, trials=64, seed=3)
        got = ds["mean_pcrb_weighted_actual"].sel(policy="receding-horizon", alpha=a).values
        np.testing.assert_array_equal(got, ref.stats["mean_pcrb_weighted_actual"].values)
        assert float(ds["mean_design_iters"].sel(policy="receding-horizon", alpha=a)[1]) > 0


def test_fig_policies_small(cluster, tmp_path, monkeypatch):
    import csv

    import uavisac.sweep as sweep_pkg
    from uavisac.bounds.steady_state import stationary_information, steady_state_mse
    from uavisac.experiments import FIGURES, fig_policies
    from uavisac.params import SystemParams

    assert FIGURES["policies"] == "uavisac.experiments.fig_policies:make_figure"
    real = sweep_pkg.run_sweep
    monkeypatch.setattr(sweep_pkg, "run_sweep",
                        lambda spec, store, workers=None, **kw: real(spec, store, client=cluster,
                                                                     **kw))
    paths = fig_policies.make_figure(tmp_path, trials=64, slots=40, altitudes_m=(50.0, 100.0),
                                     alphas=(0.0, 1.0),
                                     policies=("proposed", "fixed-angle", "receding-horizon"))
    assert [p.name for p in paths] == ["figpolicies.png", "figpolicies.pdf", "figpolicies.csv"]
    rows = list(csv.DictReader(paths[2].open()))
    assert len(rows) == 4 and rows[0]["altitude_m"] == "50.0" and rows[1]["alpha"] == "1.0"
    ds = open_sweep(tmp_path / "sweep.zarr")
    for r in rows:
        h, a = float(r["altitude_m"]), float(r["alpha"])
        # the bound: the DARE fixed point at the best held position, at least at x = H / √2
        p = SystemParams(altitude_m=h, rate_threshold_bps_hz=0.0)
        m11, _, m22 = steady_state_mse(*stationary_information(h / np.sqrt(2), p.constants()),
                                       p)
        assert float(r["bound"]) <= (a * m11 + (1 - a) * m22) * (1 + 1e-9)
        w = ds["mean_pcrb_weighted_actual"].sel(altitude_m=h, alpha=a, policy="fixed-angle",
                                                rate_threshold_bps_hz=0.0)
        assert float(r["fixed-angle_all"]) == pytest.approx(
            float(w.values[1:].mean()) / float(r["bound"]), rel=1e-12)
        assert float(r["fixed-angle_steady"]) == pytest.approx(
            float(w.values[21:].mean()) / float(r["bound"]), rel=1e-12)
    r = rows[2]  # H = 100 m, α = 0: the myopic design stays far from the bound (issue 9)
    assert float(r["receding-horizon_all"]) < float(r["proposed_all"])
    assert float(r["receding-horizon_steady"]) < 0.8 * float(r["proposed_steady"])
