"""The plane geometry's closed loop through simulate, the engine, the tracker, sweeps and the
CLI (issue 8): schema, determinism, engine = simulate, tracker = simulate, truth models,
given paths, policy comparison on the road with a bend, NEES."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from uavisac.engine.montecarlo import run_montecarlo
from uavisac.engine.realtime import PlaneRealTimeTracker
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.paths import road_bend, write_path_csv
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.schema import PLANE_TRACE, trace_schema
from uavisac.simulation.simulator import simulate, write_outputs

PLANE = Scenario(geometry="plane", slots=40)

REQUIRED = (
    "slot, altitude_m, uav_x_m, uav_y_m, uav_vx_mps, uav_vy_mps, uav_vz_mps, rel_x_m, rel_y_m, "
    "rel_vx_mps, rel_vy_mps, meas_elev_rad, meas_azim_rad, meas_delay_s, meas_doppler_hz, "
    "est_x_m, est_y_m, est_vx_mps, est_vy_mps, design_x_m, design_y_m, design_altitude_m, "
    "pcrb_weighted_pred, pcrb_weighted_actual, qos_ok").split(", ")


def test_plane_trace_has_the_issue_columns_and_slot0_is_the_prior():
    r = simulate(SystemParams(), PLANE, "proposed", 0.5, seed=1)
    assert r.trace.shape == (41, len(PLANE_TRACE))
    names = set(PLANE_TRACE.names)
    assert set(REQUIRED) <= names
    covs = [f"cov_{a}_{b}" for i, a in enumerate(("x", "y", "vx", "vy"))
            for b in ("x", "y", "vx", "vy")[i:]]
    assert [n for n in PLANE_TRACE.names if n.startswith("cov_")] == covs
    assert r.column("cov_x_x")[0] == 1.0 and r.column("cov_x_y")[0] == 0.0
    assert np.isnan(r.column("design_x_m")[0])
    assert r.summary()["geometry"] == "plane"
    # the UAV's altitude is fixed without climbing
    np.testing.assert_array_equal(r.column("altitude_m"), 50.0)
    np.testing.assert_array_equal(r.column("uav_vz_mps"), 0.0)
    again = simulate(SystemParams(), PLANE, "proposed", 0.5, seed=1)
    np.testing.assert_array_equal(r.trace, again.trace)


@pytest.mark.parametrize("policy,rtol", [("right-above", 1e-9), ("fixed-angle", 1e-9),
                                         ("proposed", 3e-7)])
def test_plane_engine_trials_equal_simulate(policy, rtol):
    """Engine trial = simulate trial. The closed forms agree to rounding (1e-9, as in the
    line geometry); ``proposed`` to 3e-7 (measured 1.6e-7, designs within 1.3e-8 m: its
    exact-derivative Newton with the 1e-4 m step tolerance ends on the optimum to ~1e-8 m,
    and the closed loop carries that over 30 slots; 5.8e-8 with a 1e-6 m tolerance; with
    the earlier finite-difference derivatives, 1e-4)."""
    scen = Scenario(geometry="plane", slots=30, object_turn_rate_dps=8.0)
    res = run_montecarlo(SystemParams(), scen, policy, 0.5, trials=70, seed=5,
                         trace_trials=(0, 69))
    for t in (0, 69):
        ref = simulate(SystemParams(), scen, policy, 0.5, seed=5, trial=t).trace
        got = res.trace(t)
        cols = [PLANE_TRACE.index(c) for c in ("uav_x_m", "est_x_m", "est_vy_mps",
                                                "pcrb_weighted_actual")]
        np.testing.assert_allclose(got[:, cols], ref[:, cols], rtol=rtol, atol=rtol * 1e-2)


@pytest.mark.parametrize("policy,tol", [("fixed-angle", 1e-9), ("proposed", 1e-5)])
def test_plane_tracker_reproduces_simulate(policy, tol):
    """The compiled tracker driven by a simulate trace's measurements gives its waypoints and
    estimates (``proposed``: to the solver's tolerance, see the engine test)."""
    p = SystemParams()
    r = simulate(p, PLANE, policy, 0.5, seed=2)
    c = r.column
    s0 = [c("est_x_m")[0], c("est_y_m")[0], c("est_vx_mps")[0], c("est_vy_mps")[0]]
    trk = PlaneRealTimeTracker(p, policy, 0.5, s0, np.eye(4), (c("uav_x_m")[0], 0.0),
                               (c("uav_vx_mps")[0], 0.0))
    wp = trk.plan()
    for n in range(1, 41):
        assert wp.uav_x_m == pytest.approx(c("uav_x_m")[n], rel=tol, abs=tol)
        assert wp.uav_y_m == pytest.approx(c("uav_y_m")[n], rel=tol, abs=tol)
        y = [c("meas_elev_rad")[n], c("meas_azim_rad")[n], c("meas_delay_s")[n],
             c("meas_doppler_hz")[n]]
        (mean, cov), wp = trk.step(y)
        np.testing.assert_allclose(mean, [c("est_x_m")[n], c("est_y_m")[n],
                                          c("est_vx_mps")[n], c("est_vy_mps")[n]],
                                   rtol=max(tol, 1e-8), atol=tol)
        assert cov[0, 0] == pytest.approx(c("cov_x_x")[n], rel=max(tol, 1e-8))


def test_coordinated_turn_truth_is_a_circle():
    """Without process noise the turning object stays on the circle of radius v/ω."""
    p = SystemParams(process_noise=0.0)
    scen = Scenario(geometry="plane", slots=90, object_turn_rate_dps=12.0)
    r = simulate(p, scen, "fixed-angle", 0.5, seed=0)
    w = math.radians(12.0)
    radius = 10.0 / w
    cx, cy = 0.0, radius  # counter-clockwise from the origin heading +x
    d = np.hypot(r.column("object_x_m") - cx, r.column("object_y_m") - cy)
    np.testing.assert_allclose(d, radius, rtol=1e-12)
    np.testing.assert_allclose(np.hypot(r.column("object_vx_mps"), r.column("object_vy_mps")),
                               10.0, rtol=1e-12)
    # heading advances by ω ΔT each slot
    head = np.unwrap(np.arctan2(r.column("object_vy_mps"), r.column("object_vx_mps")))
    np.testing.assert_allclose(np.diff(head), w * p.slot_s, rtol=1e-10)


def test_given_path_is_followed_exactly(tmp_path):
    csv = write_path_csv(tmp_path / "road.csv", road_bend())
    scen = Scenario(geometry="plane", slots=150, trajectory_csv=str(csv), uav_x_m=-20.0)
    r = simulate(SystemParams(), scen, "proposed", 0.5, seed=0)
    t, x, y, vx, vy = road_bend()
    ts = np.arange(151) * 0.2
    np.testing.assert_allclose(r.column("object_x_m"), np.interp(ts, t, x), atol=1e-12)
    np.testing.assert_allclose(r.column("object_y_m"), np.interp(ts, t, y), atol=1e-12)
    np.testing.assert_allclose(r.column("object_vy_mps"), np.interp(ts, t, vy), atol=1e-12)
    # the same path in every trial of the engine
    mc = run_montecarlo(SystemParams(), scen, "right-above", 0.5, trials=3, seed=0,
                        trace_trials=(0, 2))
    i = PLANE_TRACE.index("object_y_m")
    np.testing.assert_array_equal(mc.trace(0)[:, i], mc.trace(2)[:, i])


def test_scenario_and_policy_checks():
    with pytest.raises(ParameterError, match="object_pos_m"):
        Scenario(geometry="plane", object_pos_m=3.0)
    with pytest.raises(ParameterError, match="object_vy_mps"):
        Scenario(object_vy_mps=1.0)
    with pytest.raises(ParameterError, match="geometry"):
        Scenario(geometry="sphere")
    with pytest.raises(ParameterError, match="paper-sca"):
        simulate(SystemParams(), PLANE, "paper-sca", 0.5)
    with pytest.raises(ParameterError, match="paper-sca"):
        run_montecarlo(SystemParams(), PLANE, "paper-sca", 0.5, trials=2)


def test_proposed_beats_right_above_on_the_bend(tmp_path):
    csv = write_path_csv(tmp_path / "road.csv", road_bend())
    scen = Scenario(geometry="plane", slots=150, trajectory_csv=str(csv), uav_x_m=-20.0)
    means = {}
    for pol in ("proposed", "right-above"):
        mc = run_montecarlo(SystemParams(), scen, pol, 0.5, trials=128, seed=1)
        means[pol] = mc.summary()["metrics"]["mean_pcrb_weighted_actual"]
    assert means["proposed"] < 0.8 * means["right-above"]


def test_plane_cv_nees_close_to_its_4dof_value():
    """Consistency of the plane filter in the closed loop (CV truth, proposed): the mean NEES
    over 2000 trials × 60 slots is within 2 % of 4 (measured: ~1 % above, docs/errata.md)."""
    mc = run_montecarlo(SystemParams(), Scenario(geometry="plane", slots=60), "proposed",
                        0.5, trials=2000, seed=9)
    m = mc.summary()["metrics"]
    assert mc.nees_dof == 4
    assert abs(m["nees_mean"] - 4.0) < 0.08
    lo, hi = m["nees_band95_all_slots"]
    assert lo < 4.0 < hi and hi - lo < 0.05


def test_cli_simulate_plane(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "uavisac", "simulate", "--geometry", "plane",
                           "--slots", "20", "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert set(REQUIRED) <= set(header)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["geometry"] == "plane" and "params" in summary


def test_write_outputs_plane(tmp_path):
    r = simulate(SystemParams(), Scenario(geometry="plane", slots=5), "right-above", 0.5)
    paths = write_outputs(r, tmp_path)
    assert {p.name for p in paths} == {"trace.csv", "trace.nc", "summary.json"}


@pytest.mark.parametrize("geometry", ["line", "plane"])
def test_mean_reverting_speed_stays_bounded(geometry):
    """Scenario object_speed_tau_s: the velocity deviation is an AR(1) with coefficient
    a = exp(−ΔT/τ) and the CV noise: stationary variance q~ ΔT / (1 − a²) per axis (the
    CV random walk's grows without bound); the statistic outrun_rate counts the trials whose
    object is faster than max_speed_mps."""
    p = SystemParams(max_speed_mps=18.0)
    tau = 2.0
    slots = 400
    scen = Scenario(geometry=geometry, slots=slots, object_speed_tau_s=tau)
    mc = run_montecarlo(p, scen, "fixed-angle", 0.5, trials=640, seed=3,
                        trace_trials=tuple(range(0, 640, 8)))
    a = math.exp(-p.slot_s / tau)
    var_pred = p.process_noise * p.slot_s / (1.0 - a * a)
    name = "object_vel_mps" if geometry == "line" else "object_vx_mps"
    dev = mc.traces[:, 200:, trace_schema(geometry).index(name)] - 10.0
    assert abs(np.mean(dev**2) / var_pred - 1.0) < 0.1, (np.mean(dev**2), var_pred)
    cv = run_montecarlo(p, Scenario(geometry=geometry, slots=slots), "fixed-angle", 0.5,
                        trials=640, seed=3)
    assert cv.stats["outrun_rate"].values[-1] > 5 * mc.stats["outrun_rate"].values[-1]
    assert cv.summary()["metrics"]["max_outrun_rate"] > 0.1


def test_plane_and_bounded_speed_examples_are_valid():
    """The plane and bounded-speed files in examples/ load, and the paths there are those
    that uavisac.simulation.paths writes."""
    from pathlib import Path

    from uavisac.simulation.paths import roundabout
    from uavisac.simulation.scenario import load_path, load_scenario_file

    ex = Path(__file__).resolve().parent.parent / "examples"
    road = load_scenario_file(ex / "plane_road.toml")
    assert road.scenario.geometry == "plane" and road.scenario.slots == 150
    turn = load_scenario_file(ex / "plane_turn.toml")
    assert turn.scenario.object_turn_rate_dps == 6.0
    bounded = load_scenario_file(ex / "bounded_speed.toml")
    assert bounded.scenario.object_speed_tau_s == 5.0 and bounded.scenario.geometry == "line"
    for name, fn in (("road_bend.csv", road_bend), ("roundabout.csv", roundabout)):
        t, x, y, vx, vy = fn()
        got = load_path(ex / name, 100, 0.2, ("x_m", "y_m"), ("vx_mps", "vy_mps"))
        ts = np.arange(101) * 0.2
        np.testing.assert_allclose(got[:, 0], np.interp(ts, t, x), atol=1e-9)
        np.testing.assert_allclose(got[:, 3], np.interp(ts, t, vy), atol=1e-9)


@pytest.mark.parametrize("command,example", [("simulate", "plane_road.toml"),
                                             ("montecarlo", "plane_turn.toml"),
                                             ("montecarlo", "plane_road.toml")])
def test_cli_runs_the_plane_examples(tmp_path, command, example):
    from pathlib import Path

    ex = Path(__file__).resolve().parent.parent / "examples" / example
    args = [sys.executable, "-m", "uavisac", command, "--config", str(ex), "--slots", "30",
            "--out", str(tmp_path / "o")]
    if command == "montecarlo":
        args += ["--trials", "64", "--quiet"]
    proc = subprocess.run(args, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["geometry"] == "plane"


def test_figure_plane_writes_its_files(tmp_path):
    from uavisac.experiments.fig_plane import make_figure

    paths = make_figure(tmp_path, slots=20, every=5)
    assert {p.name for p in paths} == {"road_bend.csv", "figplane.csv", "figplane.png",
                                       "figplane.pdf"}
    assert all(p.stat().st_size > 0 for p in paths)
