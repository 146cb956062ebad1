"""Tests of the plane geometry's model, bounds and Sym4 kernels (model/plane.py,
bounds/plane.py, sym4.py).

Expected values come from independent computations: mpmath (40 digits) central differences
of a measurement function written here, noise variances from the raw parameter table,
NumPy matrix algebra (Hᵀ diag(w) H, inv, cholesky), the line geometry's kernels for the
reduction, never from the code under test.
"""

from __future__ import annotations

import math

import mpmath
import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plane_reference import mp_plane_model
from uavisac.bounds.pcrb import fisher_information
from uavisac.bounds.plane import (
    plane_fisher_information,
    plane_pcrb_from_information,
    plane_predicted_pcrb,
)
from uavisac.model.plane import (
    PlaneJacobian,
    plane_fisher_from_terms,
    plane_information_weights,
    plane_jacobian,
    plane_jacobian_terms,
    plane_measurement,
    plane_noise_variances,
    wrap_angle,
    wrap_angle_scalar,
)
from uavisac.model.radar import measurement, noise_variances
from uavisac.params import SystemParams
from uavisac.sym4 import (
    Lower4,
    Sym4,
    lower4_inverse,
    sym4_add,
    sym4_cholesky,
    sym4_diag,
    sym4_from_array,
    sym4_inverse,
    sym4_inverse_diag,
    sym4_inverse_factor,
    sym4_matvec,
    sym4_quadform,
    sym4_to_array,
)

PARAMS = SystemParams()
K = PARAMS.constants()
C = 3e8
FC = 30e9
P_A = 10.0  # 40 dBm in W
SIG2 = 1e-11  # -80 dBm in W
BETA_R = (C / FC) ** 2 * 100.0 / (64 * math.pi**3)
KSNR = P_A * 1e4 * 32 * 32 * BETA_R / SIG2  # K = P_A N_sym N_t N_r β_r / σ²
A = {"a1": 1.0, "a2": 1.2e-7, "a3": 600.0, "a4": 1.0}
EPS = np.finfo(float).eps

# coordinates 0 or of size >= 1e-6 m: a tiny y makes ∂μ/∂v_y = −2 f_c y/(c d) so small
# against μ that no difference quotient resolves it (the entry is checked relative to itself
# in the Fisher test)
coord = st.floats(-200.0, 200.0).filter(lambda v: v == 0.0 or abs(v) >= 1e-6)
speed = st.floats(-40.0, 40.0)
alt = st.floats(5.0, 300.0)
vz_s = st.floats(-10.0, 10.0)


# --------------------------------------------------------------------------- references
_H_MP, _ = mp_plane_model(PARAMS)


def _h_ref(s, H, vz, ref=None):
    """The plane measurement written from issue 8 (mpmath; tests/plane_reference.py)."""
    return _H_MP(s, H, vz, ref)


def _fd_jacobian(s, H, vz, dps=50):
    """Central differences of _h_ref in mpmath (step 1e-12 relative: truncation ~1e-24,
    cancellation ~1e-38 relative to h)."""
    with mpmath.workdps(dps):
        out = np.zeros((4, 4))
        sm = [mpmath.mpf(float(a)) for a in s]
        Hm, vzm = mpmath.mpf(float(H)), mpmath.mpf(float(vz))
        ref = (sm[0], sm[1]) if sm[0] or sm[1] else None
        for j in range(4):
            step = mpmath.mpf(10) ** -12 * max(1, abs(sm[j]))
            sp, sn = list(sm), list(sm)
            sp[j] += step
            sn[j] -= step
            hp, hn = _h_ref(sp, Hm, vzm, ref), _h_ref(sn, Hm, vzm, ref)
            for i in range(4):
                out[i, j] = float((hp[i] - hn[i]) / (2 * step))
        return out


def _var_ref(x, y, H, a=A):
    """Eq. measuresigma with the planar array: σ_i² = a_i² σ² / (P_A N_sym N_t N_r G_r g_i),
    G_r = β_r / d⁴, g = (sin²φ, cos²φ, 1, 1) for (φ, θ, τ, μ)."""
    d2 = x * x + y * y + H * H
    gr = BETA_R / d2**2
    den = P_A * 1e4 * 32 * 32 * gr / SIG2
    sin2 = H * H / d2
    cos2 = (x * x + y * y) / d2
    return np.array([a["a1"] ** 2 / (den * sin2), a["a4"] ** 2 / (den * cos2) if cos2 else np.inf,
                     a["a2"] ** 2 / den, a["a3"] ** 2 / den])


def _rows(jt):
    return np.array([[jt.elev_x, jt.elev_y, 0, 0], [jt.azim_x, jt.azim_y, 0, 0],
                     [jt.delay_x, jt.delay_y, 0, 0],
                     [jt.dopp_x, jt.dopp_y, jt.dopp_vx, jt.dopp_vy]], float)


# ================================================================ 1. measurement, Jacobian
@settings(max_examples=200, deadline=None)
@given(coord, coord, speed, speed, alt, vz_s)
def test_measurement_matches_formulas(x, y, vx, vy, h, vz):
    got = np.array(plane_measurement(x, y, vx, vy, h, vz, K))
    ref = np.array([float(v) for v in _h_ref(
        [mpmath.mpf(x), mpmath.mpf(y), mpmath.mpf(vx), mpmath.mpf(vy)], mpmath.mpf(h),
        mpmath.mpf(vz))])
    scale = np.array([1.0, 1.0, 2 * math.hypot(math.hypot(x, y), h) / C,
                      2 * FC / C * (math.hypot(vx, vy) + abs(vz) + 1.0)])
    assert -math.pi < got[1] <= math.pi  # also for y = −0.0 or tiny (atan2 gives −π)
    if x == 0.0 and y == 0.0:  # the azimuth of ρ = 0 is arbitrary (and carries no weight)
        got[1] = ref[1]
    got[1] = ref[1] + math.remainder(got[1] - ref[1], 2 * math.pi)  # −π ≡ π (rounded atan2)
    np.testing.assert_allclose(got / scale, ref / scale, rtol=0, atol=4 * EPS)


def test_azimuth_of_signed_zero_y_is_in_range():
    for x, y in ((-30.0, -0.0), (-30.0, 0.0), (-30.0, -1e-300), (-1e-300, -0.0),
                 (-1e-300, 0.0)):
        assert plane_measurement(x, y, 0.0, 0.0, 50.0, 0.0, K)[1] == math.pi
        assert _meas_compiled(x, y, 0.0, 0.0, 50.0, 0.0, K)[1] == math.pi
    az = plane_measurement(np.array([-1.0, -1.0, 1.0]), np.array([-0.0, -1e-3, 0.0]), 0.0,
                           0.0, 50.0, 0.0, K)[1]
    assert az.tolist() == [math.pi, math.atan2(-1e-3, -1.0), 0.0]


@settings(max_examples=100, deadline=None)
@given(coord, coord, speed, speed, alt, vz_s)
def test_jacobian_matches_mpmath_central_differences(x, y, vx, vy, h, vz):
    if math.hypot(x, y) < 1e-3:  # the cone point: see test_rho_zero_conventions
        x = 1e-3
    num = _fd_jacobian([x, y, vx, vy], h, vz)
    ana = plane_jacobian(x, y, vx, vy, h, vz, K)
    np.testing.assert_array_equal(ana, _rows(plane_jacobian_terms(x, y, vx, vy, h, vz, K)))
    # each row relative to its size
    scale = np.max(np.abs(num), axis=1, keepdims=True)
    assert np.all(scale > 0)
    np.testing.assert_allclose(ana / scale, num / scale, rtol=0, atol=1e-12)


def test_jacobian_check_is_sensitive():
    """A wrong Doppler x-derivative (without the −g x/d² term) fails the tolerance above."""
    x, y, vx, vy, h, vz = 30.0, -20.0, 3.0, -4.0, 50.0, 2.0
    num = _fd_jacobian([x, y, vx, vy], h, vz)
    jt = plane_jacobian_terms(x, y, vx, vy, h, vz, K)
    d = math.sqrt(x * x + y * y + h * h)
    wrong = -2 * FC / (C * d) * vx
    assert abs(wrong - num[3, 0]) > 1e-3 * abs(num[3, 0])
    assert abs(jt.dopp_x - num[3, 0]) < 1e-12 * np.max(np.abs(num[3]))


def test_rho_zero_conventions():
    """ρ = 0: no NaN, the azimuth row and weight are 0, u = (1, 0) for the elevation (the
    line geometry's derivative at x = 0), delay row 0, Doppler row its exact derivative."""
    h, vx, vy, vz = 50.0, 3.0, -2.0, 1.5
    for compiled in (False, True):
        if compiled:
            jt = _jac_compiled(0.0, 0.0, vx, vy, h, vz, K)
            w = _weights_compiled(0.0, 0.0, h, K)
        else:
            jt = plane_jacobian_terms(0.0, 0.0, vx, vy, h, vz, K)
            w = plane_information_weights(0.0, 0.0, h, K)
        assert np.all(np.isfinite(jt)) and np.all(np.isfinite(w))
        assert jt.azim_x == jt.azim_y == 0.0 and w[1] == 0.0
        assert jt.elev_x == -1.0 / h and jt.elev_y == 0.0
        assert jt.delay_x == jt.delay_y == 0.0
        num = _fd_jacobian([0.0, 0.0, vx, vy], h, vz)  # smooth rows: delay and Doppler
        np.testing.assert_allclose(_rows(jt)[3], num[3], rtol=1e-12, atol=0)
        # the line geometry's ι at x = 0 is the same
        assert jt.elev_x == pytest.approx(
            float(_line_iota(0.0, h)), rel=1e-15)
    j = plane_fisher_information(0.0, 0.0, vx, vy, h, vz, K)
    assert np.all(np.isfinite(j))
    pp, pv = plane_predicted_pcrb(0.0, 0.0, vx, vy, h, vz, sym4_diag(1.0, 1.0, 4.0, 4.0), K)
    assert np.isfinite(pp) and np.isfinite(pv) and 0 < pp < 2 and 0 < pv < 8
    with np.errstate(divide="ignore"):
        s = plane_noise_variances(np.float64(0.0), np.float64(0.0), h, K)
    assert s[1] == np.inf and np.all(np.isfinite([s[0], s[2], s[3]]))


def _line_iota(x, h):
    from uavisac.model.radar import jacobian_terms

    return jacobian_terms(x, 0.0, PARAMS.replace(altitude_m=h, rate_threshold_bps_hz=0.0)
                          .constants())[0]


# ======================================================= 2. noise variances, weights, Fisher
@settings(max_examples=200, deadline=None)
@given(coord, coord, alt, st.floats(0.05, 5.0))
def test_noise_variances_and_weights_from_the_parameter_table(x, y, h, a4):
    k = PARAMS.replace(a4=a4).constants()
    a = dict(A, a4=a4)
    ref = _var_ref(x, y, h, a)
    with np.errstate(divide="ignore"):
        got = np.array(plane_noise_variances(np.float64(x), np.float64(y), h, k))
    w = np.array(plane_information_weights(x, y, h, k))
    if x * x + y * y > 0:
        np.testing.assert_allclose(got, ref, rtol=1e-12)
        np.testing.assert_allclose(w, 1.0 / ref, rtol=1e-12)
    else:
        assert w[1] == 0.0
        np.testing.assert_allclose(w[[0, 2, 3]], 1.0 / ref[[0, 2, 3]], rtol=1e-12)
    # σ_θ² = a4² d⁶ / (K ρ²) as printed in issue 8
    d2 = x * x + y * y + h * h
    np.testing.assert_allclose(w[1], a4**-2 * KSNR * (x * x + y * y) / d2**3, rtol=1e-12)


@settings(max_examples=80, deadline=None)
@given(coord, coord, speed, speed, alt, vz_s)
def test_fisher_equals_numpy_HT_W_H_from_finite_differences(x, y, vx, vy, h, vz):
    if math.hypot(x, y) < 1e-3:
        x = 1e-3
    Hn = _fd_jacobian([x, y, vx, vy], h, vz)
    W = np.diag(1.0 / _var_ref(x, y, h))
    ref = Hn.T @ W @ Hn
    got = sym4_to_array(plane_fisher_information(x, y, vx, vy, h, vz, K))
    d = np.sqrt(np.diag(ref))
    d = np.where(d > 0, d, 1.0)  # e.g. J_33 = 0 at y = 0
    np.testing.assert_allclose(got / np.outer(d, d), ref / np.outer(d, d), rtol=0, atol=1e-11)
    # the from-terms form with the weights of the kernel is the same function
    jt = plane_jacobian_terms(x, y, vx, vy, h, vz, K)
    assert plane_fisher_from_terms(jt, *plane_information_weights(x, y, h, K)) == \
        plane_fisher_information(x, y, vx, vy, h, vz, K)


@settings(max_examples=150, deadline=None)
@given(coord, coord, speed, speed, alt, vz_s, st.integers(0, 2**32 - 1))
def test_predicted_pcrb_equals_numpy_inverse(x, y, vx, vy, h, vz, seed):
    """Both forms of the bound against numpy.linalg.inv of M_p⁻¹ + J: the 4 × 4 Cholesky
    form within 64 ε cond(M_p⁻¹ + J); the 2 × 2 block form (explicit inverses of the prior's
    velocity block and of Z, and the Schur complement Z0, which cancels when position and
    velocity information are strongly correlated) within 1024 ε max(cond(M_p⁻¹ + J),
    cond(M_p⁻¹)): on 20 000 random cases of this test's ranges its worst error was
    86 ε max(...) (relative 1.9e-10 at cond 1e4), the Cholesky form's 1 ε cond. On the
    closed loop's priors (cond ~1e3) both stay within 4e-12 of mpmath (README)."""
    prior = _random_spd(np.random.default_rng(seed), cond=1e4)
    info = np.linalg.inv(prior)
    info = 0.5 * (info + info.T)  # exactly symmetric: the kernels read its upper triangle
    J = sym4_to_array(plane_fisher_information(x, y, vx, vy, h, vz, K))
    Mb = np.linalg.inv(info + J)
    ref = (Mb[0, 0] + Mb[1, 1], Mb[2, 2] + Mb[3, 3])
    cond = np.linalg.cond(info + J)
    chol = plane_pcrb_from_information(sym4_from_array(info), sym4_from_array(J))
    blocks = plane_predicted_pcrb(x, y, vx, vy, h, vz, sym4_from_array(info), K)
    for got, tol in ((chol, 64 * EPS * cond),
                     (blocks, 1024 * EPS * max(cond, np.linalg.cond(info)))):
        for g, r in zip(got, ref, strict=True):
            assert abs(g - r) <= tol * r


def test_pcrb_block_form_at_the_nadir_and_with_climbing():
    """The block form's branch-free nadir convention (u = (1, 0), no azimuth at ρ = 0) and
    the H v_z Doppler term: equal to the Cholesky form of the kernel's own J there (both
    within their error bounds, ε times the condition numbers)."""
    rng = np.random.default_rng(5)
    for i in range(40):
        info = np.linalg.inv(_random_spd(rng, cond=1e3))
        info = 0.5 * (info + info.T)
        x, y = (0.0, 0.0) if i % 2 == 0 else rng.uniform(-30, 30, 2)
        vx, vy, vz = rng.uniform(-10, 10, 3)
        h = rng.uniform(20, 150)
        J = plane_fisher_information(x, y, vx, vy, h, vz, K)
        ref = plane_pcrb_from_information(sym4_from_array(info), J)
        got = plane_predicted_pcrb(x, y, vx, vy, h, vz, sym4_from_array(info), K)
        cond = max(np.linalg.cond(info + sym4_to_array(J)), np.linalg.cond(info))
        np.testing.assert_allclose(got, ref, rtol=1024 * EPS * cond)


# ============================================================ 3. reduction to the line
@settings(max_examples=150, deadline=None)
@given(st.floats(-300.0, 300.0).filter(lambda v: abs(v) > 1e-6), speed)
def test_reduction_of_fisher_to_the_line_geometry(x, v):
    """a4 → ∞, y = v_y = v_z = 0: the (x, v_x) block of J is the line's, to 1e-12 relative
    (x < 0 included: the elevation row changes sign, its square does not)."""
    k = PARAMS.replace(a4=1e12).constants()
    j = plane_fisher_information(x, 0.0, v, 0.0, k.altitude_m, 0.0, k)
    l11, l12, l22 = fisher_information(x, v, k)
    assert j.m00 == pytest.approx(l11, rel=1e-12)
    assert j.m22 == pytest.approx(l22, rel=1e-12)
    assert abs(j.m02 - l12) <= 1e-12 * math.sqrt(l11 * l22)
    # and the (x, v_x) block is decoupled from the y-axis
    assert j.m01 == j.m03 == j.m12 == j.m23 == 0.0


@settings(max_examples=150, deadline=None)
@given(st.floats(1e-6, 300.0), speed)
def test_reduction_of_measurement_and_variances_to_model_radar(x, v):
    got = plane_measurement(x, 0.0, v, 0.0, K.altitude_m, 0.0, K)
    e, t, m = measurement(x, v, K)
    assert got[0] == pytest.approx(e, rel=1e-15)
    assert got[1] == 0.0
    assert got[2] == pytest.approx(t, rel=1e-15)
    assert got[3] == pytest.approx(m, rel=1e-14, abs=1e-300)
    s = plane_noise_variances(x, 0.0, K.altitude_m, K)
    s1, s2, s3 = noise_variances(x, K)
    np.testing.assert_allclose([s[0], s[2], s[3]], [s1, s2, s3], rtol=1e-15)
    # x < 0: the line writes the elevation as π − φ
    gm = plane_measurement(-x, 0.0, v, 0.0, K.altitude_m, 0.0, K)
    assert gm[0] == pytest.approx(math.pi - measurement(-x, v, K)[0], rel=1e-14)


# ============================================================================= 4. Sym4
def _random_spd(rng, cond=1e6):
    """Random SPD 4 × 4 with eigenvalues log-uniform over [1, cond] and a random scale."""
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    lam = np.exp(rng.uniform(0.0, math.log(cond), 4))
    lam[0], lam[-1] = 1.0, cond  # the full condition number
    m = q @ np.diag(lam) @ q.T * 10.0 ** rng.uniform(-4, 4)
    return 0.5 * (m + m.T)


spd_seeds = st.integers(0, 2**32 - 1)
conds = st.sampled_from([1.0, 10.0, 1e3, 1e6, 1e9, 1e12])


@settings(max_examples=300, deadline=None)
@given(spd_seeds, conds)
def test_sym4_kernels_equal_numpy(seed, cond):
    rng = np.random.default_rng(seed)
    m = _random_spd(rng, cond)
    a = sym4_from_array(m)
    assert np.array_equal(sym4_to_array(a), np.triu(m) + np.triu(m, 1).T)
    # Cholesky: backward error (L Lᵀ = a) ~ eps ‖a‖, factor vs LAPACK ~ eps·cond
    L = sym4_cholesky(a)
    Lm = np.array([[L.l00, 0, 0, 0], [L.l10, L.l11, 0, 0], [L.l20, L.l21, L.l22, 0],
                   [L.l30, L.l31, L.l32, L.l33]])
    nrm = np.linalg.norm(m, 2)
    assert np.max(np.abs(Lm @ Lm.T - m)) <= 16 * EPS * nrm
    Lref = np.linalg.cholesky(m)
    # forward error of the factor: ~eps·sqrt(cond) typically, eps·cond in the worst case
    # (Higham, Accuracy and Stability, Thm 10.8); hypothesis found 21 eps·sqrt(cond) at 1e12
    assert np.max(np.abs(Lm - Lref)) <= 16 * EPS * cond * np.max(np.abs(Lref))
    # triangular inverse
    Wi = lower4_inverse(L)
    Wm = np.array([[Wi.l00, 0, 0, 0], [Wi.l10, Wi.l11, 0, 0], [Wi.l20, Wi.l21, Wi.l22, 0],
                   [Wi.l30, Wi.l31, Wi.l32, Wi.l33]])
    assert np.max(np.abs(Wm @ Lm - np.eye(4))) <= 16 * EPS * math.sqrt(cond)
    # the fused factor inverse: the same matrix up to rounding (~eps·cond relative: the
    # factor's error, eps·sqrt(cond), amplified by cond(L) = sqrt(cond))
    F = sym4_inverse_factor(a)
    Fm = np.array([[F.l00, 0, 0, 0], [F.l10, F.l11, 0, 0], [F.l20, F.l21, F.l22, 0],
                   [F.l30, F.l31, F.l32, F.l33]])
    Wref = np.linalg.inv(Lref)
    assert np.max(np.abs(Fm - Wref)) <= 16 * EPS * cond * np.max(np.abs(Wref))
    # inverse and its diagonal: relative to ‖a⁻¹‖, error ~ eps·cond
    inv = sym4_to_array(sym4_inverse(a))
    ref = np.linalg.inv(m)
    ninv = np.linalg.norm(ref, 2)
    assert np.array_equal(inv, inv.T)
    assert np.max(np.abs(inv - ref)) <= 32 * EPS * cond * ninv
    np.testing.assert_array_equal(sym4_inverse_diag(a), np.diag(inv))
    # positive definite output (whenever cond ≪ 1/eps)
    if cond <= 1e9:
        assert np.all(np.linalg.eigvalsh(inv) > 0)
    # matvec, quadform, add, diag
    v = rng.standard_normal(4)
    np.testing.assert_allclose(sym4_matvec(a, *v), m @ v, rtol=0, atol=8 * EPS * nrm * 4)
    assert abs(sym4_quadform(a, *v) - v @ m @ v) <= 16 * EPS * nrm * (v @ v)
    b = sym4_from_array(_random_spd(rng, 10.0))
    np.testing.assert_array_equal(sym4_to_array(sym4_add(a, b)),
                                  sym4_to_array(a) + sym4_to_array(b))
    np.testing.assert_array_equal(sym4_to_array(sym4_diag(*v)), np.diag(v))


def test_sym4_cholesky_of_indefinite_matrix_gives_nan():
    m = np.diag([1.0, 2.0, -1.0, 3.0])
    with np.errstate(invalid="ignore"):
        L = sym4_cholesky(sym4_from_array(m))
    assert math.isnan(L.l22)


# ================================================================================ 5. wrap
@settings(max_examples=500, deadline=None)
@given(st.floats(-1e3, 1e3))
def test_wrap_angle_range_and_equivalence(a):
    b = wrap_angle_scalar(a)
    assert -math.pi < b <= math.pi
    assert abs(math.remainder(a - b, 2 * math.pi)) <= 8 * EPS * max(1.0, abs(a))
    assert wrap_angle(a) == b


def test_wrap_angle_next_to_odd_multiples_of_pi():
    """The floor quotient rounds across the period boundary next to (2k+1)π: the result
    must still lie in (−π, π] (found by this test: −π − 4e-16 before the fix)."""
    pts = [np.nextafter(k * math.pi, s) for k in range(-11, 12, 2) for s in (-np.inf, np.inf)]
    pts += [k * math.pi for k in range(-11, 12)]
    got = wrap_angle(np.array(pts))
    assert np.all(got > -math.pi) and np.all(got <= math.pi)
    assert [wrap_angle_scalar(p) for p in pts] == got.tolist()
    assert wrap_angle_scalar(math.pi) == math.pi == wrap_angle_scalar(-math.pi)
    assert wrap_angle_scalar(np.nextafter(math.pi, 0.0)) == np.nextafter(math.pi, 0.0)


# ==================================================================== 6. compiled == Python
@numba.njit(error_model="numpy")
def _meas_compiled(x, y, vx, vy, h, vz, k):
    return plane_measurement(x, y, vx, vy, h, vz, k)


@numba.njit(error_model="numpy")
def _jac_compiled(x, y, vx, vy, h, vz, k):
    return plane_jacobian_terms(x, y, vx, vy, h, vz, k)


@numba.njit(error_model="numpy")
def _weights_compiled(x, y, h, k):
    return plane_information_weights(x, y, h, k)


@numba.njit(error_model="numpy")
def _all_compiled(inp, k):
    out = np.empty((inp.shape[0], 47))
    for i in range(inp.shape[0]):
        x, y, vx, vy, h, vz = inp[i, 0], inp[i, 1], inp[i, 2], inp[i, 3], inp[i, 4], inp[i, 5]
        r = inp[i, 6:16]
        prior = Sym4(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9])
        o = out[i]
        o[0], o[1], o[2], o[3] = plane_measurement(x, y, vx, vy, h, vz, k)
        o[4], o[5], o[6], o[7] = plane_noise_variances(x, y, h, k)
        o[8], o[9], o[10], o[11] = plane_information_weights(x, y, h, k)
        jt = plane_jacobian_terms(x, y, vx, vy, h, vz, k)
        for j in range(10):
            o[12 + j] = jt[j]
        f = plane_fisher_information(x, y, vx, vy, h, vz, k)
        for j in range(10):
            o[22 + j] = f[j]
        o[32], o[33] = plane_predicted_pcrb(x, y, vx, vy, h, vz, prior, k)
        v = sym4_inverse(prior)
        for j in range(10):
            o[34 + j] = v[j]
        o[44] = sym4_quadform(prior, x, y, vx, vy)
        o[45] = wrap_angle_scalar(x)
        o[46] = sym4_inverse_diag(prior)[3]
    return out


def test_compiled_equals_python():
    rng = np.random.default_rng(5)
    rows = []
    for _ in range(500):
        s = [*rng.uniform(-200, 200, 2), *rng.uniform(-40, 40, 2), rng.uniform(5, 300),
             rng.uniform(-10, 10)]
        rows.append(s + list(sym4_from_array(_random_spd(rng, 1e4))))
    inp = np.array(rows)
    got = _all_compiled(inp, K)
    assert np.all(np.isfinite(got))
    for r, g in zip(inp, got, strict=True):
        x, y, vx, vy, h, vz = r[:6]
        prior = Sym4(*r[6:16])
        ref = [*plane_measurement(x, y, vx, vy, h, vz, K), *plane_noise_variances(x, y, h, K),
               *plane_information_weights(x, y, h, K),
               *plane_jacobian_terms(x, y, vx, vy, h, vz, K),
               *plane_fisher_information(x, y, vx, vy, h, vz, K),
               *plane_predicted_pcrb(x, y, vx, vy, h, vz, prior, K), *sym4_inverse(prior),
               sym4_quadform(prior, x, y, vx, vy), wrap_angle_scalar(x),
               sym4_inverse_diag(prior)[3]]
        ref = np.array(ref)
        # libm and operation order differ in rounding only; the inverse by up to eps·cond
        tol = np.full(47, 1e-13)
        tol[[32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 46]] = 1e-13 * 1e4
        scale = np.abs(ref).copy()
        for base in (22, 34):  # Sym4 entries: relative to sqrt of the diagonals
            dg = ref[[base, base + 4, base + 7, base + 9]]
            idx = [(0, 0), (0, 1), (0, 2), (0, 3), (1, 1), (1, 2), (1, 3), (2, 2), (2, 3),
                   (3, 3)]
            for j, (p, q) in enumerate(idx):
                scale[base + j] = math.sqrt(dg[p] * dg[q])
        for j in range(12, 22):  # Jacobian entries: relative to their row's size
            row = {12: (12, 13), 13: (12, 13), 14: (14, 15), 15: (14, 15), 16: (16, 17),
                   17: (16, 17)}.get(j, (18, 19, 20, 21))
            scale[j] = max(abs(ref[i]) for i in row)
        d = np.abs(g - ref)
        assert np.all(d <= tol * np.where(scale > 0, scale, 1.0)), np.argmax(d / scale - tol)
    assert isinstance(plane_jacobian_terms(1.0, 2.0, 3.0, 4.0, 50.0, 0.0, K), PlaneJacobian)
    assert isinstance(sym4_cholesky(Sym4(*inp[0, 6:16])), Lower4)
