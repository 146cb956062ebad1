"""Closed-loop simulation: kinematics, random model, paper's reference numbers, policies."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.closed_loop import TRACE_FIELDS
from uavisac.simulation.scenario import Scenario, load_scenario_file
from uavisac.simulation.simulator import simulate, write_outputs

C = 3e8


def col(res, name):
    return res.column(name)


@pytest.fixture(scope="module")
def ref_run():
    return simulate(SystemParams(), Scenario(slots=200), "proposed", 0.5, seed=3)


def test_slot0_holds_initial_truth_and_prior(ref_run):
    row = ref_run.trace[0]
    f = {n: row[i] for i, n in enumerate(TRACE_FIELDS)}
    assert f["object_pos_m"] == 0.0 and f["object_vel_mps"] == 10.0
    assert f["uav_pos_m"] == -20.0 and f["uav_vel_mps"] == 10.0
    assert f["rel_pos_m"] == 20.0 and f["rel_vel_mps"] == 0.0
    assert f["cov_pos_pos"] == 1.0 and f["cov_vel_vel"] == 1.0 and f["cov_pos_vel"] == 0.0
    assert np.isnan(f["meas_elev_rad"]) and np.isnan(f["design_pos_m"])


def test_same_seed_bit_identical_and_seeds_differ():
    a = simulate(SystemParams(), Scenario(slots=30), "proposed", 0.5, seed=11)
    b = simulate(SystemParams(), Scenario(slots=30), "proposed", 0.5, seed=11)
    c = simulate(SystemParams(), Scenario(slots=30), "proposed", 0.5, seed=12)
    assert np.array_equal(a.trace, b.trace, equal_nan=True)
    assert not np.allclose(a.column("object_pos_m")[1:], c.column("object_pos_m")[1:])


def test_uav_kinematics_and_speed_limit(ref_run):
    p = SystemParams()
    xa, va = col(ref_run, "uav_pos_m"), col(ref_run, "uav_vel_mps")
    np.testing.assert_allclose(np.diff(xa), va[1:] * p.slot_s, rtol=0, atol=1e-9)
    assert np.all(np.abs(va[1:]) <= p.max_speed_mps * (1 + 1e-12))
    # The relative state is object minus UAV.
    np.testing.assert_allclose(col(ref_run, "rel_pos_m"),
                               col(ref_run, "object_pos_m") - xa, atol=1e-12)
    np.testing.assert_allclose(col(ref_run, "rel_vel_mps"),
                               col(ref_run, "object_vel_mps") - va, atol=1e-12)


def test_prediction_realises_the_design(ref_run):
    """The UAV's velocity is chosen so that the EKF prediction equals the design x̆."""
    np.testing.assert_allclose(col(ref_run, "pred_pos_m")[1:], col(ref_run, "design_pos_m")[1:],
                               rtol=0, atol=1e-9)
    # v̆ = (x̆ − x̂_{n−1}) / ΔT (constraint opt-cstrt-c)
    xhat_prev = col(ref_run, "est_pos_m")[:-1]
    np.testing.assert_allclose(col(ref_run, "pred_vel_mps")[1:],
                               (col(ref_run, "design_pos_m")[1:] - xhat_prev) / 0.2, atol=1e-8)


def test_design_meets_qos_radius(ref_run):
    xc = SystemParams().qos_radius_m
    ok = col(ref_run, "qos_ok")[1:] == 1
    assert ok.all()
    assert np.all(np.abs(col(ref_run, "design_pos_m")[1:]) <= xc + 1e-9)


def test_truth_follows_cv_model_with_process_noise():
    """Increments of the object's state are N(0, Q_s) (chi-square over a long run)."""
    p = SystemParams()
    res = simulate(p, Scenario(slots=3000), "right-above", 0.5, seed=5)
    pos, vel = col(res, "object_pos_m"), col(res, "object_vel_mps")
    w = np.stack([pos[1:] - pos[:-1] - p.slot_s * vel[:-1], vel[1:] - vel[:-1]], 1)
    dt, q = p.slot_s, p.process_noise
    Q = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    d2 = np.einsum("ni,ij,nj->n", w, np.linalg.inv(Q), w)
    n = d2.size
    lo, hi = stats.chi2.ppf([0.001, 0.999], 2 * n)
    assert lo <= d2.sum() <= hi
    np.testing.assert_allclose(np.cov(w.T), Q, rtol=0.1)


def test_measurements_are_h_plus_true_noise():
    """Whitened measurement residuals at the true state are standard normal."""
    p = SystemParams()
    res = simulate(p, Scenario(slots=3000), "proposed", 0.5, seed=9)
    x, v = col(res, "rel_pos_m")[1:], col(res, "rel_vel_mps")[1:]
    H = p.altitude_m
    d = np.hypot(x, H)
    beta = p.wavelength_m**2 * p.rcs_m2 / (64 * math.pi**3)
    den = p.tx_power_w * p.n_symbols * p.n_tx * p.n_rx * (beta / d**4) / p.radar_noise_w
    sin_phi = H / d
    sig = np.sqrt([p.a1**2 / (den * sin_phi**2), p.a2**2 / den, p.a3**2 / den])
    # atan2: the continuous elevation for x < 0 (x > 0: arctan(H/x) of the paper)
    h = np.array([np.arctan2(H, x), 2 * d / C, -2 * p.carrier_hz * v * x / (C * d)])
    y = np.array([col(res, "meas_elev_rad")[1:], col(res, "meas_delay_s")[1:],
                  col(res, "meas_doppler_hz")[1:]])
    z = (y - h) / sig
    for zi in z:
        assert abs(zi.mean()) < 4 / math.sqrt(zi.size)
        assert abs(zi.std() - 1) < 0.05
        assert stats.kstest(zi, "norm").pvalue > 1e-3


def test_paper_reference_traces_at_n40():
    """Paper Sec. IV: Tr(M_p) = 1.014 and Tr(M̆_m) = 2.38e-4 at n = 40, α = 0.5."""
    trs_mp, trs_mm = [], []
    for seed in range(20):
        r = simulate(SystemParams(), Scenario(slots=40), "proposed", 0.5, seed=seed)
        trs_mp.append(col(r, "trace_Mp")[40])
        trs_mm.append(col(r, "trace_Mm_pred")[40])
    assert np.median(trs_mp) == pytest.approx(1.014, abs=0.0015)
    assert np.median(trs_mm) == pytest.approx(2.38e-4, rel=0.05)


def test_proposed_settles_at_sp1_optimum():
    """The closed loop keeps the SP1 elevation angle and zero relative velocity."""
    from uavisac.design.sp1 import optimal_state

    p = SystemParams()
    phi_star = optimal_state(p, 0.5).phi_star_deg
    elev, vel = [], []
    for seed in range(8):
        r = simulate(p, Scenario(slots=150), "proposed", 0.5, seed=seed)
        elev.append(np.degrees(col(r, "elev_rad")[50:]))
        vel.append(col(r, "rel_vel_mps")[50:])
    # Process noise (q~ = 5) kicks the relative velocity by ~1 m/s per slot; its mean over
    # independent trials must vanish within the standard error.
    trial_means = np.array([np.mean(v) for v in vel])
    se = trial_means.std(ddof=1) / math.sqrt(trial_means.size)
    assert abs(trial_means.mean()) < max(4 * se, 0.05)
    elev = np.concatenate(elev)
    assert np.mean(elev) == pytest.approx(phi_star, abs=1.0)


@pytest.mark.slow
def test_proposed_beats_right_above_and_is_consistent():
    """Monte Carlo: lower weighted actual PCRB and RMSE than right-above; NEES in χ² band."""
    p = SystemParams()
    n_trials, slots = 40, 100
    metrics = {"proposed": [], "right-above": []}
    nees = []
    for seed in range(n_trials):
        for pol in metrics:
            r = simulate(p, Scenario(slots=slots), pol, 0.5, seed=0, trial=seed)
            m = r.summary()["metrics"]
            metrics[pol].append((m["mean_pcrb_weighted_actual"], m["rmse_pos_m"],
                                 m["rmse_vel_mps"]))
            if pol == "proposed":
                nees.append(col(r, "nees")[1:])
    prop, ra = np.array(metrics["proposed"]), np.array(metrics["right-above"])
    assert prop[:, 0].mean() < ra[:, 0].mean()
    rmse_prop = np.sqrt(np.mean(prop[:, 1] ** 2))
    rmse_ra = np.sqrt(np.mean(ra[:, 1] ** 2))
    assert rmse_prop < rmse_ra
    nees = np.concatenate(nees)
    lo, hi = stats.chi2.ppf([0.025, 0.975], 2 * nees.size) / nees.size
    assert lo <= nees.mean() <= hi


def test_all_policies_run_and_differ():
    p = SystemParams()
    xs = {}
    for pol in ("proposed", "paper-sca", "fixed-angle", "right-above"):
        r = simulate(p, Scenario(slots=60), pol, 0.5, seed=2)
        assert np.all(np.isfinite(r.trace[1:, TRACE_FIELDS.index("est_pos_m")]))
        xs[pol] = col(r, "rel_pos_m")[-20:]
    assert abs(np.mean(xs["right-above"])) < abs(np.mean(xs["proposed"]))


def test_qos_out_of_reach_flags_and_moves_toward_region():
    """Start far outside the QoS region: the UAV flies at full speed toward it, qos_ok = 0."""
    p = SystemParams()
    sc = Scenario(slots=60, uav_pos_m=-200.0, object_pos_m=0.0)
    r = simulate(p, sc, "proposed", 0.5, seed=1)
    ok = col(r, "qos_ok")[1:]
    assert ok[0] == 0
    assert ok[-1] == 1
    # While the region is out of reach the UAV closes in at full speed.
    va = col(r, "uav_vel_mps")[1:]
    np.testing.assert_allclose(va[ok == 0], p.max_speed_mps, rtol=1e-12)


def test_trajectory_csv(tmp_path):
    t = np.arange(0, 12.01, 0.1)
    pos = 5 * t + 3 * np.sin(0.5 * t)
    path = tmp_path / "traj.csv"
    np.savetxt(path, np.stack([t, pos], 1), delimiter=",", header="time_s,position_m",
               comments="")
    r = simulate(SystemParams(), Scenario(slots=50, trajectory_csv=str(path), uav_pos_m=-20,
                                          uav_vel_mps=5.0), "proposed", 0.5, seed=0)
    ts = col(r, "time_s")
    np.testing.assert_allclose(col(r, "object_pos_m"), np.interp(ts, t, pos), atol=1e-12)
    bad = tmp_path / "short.csv"
    np.savetxt(bad, np.stack([t[:10], pos[:10]], 1), delimiter=",",
               header="time_s,position_m", comments="")
    with pytest.raises(ParameterError, match="covers"):
        simulate(SystemParams(), Scenario(slots=50, trajectory_csv=str(bad)))


def test_scenario_file_and_validation(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text('slots = 7\nuav_pos_m = -30.0\npolicy = "right-above"\n[params]\n'
                   "altitude_m = 60\n")
    sf = load_scenario_file(cfg)
    assert sf.scenario.slots == 7 and sf.scenario.uav_pos_m == -30.0
    assert sf.params == {"altitude_m": 60} and sf.run == {"policy": "right-above"}
    cfg.write_text("slotz = 7\n")
    with pytest.raises(ParameterError, match="did you mean 'slots'"):
        load_scenario_file(cfg)
    with pytest.raises(ParameterError, match="prior_std_pos_m"):
        Scenario(prior_std_pos_m=0)
    with pytest.raises(ParameterError, match="alpha"):
        simulate(alpha=1.5)
    with pytest.raises(ParameterError, match="policy"):
        simulate(policy="nope")


def test_write_outputs(tmp_path):
    import xarray as xr

    r = simulate(SystemParams(), Scenario(slots=10), "proposed", 0.5, seed=0)
    write_outputs(r, tmp_path)
    header = (tmp_path / "trace.csv").read_text().splitlines()[0].split(",")
    required = ("slot time_s object_pos_m object_vel_mps uav_pos_m uav_vel_mps rel_pos_m "
                "rel_vel_mps design_pos_m pred_pos_m pred_vel_mps meas_elev_rad meas_delay_s "
                "meas_doppler_hz est_pos_m est_vel_mps cov_pos_pos cov_pos_vel cov_vel_vel "
                "trace_Mp trace_Mm_pred pcrb_pos_pred pcrb_vel_pred pcrb_weighted_pred "
                "pcrb_pos_actual pcrb_vel_actual pcrb_weighted_actual rate_bps_hz qos_ok "
                "design_iters").split()
    assert set(required) <= set(header)
    assert len((tmp_path / "trace.csv").read_text().splitlines()) == 12
    ds = xr.open_dataset(tmp_path / "trace.nc", engine="netcdf4")
    np.testing.assert_array_equal(ds["est_pos_m"].values, r.column("est_pos_m"))
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(SystemParams.names()) <= set(summary["params"])
    assert summary["params"]["max_speed_mps"] == 30.0
    for key in ("rmse_pos_m", "rmse_vel_mps", "mean_pcrb_weighted_actual",
                "qos_infeasible_slots", "mean_design_iters"):
        assert key in summary["metrics"]


def test_cli_simulate(tmp_path):
    out = tmp_path / "run"
    cp = subprocess.run([sys.executable, "-m", "uavisac", "simulate", "--slots", "5",
                         "--seed", "4", "--param", "altitude_m=60", "--out", str(out)],
                        capture_output=True, text=True)
    assert cp.returncode == 0, cp.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["altitude_m"] == 60 and summary["seed"] == 4
    cp = subprocess.run([sys.executable, "-m", "uavisac", "simulate", "--param",
                         "altitud_m=60", "--out", str(out)], capture_output=True, text=True)
    assert cp.returncode == 2
    assert len(cp.stderr.strip().splitlines()) == 1 and "altitude_m" in cp.stderr
    assert "Traceback" not in cp.stderr


def test_ndtri_matches_scipy_and_normals_are_normal():
    """AS241 inverse CDF against scipy; the counter-based normals pass a KS test."""
    from scipy import special

    from uavisac.simulation.random import ndtri, run_key, standard_normal, trial_key

    p = np.concatenate([np.logspace(-300, -1, 2000), np.linspace(0.01, 0.99, 20001),
                        1 - np.logspace(-16, -1, 2000)])
    z = np.array([ndtri(x) for x in p])
    ref = special.ndtri(p)
    assert np.max(np.abs(z - ref) / np.maximum(np.abs(ref), 1e-300)) < 1e-14
    with np.errstate(over="ignore"):
        tk = trial_key(run_key(5), np.uint64(2))
        draws = np.array([standard_normal(tk, n, d) for n in range(4000) for d in range(5)])
    assert stats.kstest(draws, "norm").pvalue > 1e-3
    # Different draws of one slot are uncorrelated.
    d = draws.reshape(4000, 5)
    assert np.max(np.abs(np.corrcoef(d.T) - np.eye(5))) < 4 / math.sqrt(4000)


def test_examples_are_valid():
    """The files in examples/ load and validate (they are what README points users to)."""
    from pathlib import Path

    from uavisac.sweep.spec import load_spec

    ex = Path(__file__).resolve().parent.parent / "examples"
    sf = load_scenario_file(ex / "scenario.toml")
    assert sf.scenario == Scenario()  # the file spells out the documented defaults
    assert sf.params == {"altitude_m": 50, "max_speed_mps": 30}
    spec = load_spec(ex / "sweep.toml")
    assert spec.n_points == 12 and spec.trials == 6000
    r = simulate(SystemParams(), Scenario(slots=20, trajectory_csv=str(ex / "trajectory.csv")))
    # slot 20 is t = 4 s: 4/5 of the way to 45 m
    np.testing.assert_allclose(r.column("object_pos_m")[[0, 20]], [0.0, 36.0])
