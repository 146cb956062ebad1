"""Monte Carlo engine and real-time tracker: equivalence with the single-trial simulator,
determinism across threads and chunks, statistics, NEES band, memory structure."""

from __future__ import annotations

import tracemalloc

import numba
import numpy as np
import pytest
from scipy.stats import chi2

from uavisac.design.policies import POLICIES
from uavisac.engine import montecarlo as mc
from uavisac.engine.montecarlo import nees_band, run_montecarlo
from uavisac.engine.realtime import RealTimeTracker
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.closed_loop import TRACE_FIELDS
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate

COL = {name: i for i, name in enumerate(TRACE_FIELDS)}


def assert_traces_close(a, b, rtol=1e-9):
    """Equal to ``rtol`` relative to each column's scale; NaN where the other is NaN.

    The engine and the simulator agree to rounding (NumPy's and LLVM's transcendental
    functions may differ in the last bit). One output is not continuous in rounding:
    Tr(M̆_m) ∝ 1/x̆² at x̆ = 0, where ``right-above`` sits (x̆ = 0 versus 2e-16 m gives
    inf versus 1e31); it is compared only where |x̆| > 1e-6 m.
    """
    assert a.shape == b.shape
    a = a.copy()
    b = b.copy()
    singular = (np.abs(a[:, COL["pred_pos_m"]]) < 1e-6) | (np.abs(b[:, COL["pred_pos_m"]]) < 1e-6)
    a[singular, COL["trace_Mm_pred"]] = 0.0
    b[singular, COL["trace_Mm_pred"]] = 0.0
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    scale = np.nanmax(np.abs(b), axis=0)
    scale[~np.isfinite(scale) | (scale == 0)] = 1.0
    diff = np.abs(np.nan_to_num(a) - np.nan_to_num(b))
    bad = diff > rtol * np.maximum(np.abs(np.nan_to_num(b)), scale)
    assert not bad.any(), (
        f"trace differs at (slot, field) {np.argwhere(bad)[:5].tolist()} "
        f"{[TRACE_FIELDS[j] for j in np.argwhere(bad)[:5, 1]]}")


@pytest.mark.parametrize("policy", list(POLICIES))
def test_engine_matches_simulate(policy):
    scen = Scenario(slots=80)
    chosen = (0, 63, 64, 129)
    res = run_montecarlo(SystemParams(), scen, policy, None, trials=130, seed=11,
                         trace_trials=chosen)
    for i in chosen:
        ref = simulate(SystemParams(), scen, policy, None, seed=11, trial=i).trace
        assert_traces_close(res.trace(i), ref)


def test_bit_identical_across_threads_and_chunks():
    scen = Scenario(slots=40)
    kw = dict(params=SystemParams(), scenario=scen, policy="proposed", trials=333, seed=5,
              trace_trials=(7, 300))
    a = run_montecarlo(threads=1, chunk=64, **kw)
    b = run_montecarlo(threads=min(2, numba.config.NUMBA_NUM_THREADS), chunk=192, **kw)
    c = run_montecarlo(chunk=10_000, **kw)
    for other in (b, c):
        np.testing.assert_array_equal(a.sums, other.sums)
        np.testing.assert_array_equal(a.traces, other.traces)
        for name in a.stats.data_vars:
            np.testing.assert_array_equal(a.stats[name].values, other.stats[name].values)


def test_stats_match_numpy_from_traces():
    params = SystemParams()
    trials, slots = 70, 30
    res = run_montecarlo(params, Scenario(slots=slots), "proposed", 0.3, trials=trials,
                         seed=2, trace_trials=range(trials))
    tr = res.traces  # (trials, slots + 1, fields)
    c = {name: tr[:, :, i] for name, i in COL.items()}
    st = res.stats
    ep = c["est_pos_m"] - c["rel_pos_m"]
    ev = c["est_vel_mps"] - c["rel_vel_mps"]
    expect = {
        "rmse_pos_m": np.sqrt(np.mean(ep**2, axis=0)),
        "rmse_vel_mps": np.sqrt(np.mean(ev**2, axis=0)),
        "mean_abs_rel_pos_m": np.mean(np.abs(c["rel_pos_m"]), axis=0),
        "mean_elev_rad": np.mean(c["elev_rad"], axis=0),
        "mean_pcrb_pos_pred": np.mean(c["pcrb_pos_pred"], axis=0),
        "mean_pcrb_vel_pred": np.mean(c["pcrb_vel_pred"], axis=0),
        "mean_pcrb_pos_actual": np.mean(c["pcrb_pos_actual"], axis=0),
        "mean_pcrb_vel_actual": np.mean(c["pcrb_vel_actual"], axis=0),
        "nees_mean": np.mean(c["nees"], axis=0),
        "qos_violation_rate": np.mean(c["rate_bps_hz"] < params.rate_threshold_bps_hz, axis=0),
        "qos_infeasible_rate": np.mean(c["qos_ok"] == 0, axis=0),
        "mean_design_iters": np.mean(c["design_iters"], axis=0),
    }
    for name, value in expect.items():
        np.testing.assert_allclose(st[name].values, value, rtol=1e-12, atol=1e-15,
                                   err_msg=name)
    lo, hi = nees_band(trials)
    assert np.all(st["nees_lo95"].values == lo) and np.all(st["nees_hi95"].values == hi)
    assert st.sizes["slot"] == slots + 1


@pytest.mark.parametrize("trials", [1, 7, 100, 10_000])
def test_nees_band_formula(trials):
    lo, hi = nees_band(trials)
    ref = chi2.ppf([0.025, 0.975], 2 * trials) / trials
    np.testing.assert_allclose([lo, hi], ref, rtol=1e-12)
    # the mean of T independent chi2(2) NEES values falls in the band with probability 95 %
    rng = np.random.default_rng(trials)
    means = rng.chisquare(2, size=(4000, trials)).mean(axis=1)
    inside = np.mean((means >= lo) & (means <= hi))
    assert 0.93 < inside < 0.97


def test_memory_is_o_trials_plus_slots():
    # chunk buffers never grow with the number of trials, and are bounded for long horizons
    for slots in (10, 1000, 100_000):
        n = mc.chunk_trials(10**7, slots, 2)
        assert n % mc.BLOCK == 0 and n >= mc.BLOCK
        assert (n // mc.BLOCK) * (slots + 1) * mc.N_ACC * 8 <= max(mc.CHUNK_BYTES,
                                                                  (slots + 1) * mc.N_ACC * 8)
    assert mc.chunk_trials(10**7, 1000, 2) == mc.chunk_trials(10**5, 1000, 2)
    # stats-only: the peak allocation does not grow with the number of trials
    slots = 25
    run_montecarlo(trials=64, slots=slots)  # compiled / loaded
    peaks = []
    for trials in (2_000, 16_000):
        tracemalloc.start()
        res = run_montecarlo(trials=trials, slots=slots, chunk=640)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert res.traces.size == 0 and res.sums.shape == (slots + 1, mc.N_ACC)
    assert peaks[1] < 1.2 * peaks[0] + 50_000
    assert peaks[1] < 16_000 * slots * 8 / 10  # far below one float per trial-step


def test_engine_runs_a_given_path_like_simulate(tmp_path):
    """Issue 8: a given object path runs in the engine (same path, different noise per
    trial), and each trial equals ``simulate`` of that trial."""
    csv = tmp_path / "traj.csv"
    csv.write_text("time_s,position_m\n0,0\n5,40\n10,110\n20,180\n")
    scen = Scenario(slots=60, trajectory_csv=str(csv))
    res = run_montecarlo(scenario=scen, trials=3, seed=4, trace_trials=(0, 2))
    for t in (0, 2):
        ref = simulate(SystemParams(), scen, "proposed", None, seed=4, trial=t).trace
        np.testing.assert_allclose(res.trace(t), ref, rtol=1e-9, atol=1e-12)
    obj = TRACE_FIELDS.index("object_pos_m")
    np.testing.assert_array_equal(res.trace(0)[:, obj], res.trace(2)[:, obj])


def test_input_validation(tmp_path):
    with pytest.raises(ParameterError, match="trace trial"):
        run_montecarlo(trials=5, slots=3, trace_trials=(5,))
    with pytest.raises(ParameterError, match="trials"):
        run_montecarlo(trials=0)
    with pytest.raises(ParameterError, match="policy"):
        run_montecarlo(policy="nope", trials=2)
    with pytest.raises(ParameterError, match="seed"):
        run_montecarlo(seed=-1, trials=2)


def test_progress_callback_reports_trial_steps():
    calls = []
    run_montecarlo(trials=300, slots=10, chunk=64, progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (3000, 3000)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls) and len(calls) == 5


@pytest.mark.parametrize("policy", list(POLICIES))
def test_realtime_tracker_reproduces_simulate(policy):
    params = SystemParams()
    scen = Scenario(slots=60)
    ref = simulate(params, scen, policy, None, seed=3, trial=4).trace
    c = {name: ref[:, i] for name, i in COL.items()}
    trk = RealTimeTracker(params, policy, None, [c["est_pos_m"][0], c["est_vel_mps"][0]],
                          scen.prior_cov, scen.uav_pos_m, scen.uav_vel_mps)
    wp = trk.plan()
    for n in range(1, scen.slots + 1):
        np.testing.assert_allclose([wp.uav_pos_m, wp.uav_vel_mps, wp.design_pos_m],
                                   [c["uav_pos_m"][n], c["uav_vel_mps"][n],
                                    c["design_pos_m"][n]], rtol=1e-9, atol=1e-9)
        assert wp.qos_ok == bool(c["qos_ok"][n]) and wp.design_iters == c["design_iters"][n]
        np.testing.assert_allclose([wp.pcrb_pos_pred, wp.pcrb_vel_pred],
                                   [c["pcrb_pos_pred"][n], c["pcrb_vel_pred"][n]], rtol=1e-9)
        y = (c["meas_elev_rad"][n], c["meas_delay_s"][n], c["meas_doppler_hz"][n])
        if n % 2:
            est, wp = trk.step(y)
        else:
            est = trk.update(y)
            wp = trk.plan()
        np.testing.assert_allclose(
            [est.rel_pos_m, est.rel_vel_mps, est.cov[0, 0], est.cov[0, 1], est.cov[1, 1]],
            [c["est_pos_m"][n], c["est_vel_mps"][n], c["cov_pos_pos"][n],
             c["cov_pos_vel"][n], c["cov_vel_vel"][n]], rtol=1e-9, atol=1e-12)


def test_realtime_tracker_protocol_errors():
    trk = RealTimeTracker(SystemParams(), "proposed", 0.5, [20.0, 0.0], np.eye(2), -20.0, 10.0)
    with pytest.raises(RuntimeError):
        trk.update((0.1, 1e-7, 0.0))
    trk.plan()
    with pytest.raises(RuntimeError):
        trk.plan()
    with pytest.raises(ParameterError):
        RealTimeTracker(SystemParams(), "proposed", 0.5, [0.0, 0.0], -np.eye(2), 0.0, 0.0)
    with pytest.raises(ParameterError):
        RealTimeTracker(SystemParams(), "bogus", 0.5, [0.0, 0.0], np.eye(2), 0.0, 0.0)


def test_fresh_compile_and_cache_load_agree_bit_for_bit(tmp_path):
    """Same seed, same result across processes: a cold compile and a cache load agree.

    (With LLVM's 'reassoc'/'arcp' fast-math flags they did not; see engine.FASTMATH.)
    """
    import hashlib
    import os
    import subprocess
    import sys

    code = (
        "import hashlib\n"
        "from uavisac import SystemParams\n"
        "from uavisac.simulation.scenario import Scenario\n"
        "from uavisac.engine.montecarlo import run_montecarlo\n"
        "r = run_montecarlo(SystemParams(), Scenario(slots=40), 'proposed', 0.5, trials=130,"
        " seed=3)\n"
        "print(hashlib.sha256(r.sums.tobytes()).hexdigest(), r.compile_s)\n"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    outs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, check=True).stdout.split() for _ in range(2)]
    (h_cold, t_cold), (h_warm, t_warm) = outs
    assert float(t_cold) > float(t_warm)  # the first compiled, the second loaded
    assert h_cold == h_warm
    assert hashlib.sha256(b"").hexdigest() not in (h_cold, h_warm)


def test_checkpoint_resume_is_bit_identical(tmp_path):
    """An interrupted run resumes from its checkpoint; the sums equal an uninterrupted run."""
    from uavisac import SystemParams
    from uavisac.engine.montecarlo import BLOCK, run_montecarlo
    from uavisac.params import ParameterError
    from uavisac.simulation.scenario import Scenario

    kw = dict(params=SystemParams(), scenario=Scenario(slots=15), policy="proposed",
              alpha=0.5, trials=5 * BLOCK, seed=4, trace_trials=(3, 200), chunk=BLOCK)
    ref = run_montecarlo(**kw)
    ckpt = tmp_path / "ck.npz"

    class Stop(Exception):
        pass

    def stop_after_two(done, total):
        if done >= 2 * BLOCK * 15:
            raise Stop

    with pytest.raises(Stop):
        run_montecarlo(checkpoint=ckpt, progress=stop_after_two, **kw)
    assert ckpt.is_file()
    seen = []
    res = run_montecarlo(checkpoint=ckpt, progress=lambda d, t: seen.append(d), **kw)
    assert seen[0] == 2 * BLOCK * 15  # resumed after the two saved chunks
    assert np.array_equal(res.sums, ref.sums, equal_nan=True)
    assert np.array_equal(res.traces, ref.traces, equal_nan=True)
    with pytest.raises(ParameterError, match="different run"):
        run_montecarlo(checkpoint=ckpt, **dict(kw, seed=5))


def test_tracker_layouts_are_derived_and_measurements_checked():
    """Every geometry's tracker layout is consecutive fields with ``planned`` and ``slot``,
    and a measurement of the wrong size is refused in one line naming its components."""
    from uavisac.engine.realtime import Tracker
    from uavisac.simulation.geometry import GEOMETRIES

    for name, geom in GEOMETRIES.items():
        tk = geom.tracker
        if tk is None:  # a geometry without a tracker (its Tracker is refused, below)
            continue
        ends = [o + n for (_, n), o in zip(tk.fields, tk.offsets.values(), strict=True)]
        assert list(tk.offsets.values()) == [0, *ends[:-1]], name
        assert ends[-1] == tk.n_state and {"planned", "slot"} <= set(tk.offsets), name
    trk = Tracker(SystemParams(), "fixed-angle", 0.5, [20.0, 0.0], np.eye(2),
                  {"pos_m": -20.0, "vel_mps": 10.0}, "line")
    row = trk.plan_raw()
    assert trk.planned and trk.slot == 1 and row.shape == (len(trk.waypoint_row()),)
    with pytest.raises(ParameterError, match=r"measurement=\[0.1, 1e-07\] must be 3 "
                                             r"numbers \(elev_rad, delay_s, doppler_hz\)"):
        trk.update_raw([0.1, 1e-7])
    trk.update_raw([np.nan] * 3)  # prediction only
    assert not trk.planned and trk.state["xhat"].shape == (1,)
    without = [g for g in GEOMETRIES.values() if g.tracker is None]
    for geom in without:
        with pytest.raises(ParameterError, match=f"the {geom.name} geometry has no real-time "
                                                 "tracker"):
            Tracker(SystemParams(), "fixed-angle", 0.5, [0.0] * 4, np.eye(4), {}, geom.name)
