"""Tests of uavisac.model (paper Sec. II): motion, radar measurements, communication link.

Expected values come from the paper's printed formulas evaluated here from the raw parameter
table (math / numpy / scipy), or from finite differences, never from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavisac.model import (
    jacobian,
    jacobian_terms,
    measurement,
    noise_variances,
    process_noise_cov,
    qos_radius,
    rate_bps_hz,
    snr,
    transition_matrix,
)
from uavisac.model.motion import (
    control_input,
    inverse_2x2,
    plane_predict_cov,
    predict_cov,
    predict_state,
)
from uavisac.model.radar import fisher_constants
from uavisac.params import SystemParams
from uavisac.sym4 import sym4_from_array, sym4_to_array

C = 3e8
FC = 30e9
P_A = 10.0  # 40 dBm in W
SIG2 = 1e-11  # -80 dBm in W
LAM = C / FC
BETA_R = LAM**2 * 100.0 / (64 * math.pi**3)
DENOM = P_A * 1e4 * 32 * 32  # P_A N_sym N_t N_r


def _k(h=50.0, **kw):
    return SystemParams(altitude_m=h, **kw).constants()


# ------------------------------------------------------------------------------ motion
def test_transition_matrix_by_hand():
    np.testing.assert_array_equal(transition_matrix(0.2), [[1.0, 0.2], [0.0, 1.0]])


def test_process_noise_cov_by_hand():
    q = process_noise_cov(0.2, 5.0)
    expected = 5.0 * np.array([[0.008 / 3, 0.02], [0.02, 0.2]])
    np.testing.assert_allclose(q, expected, rtol=1e-15)
    assert np.all(np.linalg.eigvalsh(q) > 0)


@pytest.mark.parametrize("dt,q", [(0.2, 5.0), (1.0, 1.0), (0.05, 30.0)])
def test_process_noise_is_integral_of_white_acceleration_model(dt, q):
    """Q_s = q~ ∫_0^ΔT e^{At} B Bᵀ e^{Aᵀt} dt for ẋ = A x + B w, A = [[0,1],[0,0]], B = [0,1]ᵀ."""
    from scipy.integrate import quad_vec
    from scipy.linalg import expm

    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    integral, err = quad_vec(lambda t: expm(a * t) @ b @ b.T @ expm(a.T * t), 0.0, dt,
                             epsabs=1e-14, epsrel=1e-13)
    np.testing.assert_allclose(process_noise_cov(dt, q), q * integral, rtol=1e-10)
    # and G is the state transition of the same model, e^{A ΔT}
    np.testing.assert_allclose(transition_matrix(dt), expm(a * dt), rtol=1e-15)


def test_control_input():
    dp, dv = control_input(12.0, 10.0, 0.2)
    assert dp == pytest.approx(0.4) and dv == pytest.approx(2.0)


def test_prediction_kernels_are_g_m_gt_plus_q():
    """x̆ = G x − u_A and M_p = G M Gᵀ + Q_s (line), the same per axis in the plane with the
    cross-axis block moved by G alone: against NumPy matrix products."""
    k = SystemParams(slot_s=0.3, process_noise=2.5).constants()
    dt = k.slot_s
    g = transition_matrix(dt)
    q = process_noise_cov(dt, k.process_noise)
    m = np.array([[4.0, 0.7], [0.7, 1.5]])
    np.testing.assert_allclose(predict_state(10.0, -2.0, 0.4, 1.0, k),
                               g @ [10.0, -2.0] - [0.4, 1.0], rtol=1e-15)
    p11, p12, p22 = predict_cov(m[0, 0], m[0, 1], m[1, 1], k)
    np.testing.assert_allclose([[p11, p12], [p12, p22]], g @ m @ g.T + q, rtol=1e-14)
    # plane, state order (x, y, v_x, v_y)
    g4 = np.kron(g, np.eye(2))
    q4 = np.kron(q, np.eye(2))
    rng = np.random.default_rng(4)
    a = rng.normal(size=(4, 4))
    m4 = a @ a.T + 4 * np.eye(4)
    np.testing.assert_allclose(sym4_to_array(plane_predict_cov(sym4_from_array(m4), k)),
                               g4 @ m4 @ g4.T + q4, rtol=1e-13)
    i11, i12, i22 = inverse_2x2(m[0, 0], m[0, 1], m[1, 1])
    np.testing.assert_allclose([[i11, i12], [i12, i22]], np.linalg.inv(m), rtol=1e-14)


@pytest.mark.parametrize("x,v,h", [(28.0, 3.0, 50.0), (-7.0, -1.5, 40.25), (300.0, 9.0, 60.0)])
def test_fisher_constants_give_the_fisher_terms(x, v, h):
    """K1..K3 of the design and the plane bounds: ι²/σ1² = K1 s⁻⁵, κ²/σ2² = K2 x² s⁻³,
    ν²/σ3² = K3 x² s⁻³, ζ²/σ3² = K3 H⁴ v² s⁻⁵ against the Jacobian and noise variances."""
    k = _k(h)
    iota, kappa, zeta, nu = jacobian_terms(x, v, k)
    s1, s2, s3 = noise_variances(x, k)
    h2, k1, k2, k3 = fisher_constants(h, k)
    s = x * x + h * h
    assert h2 == h * h
    assert k1 * s**-5 == pytest.approx(iota**2 / s1, rel=1e-13)
    assert k2 * x * x * s**-3 == pytest.approx(kappa**2 / s2, rel=1e-13)
    assert k3 * x * x * s**-3 == pytest.approx(nu**2 / s3, rel=1e-13)
    assert k3 * h2 * h2 * v * v * s**-5 == pytest.approx(zeta**2 / s3, rel=1e-13)


# ---------------------------------------------------------------------------- radar: h
@pytest.mark.parametrize("x,v,h", [(28.0, 3.0, 50.0), (1.0, -2.0, 10.0), (300.0, 0.5, 120.0)])
def test_measurement_matches_printed_formulas(x, v, h):
    elev, tau, mu = measurement(x, v, _k(h, rate_threshold_bps_hz=0.0))
    d = math.sqrt(x * x + h * h)
    assert elev == pytest.approx(math.atan(h / x), rel=1e-15)
    assert tau == pytest.approx(2 * d / C, rel=1e-15)
    assert mu == pytest.approx(-2 * FC * v * x / (C * d), rel=1e-14)


def test_elevation_continuous_at_zero_and_defined_for_negative_x():
    k = _k()
    e0, _, mu0 = measurement(0.0, 5.0, k)
    assert e0 == pytest.approx(math.pi / 2, rel=1e-15)
    assert mu0 == 0.0
    for eps in (1e-9, 1e-6, 1e-3):
        ep, _, _ = measurement(eps, 0.0, k)
        em, _, _ = measurement(-eps, 0.0, k)
        assert abs(ep - math.pi / 2) < 2 * eps / 50.0
        assert abs(em - math.pi / 2) < 2 * eps / 50.0
    # x < 0: the object is behind the UAV, φ = π - arctan(H/|x|) in (π/2, π)
    em, _, _ = measurement(-30.0, 0.0, k)
    assert em == pytest.approx(math.pi - math.atan(50.0 / 30.0), rel=1e-15)
    # delay is even in x, Doppler odd
    _, tp, mp = measurement(30.0, 2.0, k)
    _, tm, mm = measurement(-30.0, 2.0, k)
    assert tp == tm and mp == -mm


def test_measurement_broadcasts():
    x = np.linspace(-100, 100, 7)
    elev, tau, mu = measurement(x, 2.0, _k())
    assert elev.shape == tau.shape == mu.shape == (7,)
    assert np.all(np.diff(elev) < 0)  # φ decreases as the object moves ahead


# ------------------------------------------------------------------------ radar: Jacobian
def _fd_jacobian(x, v, k):
    """Central finite differences of h, shape (3, 2)."""
    hx = 1e-4 * max(1.0, abs(x))
    hv = 1e-4 * max(1.0, abs(v))
    f = lambda a, b: np.array(measurement(a, b, k))  # noqa: E731
    return np.stack([(f(x + hx, v) - f(x - hx, v)) / (2 * hx),
                     (f(x, v + hv) - f(x, v - hv)) / (2 * hv)], axis=-1)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-400, 400), v=st.floats(-40, 40), h=st.floats(5, 300))
def test_jacobian_matches_finite_differences(x, v, h):
    k = _k(h, rate_threshold_bps_hz=0.0)
    num = _fd_jacobian(x, v, k)
    ana = jacobian(x, v, k)
    assert ana.shape == (3, 2)
    # each entry relative to its natural size (its maximum over x): 1/H, 2/c, 2 f_c/c·(|v|/H, 1)
    scale = np.array([[1 / h, 1.0], [2 / C, 1.0],
                      [2 * FC * max(abs(v), 1.0) / (C * h), 2 * FC / C]])
    np.testing.assert_allclose(ana / scale, num / scale, rtol=0, atol=1e-7)
    iota, kappa, zeta, nu = jacobian_terms(x, v, k)
    np.testing.assert_array_equal(ana, [[iota, 0], [kappa, 0], [zeta, nu]])


def test_jacobian_matches_printed_formulas_except_iota_sign():
    """Evidence for erratum E1: ∂φ/∂x = -H/d², the paper's ι = +H/d² has the wrong sign."""
    x, v, h = 28.0, 3.0, 50.0
    k = _k(h)
    d2 = x * x + h * h
    iota, kappa, zeta, nu = jacobian_terms(x, v, k)
    paper_iota = h / d2
    assert kappa == pytest.approx(2 * x / (C * math.sqrt(d2)), rel=1e-14)
    assert zeta == pytest.approx(-2 * FC * v * h * h / (C * d2**1.5), rel=1e-14)
    assert nu == pytest.approx(-2 * FC * x / (C * math.sqrt(d2)), rel=1e-14)
    assert iota == pytest.approx(-paper_iota, rel=1e-14)
    fd = _fd_jacobian(x, v, k)[0, 0]
    assert fd == pytest.approx(-paper_iota, rel=1e-7)
    assert fd < 0 < paper_iota


def test_jacobian_broadcast_shape():
    x = np.linspace(-50, 50, 5)
    assert jacobian(x, 1.0, _k()).shape == (5, 3, 2)
    assert jacobian(x, np.ones(5), _k()).shape == (5, 3, 2)


def test_jacobian_broadcasts_x_against_v():
    x = np.linspace(-50, 50, 5)
    assert jacobian(x[:, None], np.ones((1, 4)), _k()).shape == (5, 4, 3, 2)


# --------------------------------------------------------------------- radar: noise
@settings(max_examples=100, deadline=None)
@given(x=st.floats(-500, 500), h=st.floats(5, 300), a1=st.floats(0.05, 3))
def test_noise_variances_measuresigma_form(x, h, a1):
    """eq. ``measuresigma`` with G_r = β_r / d⁴ and sin φ, computed independently here."""
    k = _k(h, a1=a1, rate_threshold_bps_hz=0.0)
    d = math.hypot(x, h)
    g_r = BETA_R / d**4
    sin_phi = math.sin(math.atan2(h, x))
    s1 = a1**2 * SIG2 / (DENOM * g_r * sin_phi**2)
    s2 = (1.2e-7) ** 2 * SIG2 / (DENOM * g_r)
    s3 = 600.0**2 * SIG2 / (DENOM * g_r)
    got = noise_variances(x, k)
    np.testing.assert_allclose(got, [s1, s2, s3], rtol=1e-12)


@pytest.mark.parametrize("x", [0.0, 17.0, -60.0])
def test_noise_variances_pred_form(x):
    """eq. ``predMeaNoiVar``: σ_1² ∝ (H² + x²)³ / H², σ_{2,3}² ∝ (H² + x²)²."""
    h = 50.0
    s = h * h + x * x
    s1 = 1.0 * SIG2 * s**3 / (DENOM * BETA_R * h * h)
    s2 = 1.44e-14 * SIG2 * s**2 / (DENOM * BETA_R)
    s3 = 3.6e5 * SIG2 * s**2 / (DENOM * BETA_R)
    np.testing.assert_allclose(noise_variances(x, _k(h)), [s1, s2, s3], rtol=1e-12)


# ------------------------------------------------------------------------ communication
@pytest.mark.parametrize("x,h", [(0.0, 50.0), (30.0, 50.0), (-86.0, 50.0), (200.0, 20.0)])
def test_rate_and_snr_by_hand(x, h):
    k = _k(h, rate_threshold_bps_hz=0.0)
    g_c = LAM**2 / (16 * math.pi**2 * (x * x + h * h))
    snr_c = P_A * 32 * g_c / SIG2
    assert snr(x, k) == pytest.approx(snr_c, rel=1e-13)
    assert rate_bps_hz(x, k) == pytest.approx(math.log2(1 + snr_c), rel=1e-13)


def test_qos_radius_meets_threshold():
    p = SystemParams()
    k = p.constants()
    x_c = math.sqrt(P_A * LAM**2 * 32 / (16 * math.pi**2 * SIG2 * (2**11 - 1)) - 2500)
    assert k.qos_radius_m == pytest.approx(x_c, rel=1e-12)
    assert rate_bps_hz(x_c, k) == pytest.approx(11.0, abs=1e-12)
    assert rate_bps_hz(0.99 * x_c, k) > 11.0 > rate_bps_hz(1.01 * x_c, k)


def test_qos_radius_edge_cases():
    assert qos_radius(1e7, 50.0, 0.0) == math.inf
    assert math.isnan(qos_radius(1e3, 50.0, 11.0))  # infeasible
    g = 2.0**5 - 1
    assert qos_radius(g * 2500.0, 50.0, 5.0) == pytest.approx(0.0, abs=1e-4)
