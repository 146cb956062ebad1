"""Tests of the objects geometry's closed loop (issue 18): M = 1 is the plane geometry
(simulate's trace and the engine's sums), the engine reproduces simulate at M = 2, the
random-stream layout (object 0 draws the plane's numbers), a share of 0 (the track only
predicts), the long-form trace and the refused scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from uavisac.design.objects import objects_slot_arrays, objects_value
from uavisac.design.p1_plane import plane_p1_value
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation import objects_loop as ol
from uavisac.simulation import plane_loop as pl
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.setup import prepare_run
from uavisac.simulation.simulator import run_trial

K = SystemParams().constants()
NP = pl.NP_FIELDS


def _object_rows(wide, i):
    r = ol.R_HEAD + i * ol.NO_ROW
    return wide[:, r:r + NP]


@pytest.mark.parametrize("policy", ["proposed", "fixed-angle", "right-above"])
def test_one_object_is_the_plane_simulate(policy):
    sp = Scenario(geometry="plane", slots=12, object_turn_rate_dps=3.0)
    so = Scenario(geometry="objects", slots=12,
                  objects=({"x_m": 0.0, "y_m": 0.0, "vx_mps": 10.0, "vy_mps": 0.0,
                            "turn_rate_dps": 3.0},))
    a = run_trial(prepare_run(None, sp, policy, None, 5), 3)
    b = run_trial(prepare_run(None, so, policy, None, 5), 3)
    rows = _object_rows(b, 0)
    assert np.array_equal(np.isnan(a), np.isnan(rows))
    ok = ~np.isnan(a)
    np.testing.assert_allclose(rows[ok], a[ok], rtol=1e-12, atol=1e-12)
    assert np.all(b[1:, ol.R_HEAD + ol.R_SHARE] == 1.0)


def test_object_zero_draws_the_plane_numbers_and_others_their_own():
    """With M = 2 object 0's truth (CV with process noise: independent of the UAV) is the
    plane trial's, object 1's differs from a plane trial started at its state."""
    objs = ({"x_m": 0.0, "y_m": 0.0, "vx_mps": 10.0, "vy_mps": 0.0},
            {"x_m": 30.0, "y_m": 5.0, "vx_mps": -5.0, "vy_mps": 2.0})
    b = run_trial(prepare_run(None, Scenario(geometry="objects", slots=6, objects=objs),
                              "fixed-angle", None, 2), 1)
    a = run_trial(prepare_run(None, Scenario(geometry="plane", slots=6), "fixed-angle", None,
                              2), 1)
    sl = slice(pl.PF_OBJ_X, pl.PF_OBJ_VY + 1)
    np.testing.assert_array_equal(_object_rows(b, 0)[:, sl], a[:, sl])
    a1 = run_trial(prepare_run(None, Scenario(geometry="plane", slots=6, object_x_m=30.0,
                                              object_y_m=5.0, object_vx_mps=-5.0,
                                              object_vy_mps=2.0), "fixed-angle", None, 2), 1)
    assert not np.allclose(_object_rows(b, 1)[1:, sl], a1[1:, sl])
    # object 1 moves by its own CV draws: its first step is its velocity plus noise
    o1 = _object_rows(b, 1)
    assert abs(o1[1, pl.PF_OBJ_X] - (30.0 - 5.0 * K.slot_s)) < 2.0


def test_zero_share_only_predicts():
    import uavisac

    @uavisac.policy("all-to-first", geometry="objects", designs_altitude=True,
                    reports_iterations=True)
    def all_to_first(ctx, state, work):
        for i in range(ctx.m):
            ctx.shares[i] = 0.0
        ctx.shares[0] = 1.0
        return ctx.eta_x[0], ctx.eta_y[0], ctx.hold_altitude_m, 0

    objs = ({"x_m": 0.0, "y_m": 0.0, "vx_mps": 10.0, "vy_mps": 0.0},
            {"x_m": 30.0, "y_m": 5.0, "vx_mps": -5.0, "vy_mps": 2.0})
    run = prepare_run(None, Scenario(geometry="objects", slots=4, objects=objs),
                      all_to_first.__uavisac_policies__[0], None, 0)
    b = run_trial(run, 0)
    o1 = _object_rows(b, 1)
    assert np.all(np.isnan(o1[1:, pl.PF_MEAS_ELEV]))
    np.testing.assert_array_equal(o1[1:, pl.PF_EST_X], o1[1:, pl.PF_PRED_X])
    assert np.all(b[1:, ol.R_HEAD + ol.NO_ROW + ol.R_SHARE] == 0.0)
    # no information: the bound is the prediction's trace (an independent computation from
    # the traced covariance of the prediction, M_p = the posterior when nothing is measured)
    cov = o1[1:, pl.PF_COV:pl.PF_COV + 10]
    np.testing.assert_allclose(o1[1:, pl.PF_PCRB_POS_PRED], cov[:, 0] + cov[:, 4], rtol=1e-9)
    np.testing.assert_allclose(o1[1:, pl.PF_RATE], 0.0)


def test_long_trace_columns():
    so = Scenario(geometry="objects", slots=3, objects=ol.default_layout(3))
    b = run_trial(prepare_run(None, so, "right-above", None, 0), 0)
    lt = ol.long_trace(b)
    assert lt.shape == (4 * 3, len(ol.LONG_TRACE))
    assert list(lt[:3, ol.LONG_TRACE.index("object")]) == [0.0, 1.0, 2.0]
    np.testing.assert_allclose(lt[3:, ol.LONG_TRACE.index("power_share")], 1.0 / 3.0)
    # the UAV columns repeat within a slot
    u = ol.LONG_TRACE.index("uav_x_m")
    assert lt[3, u] == lt[4, u] == lt[5, u]


def test_uniform_value_at_one_object_is_the_plane_objective():
    rng = np.random.default_rng(4)
    a = rng.standard_normal((4, 4))
    info = np.linalg.inv(a @ a.T + np.eye(4))
    row = np.array([[info[0, 0], info[0, 1], info[0, 2], info[0, 3], info[1, 1], info[1, 2],
                     info[1, 3], info[2, 2], info[2, 3], info[3, 3]]])
    from uavisac.sym4 import sym4_from_array

    for _ in range(5):
        ex, ey, xh, yh = rng.uniform(-40, 40, 4)
        dx, dy = rng.uniform(-4, 4, 2)
        sl = objects_slot_arrays(1, [ex], [ey], [xh], [yh], [1.0])
        for fixed in (True, False):
            v = objects_value(dx, dy, K.altitude_m, K.altitude_m, row, 0.3, 0, 0, 1, sl, K,
                              fixed)
            ref = plane_p1_value(ex - dx, ey - dy, K.altitude_m, xh, yh, K.altitude_m,
                                 sym4_from_array(info), 0.3, K)
            assert v == pytest.approx(ref, rel=1e-9)  # inside the QoS disc (|r̆| < 86 m)


@pytest.mark.parametrize("changes, match", [
    (dict(objects=()), None),  # empty: one default object (allowed)
    (dict(objects=tuple(ol.default_layout(16)) + ol.default_layout(1)), "17 objects"),
    (dict(objects=ol.default_layout(2), served_object=2), "served_object=2"),
    (dict(objects=({"x_m": 0, "y_m": 0, "vx_mps": 1, "vy_mps": 0, "weight": -1},)),
     "weight=-1"),
    (dict(objects=({"x_m": 0, "y_m": 0, "vx_mps": 1, "vy_mps": 0, "weight": 0},)),
     "all weights are 0"),
    (dict(objects=({"x_m": 0, "y_m": 0, "vx_mps": 1, "vy_mps": 0, "speed": 3},)),
     "key 'speed'"),
    (dict(objects=ol.default_layout(2), objective="min"), "objective='min'"),
])
def test_bad_objects_scenarios(changes, match):
    if match is None:
        assert len(Scenario(geometry="objects", **changes).objects) == 1
        return
    with pytest.raises(ParameterError, match=match):
        Scenario(geometry="objects", **changes)


def test_objects_refused_in_the_line_geometry():
    with pytest.raises(ParameterError, match="objects geometry only"):
        Scenario(geometry="line", objects=ol.default_layout(2))
    with pytest.raises(ParameterError, match="objects geometry only"):
        Scenario(geometry="plane", served_object=1)


# --------------------------------------------------------------------------- the engine
@pytest.fixture(scope="module")
def engine_runs():
    from uavisac.engine.montecarlo import run_montecarlo

    sp = Scenario(geometry="plane", slots=8)
    so = Scenario(geometry="objects", slots=8)
    s2 = Scenario(geometry="objects", slots=5, objects=ol.default_layout(2), served_object=1)
    return {
        "plane": run_montecarlo(None, sp, "proposed", trials=70, seed=4),
        "objects1": run_montecarlo(None, so, "proposed", trials=70, seed=4),
        "objects2": run_montecarlo(None, s2, "fixed-angle", trials=3, seed=4,
                                   trace_trials=(2,)),
    }


def test_one_object_is_the_plane_engine(engine_runs):
    from uavisac.simulation.geometry import N_ACC

    a = engine_runs["plane"].sums
    b = engine_runs["objects1"].sums
    assert np.array_equal(np.isnan(a), np.isnan(b[:, :N_ACC]))
    ok = ~np.isnan(a)
    # the two compiled loops fuse multiply-adds (the engine's 'contract') in different
    # places: equal to rounding (measured 1.6e-12 at worst); bit for bit without fusion
    # (test_one_object_is_the_plane_engine_bit_for_bit)
    np.testing.assert_allclose(b[:, :N_ACC][ok], a[ok], rtol=1e-11, atol=0)
    st_a = engine_runs["plane"].stats
    st_b = engine_runs["objects1"].stats
    for name in ("rmse_pos_m", "nees_mean", "mean_pcrb_weighted_actual"):
        np.testing.assert_allclose(st_b[name].values[1:], st_a[name].values[1:], rtol=1e-12)


def test_engine_reproduces_simulate_with_two_objects(engine_runs):
    r = engine_runs["objects2"]
    run = prepare_run(None, r.scenario, "fixed-angle", None, 4)
    tr = ol.long_trace(run_trial(run, 2))
    got = ol.long_trace(r.trace(2))
    assert got.shape == tr.shape == (6 * 2, len(ol.LONG_TRACE))
    assert np.array_equal(np.isnan(got), np.isnan(tr))
    ok = ~np.isnan(tr)
    np.testing.assert_allclose(got[ok], tr[ok], rtol=1e-9, atol=1e-9)


def test_engine_slots_allocate_nothing():
    """The engine's objects slot (``fixed-angle``: the loop around the design) and the trial's
    slot 0 allocate no memory (NRT allocations; formerly 9 arrays a slot and 2 a trial): a
    run's allocations do not grow with its trials and slots (one block of trials in both)."""
    from numba.core.runtime import _nrt_python

    from uavisac.engine.montecarlo import run_montecarlo

    was = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()
    counts = []
    try:
        for trials, slots in ((3, 2), (9, 6)):
            sc = Scenario(geometry="objects", slots=slots, objects=ol.default_layout(3),
                          served_object=1)
            a0 = _nrt_python.memsys_get_stats_alloc()
            run_montecarlo(None, sc, "fixed-angle", trials=trials, seed=4, threads=1)
            counts.append(_nrt_python.memsys_get_stats_alloc() - a0)
    finally:
        if not was:
            _nrt_python.memsys_disable_stats()
    assert counts[0] > 0  # the block's carried state, output row and work are counted
    assert counts[1] == counts[0]


def test_figure_objects(tmp_path):
    """``uavisac figure objects``: the files, and the data: the shares of ``proposed`` on
    the simplex and ``uniform``'s 1/3, the objective column the sum of the objects'."""
    import csv

    from uavisac.experiments import FIGURES
    from uavisac.experiments.fig_objects import make_figure

    assert FIGURES["objects"] == "uavisac.experiments.fig_objects:make_figure"
    paths = make_figure(tmp_path, slots=4)
    assert {p.name for p in paths} >= {"figobjects.csv", "figobjects.png", "figobjects.pdf"}
    with open(tmp_path / "figobjects.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 5
    for r in rows[1:]:
        s = [float(r[f"share_{k}_proposed"]) for k in range(3)]
        assert min(s) >= 0.0 and abs(sum(s) - 1.0) < 1e-12
        assert all(abs(float(r[f"share_{k}_uniform"]) - 1 / 3) < 1e-15 for k in range(3))
        tot = sum(float(r[f"pcrb_weighted_actual_{k}_proposed"]) for k in range(3))
        assert abs(float(r["objective_actual_proposed"]) - tot) <= 1e-12 * tot


_BIT_FOR_BIT = """
import sys
import numpy as np
from uavisac.engine.montecarlo import FASTMATH, run_montecarlo
from uavisac.simulation.geometry import N_ACC
from uavisac.simulation.scenario import Scenario
assert FASTMATH == set()
a = run_montecarlo(None, Scenario(geometry="plane", slots=8), "fixed-angle", trials=40, seed=4)
b = run_montecarlo(None, Scenario(geometry="objects", slots=8), "fixed-angle", trials=40,
                   seed=4)
np.save(sys.argv[1], np.stack([a.sums, b.sums[:, :N_ACC]]))
"""


def test_one_object_is_the_plane_engine_bit_for_bit(tmp_path):
    """M = 1 is the plane geometry exactly: compiled without fused multiply-adds
    (UAVISAC_NO_CONTRACT=1, a fresh numba cache) the objects engine's per-slot sums of one
    object equal the plane engine's bit for bit. With ``fixed-angle`` (54 s of compilation;
    ``proposed``, whose M = 1 design is the plane's own function, takes 2 min 40 s here and
    was measured bit for bit as well, 2026-12-21): the loops' truth, measurement, filter,
    bounds and sums."""
    import os
    import subprocess
    import sys

    out = tmp_path / "sums.npy"
    env = dict(os.environ, UAVISAC_NO_CONTRACT="1", NUMBA_CACHE_DIR=str(tmp_path / "nb"))
    subprocess.run([sys.executable, "-c", _BIT_FOR_BIT, str(out)], env=env, check=True,
                   timeout=900)
    a, b = np.load(out)
    assert np.array_equal(a, b, equal_nan=True)
    assert np.isfinite(a).sum() > 100
