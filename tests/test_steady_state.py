"""Tests of uavisac.bounds.steady_state and ``uavisac steady-state`` (issue 9).

References written here: iterating the PCRB recursion with plain NumPy 2×2 matrices until it
stops changing, scipy's DARE solver, a 60-digit mpmath fixed-point iteration, and a brute
force over a fine grid of held positions.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from uavisac.bounds import fisher_information, pcrb_recursion_step
from uavisac.bounds.steady_state import steady_state, steady_state_mse, steady_state_weighted
from uavisac.cli.main import main
from uavisac.design.sp1 import optimal_state
from uavisac.params import ParameterError, SystemParams

_SCRIPT = Path(sys.executable).with_name("uavisac")
UAVISAC = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "uavisac.cli.main"]


def _params(h=50.0, **kw):
    kw.setdefault("rate_threshold_bps_hz", 0.0)
    return SystemParams(altitude_m=h, **kw)


def _iterate_numpy(x, p, n_max=100_000):
    """M ← ((G M Gᵀ + Q)⁻¹ + J)⁻¹ with NumPy matrices from P_0 = I until it stops changing."""
    dt, q = p.slot_s, p.process_noise
    g = np.array([[1.0, dt], [0.0, 1.0]])
    qs = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    j = np.array(fisher_information(x, 0.0, p.constants())).take([0, 1, 1, 2]).reshape(2, 2)
    m = np.eye(2)
    for _ in range(n_max):
        m_new = np.linalg.inv(np.linalg.inv(g @ m @ g.T + qs) + j)
        if np.allclose(m_new, m, rtol=1e-14, atol=0.0):
            return m_new
        m = m_new
    raise AssertionError("no convergence")


@pytest.mark.parametrize("h, x", [(50.0, 28.4), (50.0, 0.0), (10.0, 3.0), (200.0, 140.0),
                                  (80.0, 400.0)])
def test_fixed_point_matches_iterating_the_recursion_and_scipy_dare(h, x):
    p = _params(h)
    j = fisher_information(x, 0.0, p.constants())
    m = np.array(steady_state_mse(*j, p), dtype=float)
    ref = _iterate_numpy(x, p)
    np.testing.assert_allclose(m, [ref[0, 0], ref[0, 1], ref[1, 1]], rtol=1e-9)
    # scipy's DARE on the prediction MSE: P = G P Gᵀ − G P Cᵀ (I + C P Cᵀ)⁻¹ C P Gᵀ + Q
    dt = p.slot_s
    g = np.array([[1.0, dt], [0.0, 1.0]])
    qs = p.process_noise * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    jm = np.array([[j[0], j[1]], [j[1], j[2]]])
    assert j[1] == 0.0  # v = 0: no Doppler cross term, J = Cᵀ C with C diagonal
    c = np.diag([math.sqrt(j[0]), math.sqrt(j[2])])
    pp = solve_discrete_are(g.T, c.T, qs, np.eye(2))
    ms = np.linalg.inv(np.linalg.inv(pp) + jm)
    np.testing.assert_allclose(m, [ms[0, 0], ms[0, 1], ms[1, 1]], rtol=1e-7)


def test_fixed_point_mpmath_and_recursion_kernel():
    p = _params(50.0)
    k = p.constants()
    x = 30.0
    j = fisher_information(x, 0.0, k)
    m = steady_state_mse(*j, p)
    # the kernel step leaves the fixed point unchanged
    np.testing.assert_allclose(pcrb_recursion_step(*(float(v) for v in m), *j, k), m,
                               rtol=1e-12)
    # 60-digit iteration of the recursion
    mp.mp.dps = 60
    dt, q = mp.mpf(p.slot_s), mp.mpf(p.process_noise)
    g = mp.matrix([[1, dt], [0, 1]])
    qs = q * mp.matrix([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    jm = mp.matrix([[j[0], j[1]], [j[1], j[2]]])
    mm = mp.eye(2)
    for _ in range(400):
        mm = ((g * mm * g.T + qs) ** -1 + jm) ** -1
    np.testing.assert_allclose(m, [float(mm[0, 0]), float(mm[0, 1]), float(mm[1, 1])],
                               rtol=1e-11)


def test_zero_process_noise_gives_zero_bound():
    m = steady_state_mse(1e5, 0.0, 1e3, _params(process_noise=0.0))
    assert all(float(v) == 0.0 for v in m)


@pytest.mark.parametrize("h, alpha", [(20.0, 0.0), (50.0, 0.5), (50.0, 1.0), (120.0, 0.25),
                                      (300.0, 0.75), (10.0, 1.0)])
def test_x_ss_is_the_global_minimum_of_a_brute_force(h, alpha):
    p = _params(h)
    s = steady_state(p, alpha)
    assert s.converged
    # brute force: a fine grid in x (independent of the elevation grid of the search)
    xs = np.linspace(0.0, 6.0 * h, 6001)
    b = steady_state_weighted(xs, alpha, p)
    i = int(np.argmin(b))
    assert s.pcrb_weighted <= b[i] * (1 + 1e-9)
    # the minimiser is the brute-force one to the grid spacing (the minimum is flat at α = 1
    # and small H, where right above is optimal within 1e-4)
    if b[min(i + 1, b.size - 1)] > b[i] * (1 + 1e-6) or i == 0:
        assert abs(s.x_ss_m - xs[i]) <= 2 * (xs[1] - xs[0]) + 1e-3 * h
    assert s.pcrb_weighted == pytest.approx(
        alpha * s.pcrb_pos_m2 + (1 - alpha) * s.pcrb_vel_m2ps2, rel=1e-15)
    assert s.phi_ss_deg == pytest.approx(math.degrees(math.atan2(h, s.x_ss_m)), rel=1e-12)


def test_qos_radius_binds_when_small():
    # a rate threshold whose radius lies inside x_ss: x_ss moves onto the radius
    p0 = _params(100.0)
    free = steady_state(p0, 0.0)
    p = _params(100.0, rate_threshold_bps_hz=10.9)
    assert p.qos_radius_m < free.x_ss_m
    s = steady_state(p, 0.0)
    assert s.qos_active and s.x_ss_m == pytest.approx(p.qos_radius_m, rel=1e-9)
    assert s.pcrb_weighted > free.pcrb_weighted


def test_x_ss_close_to_sp1_optimum():
    # the finding of docs/errata.md (E24): at the paper's parameters x_ss and x* agree
    for h in (20.0, 50.0, 100.0, 200.0):
        for a in (0.0, 0.5):
            p = _params(h)
            s = steady_state(p, a)
            xs = optimal_state(p, a).x_star_m
            assert abs(s.x_ss_m - xs) <= 0.01 * h
            assert float(steady_state_weighted(xs, a, p)) <= s.pcrb_weighted * (1 + 1e-3)


def test_bad_alpha():
    with pytest.raises(ParameterError, match="alpha"):
        steady_state(_params(), 1.5)


def test_cli_json_keys_and_values(capsys):
    main(["steady-state", "--altitude", "80", "--alpha", "0.2", "--json"])
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    d = json.loads(out)
    assert list(d)[:5] == ["x_ss_m", "phi_ss_deg", "pcrb_pos_m2", "pcrb_vel_m2ps2",
                           "pcrb_weighted"]
    s = steady_state(_params(80.0), 0.2)
    assert d["x_ss_m"] == s.x_ss_m and d["pcrb_weighted"] == s.pcrb_weighted
    assert d["qos_radius_m"] is None  # +inf is written as null


def test_cli_human_readable(capsys):
    main(["steady-state", "--param", "altitude_m=60"])
    out = capsys.readouterr().out
    assert "x_ss" in out and "H = 60 m" in out


@pytest.mark.parametrize("args, needle", [
    (["steady-state", "--alpha", "2"], "alpha"),
    (["steady-state", "--altitude", "-5"], "altitude_m"),
    (["steady-state", "--param", "altitud_m=3"], "altitude_m"),
    (["steady-state", "--param", "process_noise=-1"], "process_noise"),
])
def test_cli_bad_input_exit_2_one_line(args, needle):
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    r = subprocess.run([*UAVISAC, *args], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 2, r
    assert r.stderr.count("\n") == 1 and needle in r.stderr
    assert "Traceback" not in r.stderr + r.stdout


def test_cli_subprocess_json():
    # (its speed is measured in benchmarks/bench_engine.py, not here)
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    r = subprocess.run([*UAVISAC, "steady-state", "--json"], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 0 and r.stderr == ""
    assert json.loads(r.stdout)["x_ss_m"] == pytest.approx(28.43, abs=0.01)  # H = 50, α = 0.5


def test_figure_steady_state_data(tmp_path):
    from uavisac.experiments import FIGURES
    from uavisac.experiments.fig_steady_state import make_figure

    assert FIGURES["steady-state"] == "uavisac.experiments.fig_steady_state:make_figure"
    paths = make_figure(tmp_path, altitudes_m=(40.0, 100.0), alphas=(0.0, 1.0))
    assert [p.name for p in paths] == ["figsteady-state.png", "figsteady-state.pdf",
                                       "figsteady-state.csv"]
    import csv

    rows = list(csv.DictReader(paths[2].open()))
    assert float(rows[0]["phi_sp1_deg_alpha_0"]) == pytest.approx(54.7356, abs=1e-4)
    for r in rows:
        for a in ("0", "1"):
            assert float(r[f"loss_sp1_alpha_{a}"]) >= -1e-12
    # the finding of E24: at H = 40 m (just below H~ = 40.25 m), α = 1, SP1 holds x* = 0 but
    # the steady-state bound is ~2 % lower off-axis; brute force over x
    p = _params(40.0)
    xs = np.linspace(0.0, 80.0, 8001)
    b = steady_state_weighted(xs, 1.0, p)
    assert float(rows[0]["loss_sp1_alpha_1"]) == pytest.approx(b[0] / b.min() - 1.0, rel=1e-3)
    assert 0.01 < float(rows[0]["loss_sp1_alpha_1"]) < 0.03
