"""The stepped engine and batch policies (issue 19): a NumPy batch copy of a built-in gives the
built-in's Monte Carlo statistics, the context arrays are the closed loop's, bad designs are
refused with one line and nothing lost, and the command line runs batch policies."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

import uavisac
from uavisac.design.registry import get_policy
from uavisac.engine.montecarlo import A_PROJECTED, run_montecarlo
from uavisac.engine.stepped import SteppedRun
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate

ROOT = Path(__file__).resolve().parent.parent
BATCH = ROOT / "examples" / "batch_policy.py"
TRIALS = 130  # three blocks of 64, the last one partial
LINE = Scenario(slots=20)
PLANE = Scenario(geometry="plane", slots=12)


def _scen(geometry):
    return PLANE if geometry == "plane" else LINE


def _close(a, b, rtol=1e-9):
    """a == b to ``rtol`` relative to each column's scale (the last axis; NaN where both are
    NaN; a column of values below 1e-6, e.g. rounding residues of zeros, to 1e-15)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    a = np.nan_to_num(a, nan=0.0).reshape(-1, a.shape[-1])
    b = np.nan_to_num(b, nan=0.0).reshape(-1, b.shape[-1])
    scale = np.maximum(np.max(np.abs(b), axis=0, keepdims=True), 1e-6)
    d = np.abs(a - b) / scale
    assert d.max() <= rtol, d.max()


@pytest.mark.parametrize(("builtin", "batch", "geometry"), [
    ("fixed-angle", "fixed-angle-np", "line"),
    ("fixed-angle", "fixed-angle-np", "plane"),
    ("right-above", "right-above-np", "line"),
    ("right-above", "right-above-np", "plane"),
])
def test_a_numpy_batch_copy_of_a_builtin_gives_its_statistics(builtin, batch, geometry):
    scen = _scen(geometry)
    a = run_montecarlo(scenario=scen, policy=builtin, trials=TRIALS, seed=7,
                       trace_trials=[0, 129])
    b = run_montecarlo(scenario=scen, policy=f"{BATCH}:{batch}", trials=TRIALS, seed=7,
                       trace_trials=[0, 129])
    assert b.trials == TRIALS and b.slots == scen.slots
    _close(b.sums, a.sums)
    _close(b.traces, a.traces)
    # the designs are feasible as the built-in's: nothing projected
    assert b.sums[1:, A_PROJECTED].sum() == a.sums[1:, A_PROJECTED].sum() == 0
    for name in ("rmse_pos_m", "mean_pcrb_weighted_actual", "nees_mean"):
        _close(b.stats[name].values, a.stats[name].values)


def test_the_line_copy_is_bit_for_bit_and_groups_change_nothing(monkeypatch):
    """The line's batch fixed-angle computes exactly what the compiled one does, so the
    stepped engine's block-ordered sums equal the engine's bit for bit, also when the run is
    held in several groups of trials."""
    import uavisac.engine.stepped as stepped

    a = run_montecarlo(scenario=LINE, policy="fixed-angle", trials=TRIALS, seed=7)
    monkeypatch.setattr(stepped, "GROUP_TRIALS", 64)
    b = run_montecarlo(scenario=LINE, policy=f"{BATCH}:fixed-angle-np", trials=TRIALS, seed=7)
    assert np.array_equal(a.sums, b.sums, equal_nan=True)


def test_simulate_runs_a_batch_policy_as_trial_i_of_the_engine():
    a = simulate(scenario=LINE, policy="fixed-angle", seed=7, trial=129)
    b = simulate(scenario=LINE, policy=f"{BATCH}:fixed-angle-np", seed=7, trial=129)
    _close(b.trace, a.trace)


def test_the_context_arrays_are_the_closed_loop_context():
    """ctx.eta, lo, hi of slot n from the trace of slot n − 1: η = x̂ + v̂ΔT + v_AΔT and
    [max(−x_c, η − v_max ΔT), min(x_c, η + v_max ΔT)] (independent of the kernels)."""
    p = SystemParams()
    run = SteppedRun(p, LINE, trials=3, seed=2)
    traces = [simulate(p, LINE, "fixed-angle", seed=2, trial=i).trace for i in range(3)]
    col = simulate(p, LINE, "fixed-angle", seed=2).schema.index
    dt, vmax, xc = p.slot_s, p.max_speed_mps, p.qos_radius_m
    for n in range(1, 6):
        ctx = run.context()
        assert ctx.slot == n and ctx.eta.shape == (3,) and ctx.feasible.dtype == bool
        prev = np.array([t[n - 1] for t in traces])
        eta = (prev[:, col("est_pos_m")] + prev[:, col("est_vel_mps")] * dt
               + prev[:, col("uav_vel_mps")] * dt)
        np.testing.assert_allclose(ctx.eta, eta, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(ctx.lo, np.maximum(-xc, eta - vmax * dt), atol=1e-9)
        np.testing.assert_allclose(ctx.hi, np.minimum(xc, eta + vmax * dt), atol=1e-9)
        np.testing.assert_allclose(ctx.xhat, prev[:, col("est_pos_m")], rtol=1e-12)
        target = np.where(ctx.eta >= 0, ctx.x_star, -ctx.x_star)
        out = run.step(np.clip(target, ctx.lo, ctx.hi))
        np.testing.assert_allclose(out[:, col("est_pos_m")],
                                   [t[n, col("est_pos_m")] for t in traces], rtol=1e-12)
    assert run.slot == 5 and not run.done


def test_plane_context_and_three_column_designs():
    run = SteppedRun(scenario=PLANE.replace(slots=2), trials=4, seed=1)
    ctx = run.context()
    assert ctx.info.m00.shape == (4,) and np.isscalar(ctx.reach_m) and ctx.slot == 1
    assert np.all(ctx.info.m00 > 0) and np.all(ctx.hold_altitude_m == run.setup.k.altitude_m)
    # (x, y) = η and H = the held altitude: the UAV keeps its velocity, nothing projected
    d = np.stack([ctx.eta_x, ctx.eta_y, ctx.hold_altitude_m], axis=1)
    out = run.step(d)
    col = run.setup.geom.trace.index
    np.testing.assert_allclose(out[:, col("design_x_m")], ctx.eta_x, rtol=1e-12)
    assert np.all(out[:, col("projected")] == 0.0)


def _line_run(**kw):
    return SteppedRun(scenario=LINE.replace(slots=2), trials=3, seed=1, **kw)


@pytest.mark.parametrize(("designs", "needle"), [
    (np.zeros(2), "shape (2,)"),
    (np.zeros((3, 1)), "shape (3, 1)"),
    (np.array(["a", "b", "c"]), "dtype <U1"),
    (np.zeros(3, complex), "dtype complex128"),
    (np.array([0.0, np.nan, 1.0]), "trial 1 is nan"),
    (np.array([0.0, 1.0, np.inf]), "trial 2 is inf"),
    ([None, 1.0, 2.0], "dtype object"),
])
def test_bad_designs_are_refused_and_nothing_is_lost(designs, needle):
    run = _line_run()
    before = run.state.copy()
    with pytest.raises(ValueError, match="designs") as exc:
        run.step(designs)
    assert isinstance(exc.value, ParameterError) and needle in str(exc.value)
    assert "\n" not in str(exc.value)
    assert run.slot == 0 and np.array_equal(run.state, before, equal_nan=True)
    run.step(run.context().eta)  # the run goes on
    assert run.slot == 1


def test_plane_designs_of_the_wrong_width_are_refused():
    run = SteppedRun(scenario=PLANE.replace(slots=2), trials=2)
    with pytest.raises(ParameterError, match=r"shape \(2, 4\).*allowed: \(2, 2\)"):
        run.step(np.zeros((2, 4)))
    with pytest.raises(ParameterError, match=r"shape \(2,\)"):
        run.step(np.zeros(2))


def test_step_after_the_last_slot_and_no_trials_are_refused():
    run = _line_run()
    for _ in range(2):
        run.step(run.context().eta)
    assert run.done
    with pytest.raises(ParameterError, match="step after the last slot: slot 3"):
        run.step(np.zeros(3))
    with pytest.raises(ParameterError, match="step after the last slot"):
        run.context()
    run.reset()
    assert run.slot == 0 and not run.done
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ParameterError, match=f"trials={bad!r}"):
            SteppedRun(trials=bad)


def test_a_compiled_policy_is_not_a_batch_policy():
    with pytest.raises(ParameterError, match="'fixed-angle' is not a batch policy"):
        SteppedRun(policy="fixed-angle")


def test_batch_registration_is_checked():
    with pytest.raises(ParameterError, match="takes no state_length"):
        uavisac.policy("bad-batch", batch=True, state_length=2)
    with pytest.raises(ParameterError, match="batch=1"):
        uavisac.policy("bad-batch", batch=1)
    spec = get_policy(f"{BATCH}:fixed-angle-np", "plane")
    assert spec.batch and spec.geometry == "plane"
    assert not get_policy("fixed-angle", "plane").batch


BAD_POLICY = '''
import numpy as np
import uavisac

@uavisac.policy("nan-after-3", geometry="line", batch=True)
def nan_after_3(ctx):
    x = np.clip(0.0, ctx.lo, ctx.hi)
    return x if ctx.slot < 3 else np.full_like(x, np.nan)
'''


def _run(capsys, args):
    from uavisac.cli.main import main

    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.out, cap.err.splitlines()


def test_the_command_line_runs_and_lists_batch_policies(tmp_path, capsys):
    out = tmp_path / "mc"
    code, _, err = _run(capsys, ["montecarlo", "--policy", f"{BATCH}:fixed-angle-np",
                                 "--trials", 70, "--slots", 6, "--seed", 3, "--out", out])
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 70
    assert summary["policy"].endswith("batch_policy.py:fixed_angle_np_line")
    code, text, _ = _run(capsys, ["policies", BATCH, "--json"])
    rows = {json.loads(line)["name"]: json.loads(line) for line in text.splitlines()}
    assert rows["fixed-angle-np"]["batch"] is True and rows["proposed"]["batch"] is False
    _, text, _ = _run(capsys, ["policies", BATCH])
    line = next(ln for ln in text.splitlines() if ln.startswith("fixed-angle-np"))
    assert " batch " in line


def test_the_command_line_refuses_nan_designs_with_exit_2(tmp_path, capsys):
    path = tmp_path / "bad.py"
    path.write_text(textwrap.dedent(BAD_POLICY))
    code, _, err = _run(capsys, ["montecarlo", "--policy", f"{path}:nan-after-3", "--trials",
                                 5, "--slots", 5, "--out", tmp_path / "mc"])
    assert code == 2 and len(err) == 1, err
    assert "designs of policy" in err[0] and "nan" in err[0] and "finite" in err[0]
    code, _, err = _run(capsys, ["simulate", "--policy", f"{path}:nan-after-3", "--slots", 5,
                                 "--out", tmp_path / "sim"])
    assert code == 2 and len(err) == 1 and "finite" in err[0], err


def test_a_sweep_compares_a_batch_policy_with_its_builtin(tmp_path, capsys):
    import xarray as xr

    spec = tmp_path / "spec.toml"
    spec.write_text(textwrap.dedent(f'''
        trials = 70
        slots = 6
        seed = 7
        [grid]
        alpha = [0.2, 0.8]
        policy = ["fixed-angle", "{BATCH}:fixed-angle-np"]
    '''))
    code, _, err = _run(capsys, ["sweep", spec, "--out", tmp_path / "store", "--workers", 1,
                                 "--quiet"])
    assert code == 0, err
    with xr.open_zarr(str(tmp_path / "store"), consolidated=False) as ds:
        v = ds["mean_pcrb_weighted_actual"]
        dims = [d for d in v.dims if d == "policy"]
        assert dims, v.dims
        a = v.isel(policy=0).values
        b = v.isel(policy=1).values
    assert np.all(np.isfinite(a[..., 1:])) and np.array_equal(a, b, equal_nan=True)


def test_a_batch_policy_with_the_signal_model_is_refused():
    """A batch policy runs on the Gaussian model only: with measurement_model='signal' it is
    refused in one line (it would otherwise run the Gaussian slot silently)."""
    wf = {"kind": "ofdm", "subcarriers": 16, "subcarrier_spacing_hz": 120e3, "symbols": 16}
    scen = Scenario(slots=3, measurement_model="signal", waveform=wf)
    with pytest.raises(ParameterError, match=r"batch policy, which runs with "
                                             r"measurement_model='gaussian' only"):
        simulate(SystemParams(n_tx=8, n_rx=8, rate_threshold_bps_hz=0.0), scen,
                 f"{BATCH}:fixed_angle_np_line", seed=0)


def test_a_geometry_without_batch_kernels_is_refused():
    """The objects geometry has no batch kernels yet: the stepped engine refuses it in one
    line naming the geometries that have them."""
    with pytest.raises(ParameterError, match=r"the objects geometry has no stepped engine "
                                             r"\(no batch kernels\); allowed: line, plane"):
        SteppedRun(None, Scenario(geometry="objects", slots=2), None, 0.5, 4, 0)
