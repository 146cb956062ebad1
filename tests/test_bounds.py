"""Tests of uavisac.bounds (paper Sec. II-C, eqs. ``formu::PCRB``, ``ABdef``, ``Ldef``; Sec.
III-B CRB_x, CRB_v).

Reference values: explicit matrices built here from the paper's printed formulas (numpy and
mpmath), never the code under test.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavisac.bounds import (
    crb_pos,
    crb_vel,
    fisher_information,
    inverse_diag_2x2,
    measurement_mse,
    predicted_pcrb,
    sp1_objective,
)
from uavisac.params import SystemParams

C = 3e8
FC = 30e9
# P_A N_sym N_t N_r β_r / σ² from the paper's table (40 dBm, 1e4, 32, 32, λ = 0.01 m, ε = 100,
# -80 dBm), by hand
K_RADAR = 10.0 * 1e4 * 32 * 32 * (1e-4 * 100 / (64 * math.pi**3)) / 1e-11


def _k(h=50.0, **kw):
    return SystemParams(altitude_m=h, rate_threshold_bps_hz=0.0, **kw).constants()


def _h_q(x, v, h, a1=1.0, a2=1.2e-7, a3=600.0):
    """Jacobian (paper eq. ``formu::Hne``; ι's sign is irrelevant here) and Q_m (eq.
    ``predMeaNoiVar``) as explicit numpy matrices."""
    d2 = x * x + h * h
    d = math.sqrt(d2)
    hm = np.array([
        [h / d2, 0.0],
        [2 * x / (C * d), 0.0],
        [-2 * FC * v * h * h / (C * d**3), -2 * FC * x / (C * d)],
    ])
    q = np.diag([a1**2 * d2**3 / (K_RADAR * h * h), a2**2 * d2**2 / K_RADAR,
                 a3**2 * d2**2 / K_RADAR])
    return hm, q


def _fim(x, v, h, **kw):
    hm, q = _h_q(x, v, h, **kw)
    return hm.T @ np.linalg.inv(q) @ hm


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-300, 300).filter(lambda t: abs(t) > 1e-3), v=st.floats(-30, 30),
       h=st.floats(5, 300))
def test_fisher_information_equals_HT_Qinv_H(x, v, h):
    j = _fim(x, v, h)
    j11, j12, j22 = fisher_information(x, v, _k(h))
    np.testing.assert_allclose([j11, j12, j22], [j[0, 0], j[0, 1], j[1, 1]], rtol=1e-11,
                               atol=1e-14 * abs(j[0, 0]))


def _random_prior(rng):
    """A prior information Mp⁻¹ from a random previous MSE M: Mp = G M Gᵀ + Q_s."""
    a = rng.normal(size=(2, 2))
    m = a @ a.T * 10.0 ** rng.uniform(-6, 0) + 1e-8 * np.eye(2)
    g = np.array([[1.0, 0.2], [0.0, 1.0]])
    qs = 5.0 * np.array([[0.008 / 3, 0.02], [0.02, 0.2]])
    return np.linalg.inv(g @ m @ g.T + qs)


def test_predicted_pcrb_equals_inverse_of_J_plus_prior_numpy():
    rng = np.random.default_rng(1)
    for _ in range(300):
        x, v, h = rng.uniform(-200, 200), rng.uniform(-20, 20), rng.uniform(10, 200)
        prior = _random_prior(rng)
        m = np.linalg.inv(_fim(x, v, h) + prior)
        px, pv = predicted_pcrb(x, v, prior[0, 0], prior[0, 1], prior[1, 1], _k(h))
        np.testing.assert_allclose([px, pv], [m[0, 0], m[1, 1]], rtol=1e-9)


def test_predicted_pcrb_matches_paper_ABdef_Ldef_in_mpmath():
    """eq. ``formu::PCRB`` with eqs. ``ABdef``, ``Ldef`` written out in 50-digit arithmetic."""
    mp.mp.dps = 50
    rng = np.random.default_rng(2)
    for _ in range(40):
        x, v, h = rng.uniform(-150, 150), rng.uniform(-20, 20), rng.uniform(10, 150)
        prior = _random_prior(rng)
        X, V, H = mp.mpf(x), mp.mpf(v), mp.mpf(h)
        c, fc, kr = mp.mpf(C), mp.mpf(FC), mp.mpf(K_RADAR)
        d2 = X**2 + H**2
        iota, kappa = H / d2, 2 * X / (c * mp.sqrt(d2))
        zeta = -2 * fc * V * H**2 / (c * d2**mp.mpf(1.5))
        nu = -2 * fc * X / (c * mp.sqrt(d2))
        s1 = d2**3 / (kr * H**2)
        s2 = mp.mpf("1.2e-7") ** 2 * d2**2 / kr
        s3 = mp.mpf(600) ** 2 * d2**2 / kr
        r11, r12, r22 = (mp.mpf(float(t)) for t in (prior[0, 0], prior[0, 1], prior[1, 1]))
        m22 = r22 + nu**2 / s3
        m11 = r11 + iota**2 / s1 + kappa**2 / s2 + zeta**2 / s3
        det = m22 * m11 - (nu * zeta / s3 + r12) ** 2
        px, pv = predicted_pcrb(x, v, prior[0, 0], prior[0, 1], prior[1, 1], _k(h))
        assert px == pytest.approx(float(m22 / det), rel=1e-9)
        assert pv == pytest.approx(float(m11 / det), rel=1e-9)


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-300, 300).filter(lambda t: abs(t) > 1e-2), v=st.floats(-30, 30),
       h=st.floats(5, 300), a1=st.sampled_from([0.15, 1.0]))
def test_crbs_are_diagonal_of_inverse_fim(x, v, h, a1):
    inv = np.linalg.inv(_fim(x, v, h, a1=a1))
    k = _k(h, a1=a1)
    assert crb_pos(x, k) == pytest.approx(inv[0, 0], rel=1e-8)
    assert crb_vel(x, v, k) == pytest.approx(inv[1, 1], rel=1e-8)
    m11, m12, m22 = measurement_mse(x, v, k)
    np.testing.assert_allclose([m11, m12, m22], [inv[0, 0], inv[0, 1], inv[1, 1]], rtol=1e-8,
                               atol=1e-12 * math.sqrt(inv[0, 0] * inv[1, 1]))


def test_crb_pos_independent_of_velocity_and_even():
    k = _k()
    x = np.linspace(-100, 100, 11)
    np.testing.assert_array_equal(crb_pos(x, k), crb_pos(-x, k))
    np.testing.assert_allclose(crb_vel(x[x != 0], 3.0, k), crb_vel(-x[x != 0], 3.0, k))


def test_sp1_objective_is_weighted_sum():
    k = _k()
    inv = np.linalg.inv(_fim(20.0, 0.0, 50.0))
    for a in (0.0, 0.3, 1.0):
        assert sp1_objective(20.0, 0.0, a, k) == pytest.approx(
            a * inv[0, 0] + (1 - a) * inv[1, 1], rel=1e-9)


def test_singular_geometry_x0_gives_inf_never_nan():
    k = _k()
    with np.errstate(all="raise"):  # no warnings may escape either
        cv = crb_vel(0.0, 2.0, k)
        cx = crb_pos(0.0, k)
        m = measurement_mse(0.0, 2.0, k)
        m0 = measurement_mse(np.array([0.0, 10.0]), np.array([0.0, 1.0]), k)
        g_half = sp1_objective(0.0, 0.0, 0.5, k)
    with np.errstate(invalid="ignore"):  # see the xfail test below
        g_one = sp1_objective(0.0, 0.0, 1.0, k)
    assert cv == math.inf
    # CRB_x(0) = σ_1²/ι² = d⁶ / (K H²) * d⁴ / H² at x = 0: H⁶ / K
    assert cx == pytest.approx(50.0**6 / K_RADAR, rel=1e-12)
    assert m[0] == pytest.approx(cx) and m[2] == math.inf
    assert not any(np.isnan(t).any() for t in m)
    assert not any(np.isnan(t).any() for t in m0)
    assert m0[2][0] == math.inf and np.isfinite(m0[2][1])
    assert g_half == math.inf and g_one == pytest.approx(cx)


def test_sp1_objective_alpha1_at_x0_without_warning():
    with np.errstate(all="raise"):
        sp1_objective(0.0, 0.0, 1.0, _k())


def test_inverse_diag_2x2():
    a = np.array([[4.0, 1.5], [1.5, 2.0]])
    inv = np.linalg.inv(a)
    assert inverse_diag_2x2(4.0, 1.5, 2.0) == pytest.approx((inv[0, 0], inv[1, 1]))


def test_paper_trace_of_measurement_mse_at_sp1_optimum():
    """Paper Sec. IV: Tr(M̆_m) = 2.38e-4 at the (near-)optimal state, α = 0.5, H = 50 m.

    x* found here by brute force on the explicit 2×2 inverse (independent of uavisac.design).
    """
    def g(x):  # α CRB_x + (1 - α) CRB_v at v = 0, α = 0.5
        return 0.5 * np.trace(np.linalg.inv(_fim(x, 0.0, 50.0)))

    xs = np.linspace(1.0, 100.0, 991)
    i = int(np.argmin([g(x) for x in xs]))
    fine = np.linspace(xs[i - 1], xs[i + 1], 2001)
    x_star = fine[int(np.argmin([g(x) for x in fine]))]
    assert 0 < x_star < 50.0 / math.sqrt(2)
    tr = np.trace(np.linalg.inv(_fim(x_star, 0.0, 50.0)))
    assert tr == pytest.approx(2.38e-4, rel=0.05)
    m11, _, m22 = measurement_mse(x_star, 0.0, _k())
    assert m11 + m22 == pytest.approx(tr, rel=1e-9)
