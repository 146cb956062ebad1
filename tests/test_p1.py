"""Tests of the (P1) objective and solvers (paper Sec. II-C, III-A): uavisac.design.p1."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from uavisac.bounds.pcrb import predicted_pcrb
from uavisac.design.p1 import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_GRID,
    DEFAULT_TOL_M,
    _fast_objective,
    _fast_value,
    _value_consts,
    feasible_interval,
    p1_objective,
    p1_value,
    solve_p1_global,
    solve_p1_safeguarded,
    solve_p1_sca,
)
from uavisac.params import SystemParams

P = SystemParams()
K = P.constants()
TOL, IT = DEFAULT_TOL_M, DEFAULT_MAX_ITER


# ------------------------------------------------------------------ independent reference
def mp_objective(x, xhat, r11, r12, r22, alpha, p: SystemParams):
    """f(x̆) of (P1) in mpmath, written directly from eqs. formu::Hne, predMeaNoiVar,
    ABdef, Ldef and formu::PCRB (v̆ = (x̆ − x̂)/ΔT)."""
    h = mpmath.mpf(p.altitude_m)
    c = mpmath.mpf(p.c_mps)
    fc = mpmath.mpf(p.carrier_hz)
    kr = mpmath.mpf(p.radar_snr_const)  # P_A N_sym N_t N_r β_r / σ²
    v = (x - mpmath.mpf(xhat)) / mpmath.mpf(p.slot_s)
    s = h**2 + x**2
    iota = h / s
    kappa = 2 * x / (c * mpmath.sqrt(s))
    zeta = -2 * fc * v * h**2 / (c * s**1.5)
    nu = -2 * fc * x / (c * mpmath.sqrt(s))
    s1 = mpmath.mpf(p.a1) ** 2 * s**3 / (kr * h**2)
    s2 = mpmath.mpf(p.a2) ** 2 * s**2 / kr
    s3 = mpmath.mpf(p.a3) ** 2 * s**2 / kr
    m22 = r22 + nu**2 / s3
    m11 = r11 + iota**2 / s1 + kappa**2 / s2 + zeta**2 / s3
    det = m22 * m11 - (nu * zeta / s3 + r12) ** 2
    return alpha * m22 / det + (1 - alpha) * m11 / det


def random_prior(rng, n=None):
    """Mp⁻¹ entries of Mp = G M Gᵀ + Q_s with a random PD M of scales 1e-5..1."""
    from uavisac.model.motion import process_noise_cov, transition_matrix

    size = 1 if n is None else n
    lam = 10.0 ** rng.uniform(-5.0, 0.0, (size, 2))
    th = rng.uniform(0.0, np.pi, size)
    c, s = np.cos(th), np.sin(th)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    m = rot @ (lam[:, :, None] * np.swapaxes(rot, -1, -2))
    g = transition_matrix(K.slot_s)
    info = np.linalg.inv(g @ m @ g.T + process_noise_cov(K.slot_s, K.process_noise))
    r = info[:, 0, 0], info[:, 0, 1], info[:, 1, 1]
    return tuple(float(a[0]) for a in r) if n is None else r


positions = st.one_of(st.floats(-80.0, 80.0), st.floats(-1e-3, 1e-3), st.just(0.0))


# ---------------------------------------------------------------------------- objective
@settings(max_examples=300, deadline=None)
@given(x=positions, xhat=st.floats(-60.0, 60.0), alpha=st.floats(0.0, 1.0),
       seed=st.integers(0, 2**32 - 1))
def test_objective_equals_predicted_pcrb(x, xhat, alpha, seed):
    r11, r12, r22 = random_prior(np.random.default_rng(seed))
    px, pv = predicted_pcrb(x, (x - xhat) / K.slot_s, r11, r12, r22, K)
    ref = alpha * px + (1.0 - alpha) * pv
    f, _, _ = p1_objective(x, xhat, r11, r12, r22, alpha, K)
    assert f == pytest.approx(ref, rel=1e-9)
    assert p1_value(x, xhat, r11, r12, r22, alpha, K) == pytest.approx(ref, rel=1e-9)


@settings(max_examples=150, deadline=None)
@given(x=positions, xhat=st.one_of(st.floats(-60.0, 60.0), st.floats(-1e-2, 1e-2)),
       alpha=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1),
       altitude=st.sampled_from([30.0, 50.0, 80.0]))
def test_derivatives_match_mpmath(x, xhat, alpha, seed, altitude):
    p = SystemParams(altitude_m=altitude)
    k = p.constants()
    r11, r12, r22 = random_prior(np.random.default_rng(seed))
    f, f1, f2 = p1_objective(x, xhat, r11, r12, r22, alpha, k)
    with mpmath.workdps(50):
        fun = lambda t: mp_objective(t, xhat, r11, r12, r22, alpha, p)  # noqa: E731
        x0 = mpmath.mpf(x)
        ref0 = float(fun(x0))
        ref1 = float(mpmath.diff(fun, x0, 1))
        ref2 = float(mpmath.diff(fun, x0, 2))
    assert f == pytest.approx(ref0, rel=1e-10)
    # Rounding of f (relative 1e-16) amplified by the shortest length scale of f: absolute
    # floors relative to |f|, per m and per m².
    assert f1 == pytest.approx(ref1, rel=1e-7, abs=1e-9 * abs(ref0))
    assert f2 == pytest.approx(ref2, rel=1e-6, abs=1e-8 * abs(ref0))


def test_derivatives_finite_differences_negative_and_small_x():
    rng = np.random.default_rng(5)
    for x in (-37.0, -3.0, -1e-4, 0.0, 2e-5, 11.0):
        for _ in range(10):
            xhat = rng.uniform(-20, 20)
            r11, r12, r22 = random_prior(rng)
            a = rng.uniform()
            f, f1, f2 = p1_objective(x, xhat, r11, r12, r22, a, K)
            e = 1e-4
            fp = p1_value(x + e, xhat, r11, r12, r22, a, K)
            fm = p1_value(x - e, xhat, r11, r12, r22, a, K)
            d1p = p1_objective(x + e, xhat, r11, r12, r22, a, K)[1]
            d1m = p1_objective(x - e, xhat, r11, r12, r22, a, K)[1]
            assert f1 == pytest.approx((fp - fm) / (2 * e), rel=1e-4, abs=1e-8 * f)
            assert f2 == pytest.approx((d1p - d1m) / (2 * e), rel=1e-4, abs=1e-7 * f)


@settings(max_examples=300, deadline=None)
@given(x=positions, xhat=st.one_of(st.floats(-60.0, 60.0), st.floats(-1e-2, 1e-2)),
       alpha=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1),
       altitude=st.sampled_from([30.0, 50.0, 80.0]))
def test_global_solver_kernels_match_objective(x, xhat, alpha, seed, altitude):
    """The factored kernels of solve_p1_global agree with p1_value / p1_objective."""
    k = SystemParams(altitude_m=altitude).constants()
    r11, r12, r22 = random_prior(np.random.default_rng(seed))
    f, f1, f2 = p1_objective(x, xhat, r11, r12, r22, alpha, k)
    c = _value_consts(xhat, r11, r12, r22, alpha, k)
    g, g1, g2 = _fast_objective(x, c)
    assert _fast_value(x, c) == pytest.approx(f, rel=1e-13)
    assert g == pytest.approx(f, rel=1e-13)
    assert g1 == pytest.approx(f1, rel=1e-9, abs=1e-11 * abs(f))
    assert g2 == pytest.approx(f2, rel=1e-8, abs=1e-10 * abs(f))


def test_objective_broadcasts_over_arrays():
    x = np.linspace(-10, 10, 7)
    f, f1, f2 = p1_objective(x, 1.0, 3.0, 0.5, 2.0, 0.3, K)
    assert f.shape == f1.shape == f2.shape == (7,)
    assert np.allclose(p1_value(x, 1.0, 3.0, 0.5, 2.0, 0.3, K), f, rtol=1e-14)


# ---------------------------------------------------------------------- feasible interval
def test_feasible_interval_cases():
    w = K.max_speed_mps * K.slot_s  # 6 m
    xc = K.qos_radius_m  # 86.02 m
    assert w == pytest.approx(6.0)
    assert feasible_interval(10.0, K) == (4.0, 16.0, True)
    lo, hi, ok = feasible_interval(xc - 1.0, K)
    assert (lo, hi, ok) == (xc - 7.0, xc, True)
    lo, hi, ok = feasible_interval(-xc + 2.0, K)
    assert (lo, hi, ok) == (-xc, -xc + 8.0, True)
    # QoS region out of reach: nearest point of the speed interval
    assert feasible_interval(xc + 10.0, K) == (xc + 4.0, xc + 4.0, False)
    assert feasible_interval(-xc - 10.0, K) == (-xc - 4.0, -xc - 4.0, False)
    # exactly reachable boundary
    lo, hi, ok = feasible_interval(xc + 6.0, K)
    assert ok and lo == hi == pytest.approx(xc)
    # unconstrained QoS (γ_C = 0): x_c = inf
    k0 = SystemParams(rate_threshold_bps_hz=0.0).constants()
    assert feasible_interval(500.0, k0) == (494.0, 506.0, True)


# -------------------------------------------------------------------------------- solvers
def test_sca_single_iteration_is_projected_surrogate_minimiser():
    rng = np.random.default_rng(11)
    for _ in range(50):
        xhat = rng.uniform(-40, 40)
        eta = xhat + rng.uniform(-5, 5)
        r11, r12, r22 = random_prior(rng)
        a = rng.uniform()
        lo, hi, _ = feasible_interval(eta, K)
        x0 = rng.uniform(lo, hi)
        _, f1, f2 = p1_objective(x0, xhat, r11, r12, r22, a, K)
        expected = min(max(x0 - f1 / abs(f2), lo), hi)
        x, it, _ = solve_p1_sca(eta, xhat, r11, r12, r22, a, x0, 0.0, 1, K)
        assert it == 1
        assert x == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_sca_default_start_and_infeasible():
    r = (3.0, 0.1, 1.0)
    # NaN start = projection of η; with max_iter = 0 nothing moves
    x, it, conv = solve_p1_sca(5.0, 4.0, *r, 0.5, math.nan, TOL, 0, K)
    assert x == 5.0 and it == 0 and not conv
    x, it, conv = solve_p1_sca(200.0, 199.0, *r, 0.5, 0.0, TOL, IT, K)
    assert (x, it, conv) == (194.0, 0, True)
    x, it, conv = solve_p1_global(200.0, 199.0, *r, 0.5, DEFAULT_N_GRID, TOL, IT, K)
    assert (x, it, conv) == (194.0, 0, True)


def _kkt_ok(x, eta, xhat, r, a, k):
    lo, hi, _ = feasible_interval(eta, k)
    f, f1, _ = p1_objective(x, xhat, *r, a, k)
    scale = 1e-6 * f
    if x <= lo + 1e-9:
        return f1 >= -scale
    if x >= hi - 1e-9:
        return f1 <= scale
    return abs(f1) <= scale


def test_safeguarded_is_monotone_and_stationary():
    rng = np.random.default_rng(21)
    for _ in range(200):
        xhat = rng.uniform(-60, 60)
        eta = xhat + rng.uniform(-9, 9)
        r = random_prior(rng)
        a = rng.uniform()
        lo, hi, _ = feasible_interval(eta, K)
        x0 = rng.uniform(lo, hi)
        x, it, conv = solve_p1_safeguarded(eta, xhat, *r, a, x0, TOL, IT, K)
        assert lo <= x <= hi
        assert p1_value(x, xhat, *r, a, K) <= p1_value(x0, xhat, *r, a, K)
        assert conv and it >= 1
        assert _kkt_ok(x, eta, xhat, r, a, K)


def _brute(eta, xhat, r, a, k, n=4001):
    lo, hi, _ = feasible_interval(eta, k)
    if hi <= lo:
        return p1_value(lo, xhat, *r, a, k)
    xs = np.linspace(lo, hi, n)
    fs = p1_value(xs, xhat, *r, a, k)
    best = fs.min()
    for j in np.argsort(fs)[:3]:
        res = minimize_scalar(lambda t: p1_value(t, xhat, *r, a, k),
                              bounds=(xs[max(j - 1, 0)], xs[min(j + 1, n - 1)]),
                              method="bounded", options={"xatol": 1e-10})
        best = min(best, res.fun)
    return best


def test_default_global_near_optimal_and_paper_sca_is_not():
    """≥ 99 % of 300 random prior states within 0.1 % of the brute-force optimum (the
    measured fact, benchmarks/design_gaps.py: 100 %); the paper's SCA misses some by > 10 %."""
    rng = np.random.default_rng(2024)
    gaps_global, gaps_sca = [], []
    for _ in range(300):
        xhat = rng.uniform(-60, 60)
        eta = xhat + rng.uniform(-15, 15) * K.slot_s + rng.uniform(-30, 30) * K.slot_s
        r = random_prior(rng)
        a = rng.uniform()
        fstar = _brute(eta, xhat, r, a, K)
        xg, _, _ = solve_p1_global(eta, xhat, *r, a, DEFAULT_N_GRID, TOL, IT, K)
        xs, _, _ = solve_p1_sca(eta, xhat, *r, a, math.nan, TOL, IT, K)
        gaps_global.append(p1_value(xg, xhat, *r, a, K) / fstar - 1.0)
        gaps_sca.append(p1_value(xs, xhat, *r, a, K) / fstar - 1.0)
    gaps_global = np.array(gaps_global)
    gaps_sca = np.array(gaps_sca)
    assert np.mean(gaps_global <= 1e-3) >= 0.99
    assert gaps_global.min() > -1e-9  # the brute force is a valid reference
    assert np.sum(gaps_sca > 0.1) >= 1


def test_global_handles_valley_at_zero_relative_velocity():
    """States where the interval straddles x̆ = 0 and the optimum sits in the narrow v̆ ≈ 0
    valley next to x̆ = x̂ (width ~ΔT·3 m/s): even a coarse grid finds it (the special
    points), while the paper's SCA started at η often ends at the wrong side."""
    rng = np.random.default_rng(0)
    worst = 0.0
    sca_bad = 0
    for _ in range(100):
        xhat = rng.uniform(-3, 3)
        eta = rng.uniform(-3, 3)
        r = random_prior(rng)
        a = rng.uniform()
        fstar = _brute(eta, xhat, r, a, K)
        for ng in (8, DEFAULT_N_GRID):
            xg, _, _ = solve_p1_global(eta, xhat, *r, a, ng, TOL, IT, K)
            worst = max(worst, p1_value(xg, xhat, *r, a, K) / fstar - 1.0)
        xs, _, _ = solve_p1_sca(eta, xhat, *r, a, math.nan, TOL, IT, K)
        sca_bad += p1_value(xs, xhat, *r, a, K) / fstar - 1.0 > 1e-2
    assert worst < 1e-6
    assert sca_bad >= 20  # measured: 55 of 100


def test_paper_sca_can_end_worse_than_its_start_safeguarded_cannot():
    """(P1.k)'s surrogate is not a majoriser: the SCA can increase f (erratum E10)."""
    rng = np.random.default_rng(3)
    worse = 0
    for _ in range(400):
        xhat = rng.uniform(-10, 10)
        eta = xhat + rng.uniform(-9, 9)
        r = random_prior(rng)
        a = rng.uniform()
        lo, hi, _ = feasible_interval(eta, K)
        f0 = p1_value(min(max(eta, lo), hi), xhat, *r, a, K)
        xs, _, _ = solve_p1_sca(eta, xhat, *r, a, math.nan, TOL, IT, K)
        xg, _, _ = solve_p1_safeguarded(eta, xhat, *r, a, math.nan, TOL, IT, K)
        worse += p1_value(xs, xhat, *r, a, K) > f0 * (1 + 1e-9)
        assert p1_value(xg, xhat, *r, a, K) <= f0
    assert worse >= 3  # measured: 12 of 400
