"""Verification of the plane geometry's iterated EKF (estimation/ekf_plane.py).

Expected values come from independent computations, never from the code under test:

* a 60-digit mpmath iterated EKF in the covariance (Kalman-gain) form
  K = M_p Hᵀ (R + H M_p Hᵀ)⁻¹ with the same linearisation points, with h and the noise
  variances re-derived here from the raw SystemParams fields and the Jacobian by mpmath's
  numerical differentiation;
* the line geometry's ``iekf_update`` / ``ekf_predict`` (the reduction y ≡ 0, a4 → ∞);
* NumPy G M Gᵀ + Q_s for the prediction;
* over 10⁶ compiled slots of the linearised model, the χ²(4) law of the NEES (the filter is
  then exactly Bayesian) and eigenvalues of every covariance by LAPACK.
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
from uavisac.estimation.ekf import ekf_predict, iekf_update
from uavisac.estimation.ekf_plane import (
    PlaneEstimate,
    PlaneExtendedKalmanFilter,
    plane_ekf_predict,
    plane_ekf_update,
    plane_iekf_update,
    plane_iekf_update_info,
    plane_iekf_update_tol,
)
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.model.plane import (
    plane_jacobian_terms,
    plane_measurement,
    plane_noise_variances,
)
from uavisac.model.radar import measurement as line_measurement
from uavisac.model.radar import noise_variances as line_noise_variances
from uavisac.params import SystemParams
from uavisac.simulation.random import run_key, standard_normal, trial_key
from uavisac.sym4 import Sym4, sym4_from_array, sym4_inverse, sym4_to_array

PARAMS = SystemParams()
K = PARAMS.constants()
DT = PARAMS.slot_s
H0 = PARAMS.altitude_m
MP_DPS = 60
ITER = 2  # estimation.ekf.UPDATE_ITERATIONS


# --------------------------------------------------------------------------------- helpers
def _est(s, P):
    return PlaneEstimate(*(float(a) for a in s), sym4_from_array(P))


def _split(e):
    return np.array([e.x_m, e.y_m, e.vx_mps, e.vy_mps]), sym4_to_array(e.cov)


def _state_err(a, b, m):
    """Largest difference of states a, b in posterior standard deviations of m."""
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.sqrt(np.diag(m))))


def _cov_err(a, b):
    """max_ij |a_ij − b_ij| / sqrt(b_ii b_jj)."""
    d = np.sqrt(np.diag(b))
    return float(np.max(np.abs(np.asarray(a) - b) / np.outer(d, d)))


def _corr_cond(m):
    """Condition number of the correlation matrix of m."""
    d = np.sqrt(np.diag(m))
    return float(np.linalg.cond(m / np.outer(d, d)))


def _assert_close_to_reference(got_s, got_m, ref_s, ref_m, s_pred, P):
    """A backward-stable float update is off by ~eps · cond in σ units (cond: of the
    correlation matrices of the prior and the posterior), the state also by the step size
    (in σ) times that and by the float spacing of its value. Measured on 600 random cases:
    at most 1.7 and 6.7 times these bounds' eps terms; hypothesis later found a covariance
    at 145 times (seed 248, azimuth missing) and 2.9e3 times (seed 17699107, Doppler only:
    a rank-one information update): the margins here are 16 and 8192 (a wrong formula is
    off by > 1e-3)."""
    eps = np.finfo(float).eps
    cond = max(_corr_cond(ref_m), _corr_cond(P))
    sd = np.sqrt(np.diag(ref_m))
    step = float(np.max(np.abs(ref_s - s_pred) / sd))
    digits = float(np.max(np.abs(ref_s) / sd))
    assert _state_err(got_s, ref_s, ref_m) < 16 * eps * (cond * (1.0 + step) + digits)
    assert _cov_err(got_m, ref_m) < 8192 * eps * cond


def _random_spd(rng, log_sd_lo=-2.0, log_sd_hi=1.5, cond_corr=1e3):
    """A random SPD 4 × 4 matrix: standard deviations log-uniform, a random correlation
    matrix whose condition number is up to ~cond_corr."""
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    lam = np.exp(rng.uniform(0.0, math.log(cond_corr), 4))
    c = q @ np.diag(lam) @ q.T
    dc = np.sqrt(np.diag(c))
    c = c / np.outer(dc, dc)
    sd = 10.0 ** rng.uniform(log_sd_lo, log_sd_hi, 4)
    return c * np.outer(sd, sd)


# --------------------------------------------------------------- mpmath reference (60 digits)
def _mp_wrap(a):
    two_pi = 2 * mpmath.pi
    b = a - two_pi * mpmath.floor((a + mpmath.pi) / two_pi)
    return mpmath.pi if b == -mpmath.pi else b


def mp_iekf(s_pred, P, y, H, vz, iterations, params=PARAMS, dps=MP_DPS):
    """Iterated EKF in the covariance (Kalman-gain) form, Joseph update, at ``dps`` digits.

    s_{i+1} = s̆ + K_i (y − h(s_i) − H_i (s̆ − s_i)), K_i = M_p H_iᵀ (R + H_i M_p H_iᵀ)⁻¹,
    R = diag σ²(s̆); the Jacobian H_i by mpmath.diff of h at s_i. NaN components dropped.

    With both angles measured and s̆ within 3σ of the nadir the filter updates with the
    direction cosines (errata E22):
    the pair (φ, θ) is replaced by p_u = u·(a, b), p_t = t·(a, b), (a, b) = cos φ (cos θ,
    sin θ), with models u·(x, y)/d, t·(x, y)/d (u, t: radial and tangential unit vectors of
    s̆) and variances a1²/(K' G_r), a4²/(K' G_r) at s̆, re-derived here.
    """
    keep = [i for i in range(4) if not math.isnan(y[i])]
    if not keep:
        return np.array(s_pred, float), np.array(P, float)
    with mpmath.workdps(dps):
        h, var = mp_plane_model(params)
        Hm_ = mpmath.mpf(H)
        vzm = mpmath.mpf(vz)
        sp = [mpmath.mpf(float(a)) for a in s_pred]
        Pm = mpmath.matrix([[mpmath.mpf(float(P[i][j])) for j in range(4)] for i in range(4)])
        s2 = var(sp, Hm_)
        yv = [mpmath.mpf(float(v)) for v in y]
        dc = (0 in keep and 1 in keep
              and sp[0] ** 2 + sp[1] ** 2 < 9 * (mpmath.mpf(float(P[0][0]))
                                               + mpmath.mpf(float(P[1][1]))))
        if dc:
            rho = mpmath.sqrt(sp[0] ** 2 + sp[1] ** 2)
            ux, uy = (sp[0] / rho, sp[1] / rho) if rho > 0 else (mpmath.mpf(1), mpmath.mpf(0))
            am = mpmath.cos(yv[0]) * mpmath.cos(yv[1])
            bm = mpmath.cos(yv[0]) * mpmath.sin(yv[1])
            yv[0] = ux * am + uy * bm
            yv[1] = -uy * am + ux * bm
            d2p = sp[0] ** 2 + sp[1] ** 2 + Hm_ ** 2
            s2[0] = s2[0] * Hm_ ** 2 / d2p        # σ_φ² sin² φ
            s2[1] = s2[1] * (d2p - Hm_ ** 2) / d2p if rho > 0 else s2[0] * (
                mpmath.mpf(params.a4) / mpmath.mpf(params.a1)) ** 2  # σ_θ² cos² φ
            h_angles = h

            def h(s, H, vz, ref=None, h_angles=h_angles, ux=ux, uy=uy):
                out = h_angles(s, H, vz, ref)
                d = mpmath.sqrt(s[0] ** 2 + s[1] ** 2 + H * H)
                out[0] = (ux * s[0] + uy * s[1]) / d
                out[1] = (-uy * s[0] + ux * s[1]) / d
                return out
        Rm = mpmath.diag([s2[i] for i in keep])
        si = list(sp)
        for _ in range(iterations):
            ref = (si[0], si[1])
            hv = h(si, Hm_, vzm, ref)
            rows = []
            for i in keep:
                row = []
                for j in range(4):
                    def f(t, i=i, j=j, base=tuple(si), ref=ref):
                        s = list(base)
                        s[j] = t
                        return h(s, Hm_, vzm, ref)[i]
                    row.append(mpmath.diff(f, si[j]))
                rows.append(row)
            Hm = mpmath.matrix(rows)
            e = []
            for r, i in enumerate(keep):
                innov = yv[i] - hv[i]
                if i == 1 and not dc:
                    innov = _mp_wrap(innov)
                e.append(innov - sum(Hm[r, j] * (sp[j] - si[j]) for j in range(4)))
            e = mpmath.matrix(e)
            S = Rm + Hm * Pm * Hm.T
            Kg = Pm * Hm.T * mpmath.inverse(S)
            dx = Kg * e
            si = [sp[j] + dx[j] for j in range(4)]
            ikh = mpmath.eye(4) - Kg * Hm
            M = ikh * Pm * ikh.T + Kg * Rm * Kg.T
        M = (M + M.T) / 2
        return (np.array([float(a) for a in si]),
                np.array([[float(M[i, j]) for j in range(4)] for i in range(4)]))


def _measure(s, H, vz, z, k=K):
    """y = h(s) + σ(s) z at the true state (true noise variances)."""
    hv = np.array(plane_measurement(*s, H, vz, k))
    sv = np.array(plane_noise_variances(s[0], s[1], H, k))
    return hv + np.sqrt(sv) * np.asarray(z, float)


def _case(seed, nan_mask=None):
    """A random prediction (incl. x < 0, y < 0, v_z ≠ 0), prior, 1σ-scattered truth, y."""
    rng = np.random.default_rng(seed)
    s_pred = np.array([rng.uniform(-150, 150), rng.uniform(-150, 150), rng.uniform(-30, 30),
                       rng.uniform(-30, 30)])
    P = _random_spd(rng)
    H = rng.uniform(20.0, 150.0)
    vz = rng.uniform(-5.0, 5.0)
    truth = s_pred + np.linalg.cholesky(P) @ rng.standard_normal(4)
    y = _measure(truth, H, vz, rng.standard_normal(4))
    if nan_mask is not None:
        y[np.asarray(nan_mask, bool)] = np.nan
    return s_pred, P, H, vz, y


# ================================================================ 1. the update vs mpmath
@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 2**32 - 1), st.sampled_from([1, 2]))
def test_update_equals_mpmath_kalman_gain_form(seed, iterations):
    s_pred, P, H, vz, y = _case(seed)
    got_s, got_m = _split(plane_iekf_update(_est(s_pred, P), *y, H, vz, iterations, K))
    ref_s, ref_m = mp_iekf(s_pred, P, y, H, vz, iterations)
    _assert_close_to_reference(got_s, got_m, ref_s, ref_m, s_pred, P)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(0, 2**32 - 1),
       st.sampled_from([(0,), (1,), (2,), (3,), (0, 1), (1, 3), (0, 2, 3), (0, 1, 2)]))
def test_nan_components_equal_update_without_them(seed, missing):
    mask = np.zeros(4, bool)
    mask[list(missing)] = True
    s_pred, P, H, vz, y = _case(seed, mask)
    got_s, got_m = _split(plane_iekf_update(_est(s_pred, P), *y, H, vz, ITER, K))
    ref_s, ref_m = mp_iekf(s_pred, P, y, H, vz, ITER)
    assert np.all(np.isfinite(got_s)) and np.all(np.isfinite(got_m))
    _assert_close_to_reference(got_s, got_m, ref_s, ref_m, s_pred, P)


def test_mpmath_reference_is_sensitive():
    """The reference tells a wrong sign of the Doppler's H v_z term apart."""
    s_pred, P, H, vz, y = _case(5)
    ref_s, ref_m = mp_iekf(s_pred, P, y, H, vz, ITER)
    bad_s, _ = _split(plane_iekf_update(_est(s_pred, P), *y, H, -vz, ITER, K))
    assert _state_err(bad_s, ref_s, ref_m) > 1e-3


def test_all_nan_slot_is_prediction_only():
    s_pred, P, H, vz, _ = _case(3)
    pred = _est(s_pred, P)
    assert plane_iekf_update(pred, np.nan, np.nan, np.nan, np.nan, H, vz, ITER, K) == pred


def test_nan_component_is_not_ignored_silently():
    s_pred, P, H, vz, y = _case(4)
    full = _split(plane_iekf_update(_est(s_pred, P), *y, H, vz, ITER, K))[1]
    for i in range(4):
        yi = y.copy()
        yi[i] = np.nan
        part = _split(plane_iekf_update(_est(s_pred, P), *yi, H, vz, ITER, K))[1]
        assert _cov_err(part, full) > 1e-6


def test_one_iteration_is_the_plain_ekf_and_info_form_is_the_same():
    for seed in range(20):
        s_pred, P, H, vz, y = _case(seed)
        pred = _est(s_pred, P)
        assert plane_ekf_update(pred, *y, H, vz, K) == plane_iekf_update(pred, *y, H, vz, 1, K)
        assert (plane_iekf_update_info(pred, sym4_inverse(pred.cov), *y, H, vz, ITER, K)
                == plane_iekf_update(pred, *y, H, vz, ITER, K))


@pytest.mark.parametrize("tol", [1e-1, 1e-2, 1e-4, 1e-8])
def test_converged_update_stops_where_the_fixed_count_steps_say(tol):
    """plane_iekf_update_tol == the fixed-count update with i linearisations, i the first
    i >= 2 whose step from i − 1 is below tol posterior σ (NumPy: Δᵀ inv(M_i) Δ), or the
    maximum."""
    n_max = 6
    counts = []
    for seed in range(40):
        s_pred, P, H, vz, y = _case(seed)
        pred = _est(s_pred, P)
        info = sym4_inverse(pred.cov)
        fixed = [_split(plane_iekf_update_info(pred, info, *y, H, vz, i, K))
                 for i in range(1, n_max + 1)]
        stop = n_max
        for i in range(2, n_max + 1):
            d = fixed[i - 1][0] - fixed[i - 2][0]
            if d @ np.linalg.solve(fixed[i - 1][1], d) <= tol * tol * (1 + 1e-9):
                stop = i
                break
        got = plane_iekf_update_tol(pred, info, *y, H, vz, n_max, tol, K)
        ref = plane_iekf_update_info(pred, info, *y, H, vz, stop, K)
        assert got == ref, (seed, stop)
        counts.append(stop)
    # the wide random priors here need 2 to 6 (tol 0.1: 3 for most); the rule did stop early
    assert min(counts) >= 2 and sum(c < n_max for c in counts) >= 25
    assert plane_iekf_update_tol(pred, info, *y, H, vz, 3, 0.0, K) == \
        plane_iekf_update_info(pred, info, *y, H, vz, 3, K)


# ============================================================================ 2. azimuth wrap
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_azimuth_innovation_is_wrapped(sign):
    """A measurement at θ = ±(π − 1e-3) with the prediction at ∓(π − 1e-3): the innovation
    is ∓2e-3 rad, not ±(2π − 2e-3)."""
    rho = 40.0
    th_pred = -sign * (math.pi - 1e-3)
    th_meas = sign * (math.pi - 1e-3)
    s_pred = np.array([rho * math.cos(th_pred), rho * math.sin(th_pred), 1.0, -2.0])
    P = np.diag([1.0, 1.0, 0.3, 0.3])
    y = np.array(plane_measurement(*s_pred, H0, 0.0, K))
    y[1] = th_meas
    got_s, got_m = _split(plane_iekf_update(_est(s_pred, P), *y, H0, 0.0, ITER, K))
    # the same measurement written without the jump (th_meas − 2π·sign)
    y2 = y.copy()
    y2[1] = th_meas - sign * 2.0 * math.pi
    alt_s, _ = _split(plane_iekf_update(_est(s_pred, P), *y2, H0, 0.0, ITER, K))
    np.testing.assert_allclose(got_s, alt_s, rtol=0, atol=1e-12)
    ref_s, ref_m = mp_iekf(s_pred, P, y, H0, 0.0, ITER)
    assert _state_err(got_s, ref_s, ref_m) < 1e-9
    # the estimate turned by (almost) the whole small innovation, across the ±π cut
    th_post = math.atan2(got_s[1], got_s[0])
    step = math.remainder(th_post - th_pred, 2 * math.pi)
    assert 1.9e-3 < -sign * step < 2.0e-3  # the measured direction is 2e-3 rad away
    assert np.linalg.norm(got_s[:2] - s_pred[:2]) < 0.1


# ================================================================ 3. reduction to the line
@pytest.mark.parametrize("seed", range(12))
def test_reduction_to_the_line_iekf(seed):
    """a4 → ∞, y = v_y = v_z = 0, axes uncorrelated: the (x, v_x) part of the plane update
    is the line geometry's iekf_update (elevation π − φ for x < 0, see model/plane.py)."""
    k = PARAMS.replace(a4=1e12).constants()
    rng = np.random.default_rng(seed)
    xp = rng.uniform(5.0, 150.0) * (1 if seed % 3 else -1)
    vp = rng.uniform(-20.0, 20.0)
    sx, sv, r = 10 ** rng.uniform(-1.5, 1.0), 10 ** rng.uniform(-1.0, 0.5), rng.uniform(-.9, .9)
    p11, p12, p22 = sx * sx, r * sx * sv, sv * sv
    truth = (xp + sx * rng.standard_normal(), vp + sv * rng.standard_normal())
    hv = np.array(line_measurement(*truth, k))
    y = hv + np.sqrt(np.array(line_noise_variances(truth[0], k))) * rng.standard_normal(3)
    line = iekf_update(xp, vp, p11, p12, p22, *y, ITER, k)
    P = np.zeros((4, 4))
    P[np.ix_([0, 2], [0, 2])] = [[p11, p12], [p12, p22]]
    P[np.ix_([1, 3], [1, 3])] = [[2.0, 0.1], [0.1, 0.5]]
    y_elev = y[0] if xp > 0 else math.pi - y[0]
    post = plane_iekf_update(_est([xp, 0.0, vp, 0.0], P), y_elev, 0.0, y[1], y[2], H0, 0.0,
                             ITER, k)
    got = (post.x_m, post.vx_mps, post.cov.m00, post.cov.m02, post.cov.m22)
    np.testing.assert_allclose(got[:2], line[:2], rtol=1e-12)
    m = np.sqrt([line[2], line[4]])
    assert abs(got[2] - line[2]) / line[2] < 1e-12
    assert abs(got[4] - line[4]) / line[4] < 1e-12
    assert abs(got[3] - line[3]) / (m[0] * m[1]) < 1e-12
    # the y-axis learnt nothing (its prior block is returned up to rounding)
    np.testing.assert_allclose([post.cov.m11, post.cov.m13, post.cov.m33], [2.0, 0.1, 0.5],
                               rtol=1e-12)


def test_prediction_reduces_to_the_line_bit_for_bit_and_equals_numpy():
    rng = np.random.default_rng(1)
    for _ in range(50):
        s = rng.uniform(-50, 50, 4)
        M = _random_spd(rng)
        u = rng.normal(0, 2, 2)
        pred = plane_ekf_predict(_est(s, M), u[0] * DT, u[0], u[1] * DT, u[1], K)
        lx = ekf_predict(s[0], s[2], M[0, 0], M[0, 2], M[2, 2], u[0] * DT, u[0], K)
        ly = ekf_predict(s[1], s[3], M[1, 1], M[1, 3], M[3, 3], u[1] * DT, u[1], K)
        c = pred.cov
        assert (pred.x_m, pred.vx_mps, c.m00, c.m02, c.m22) == lx
        assert (pred.y_m, pred.vy_mps, c.m11, c.m13, c.m33) == ly
        # NumPy: G M Gᵀ + Q_s with G = [[I, ΔT I], [0, I]], Q_s per axis, axes (x, y, vx, vy)
        g2, q2 = transition_matrix(DT), process_noise_cov(DT, PARAMS.process_noise)
        G = np.kron(g2, np.eye(2))
        Q = np.kron(q2, np.eye(2))
        ref_s = G @ s - np.array([u[0] * DT, u[1] * DT, u[0], u[1]])
        ref_m = G @ M @ G.T + Q
        got_s, got_m = _split(pred)
        np.testing.assert_allclose(got_s, ref_s, rtol=1e-14, atol=1e-12)
        assert _cov_err(got_m, ref_m) < 1e-13


# ======================================================================= 4. the filter class
def test_class_equals_kernels_and_rejects_bad_prior():
    P0 = np.diag([1.0, 2.0, 0.25, 0.5])
    P0[0, 1] = P0[1, 0] = 0.3
    from uavisac.estimation.ekf_plane import PLANE_UPDATE_ITERATIONS

    assert PlaneExtendedKalmanFilter(PARAMS, np.zeros(4), P0).iterations == \
        PLANE_UPDATE_ITERATIONS
    f = PlaneExtendedKalmanFilter(PARAMS, [30.0, -5.0, 1.0, 2.0], P0, iterations=ITER)
    e = _est([30.0, -5.0, 1.0, 2.0], P0)
    rng = np.random.default_rng(2)
    for n in range(20):
        u = rng.normal(0, 1, 2)
        f.predict(u[0] * DT, u[0], u[1] * DT, u[1])
        e = plane_ekf_predict(e, u[0] * DT, u[0], u[1] * DT, u[1], K)
        y = _measure(_split(e)[0] + rng.normal(0, 0.1, 4), H0, 0.0, rng.standard_normal(4))
        if n == 5:
            y[:] = np.nan
        f.update(y)
        e = plane_iekf_update(e, *y, H0, 0.0, ITER, K)
        assert f.estimate == e
    s, P = _split(e)
    assert f.s.tolist() == s.tolist() and f.P.tolist() == P.tolist()
    for bad in (np.diag([1.0, -1.0, 1.0, 1.0]), np.ones((4, 4)), np.full((4, 4), np.nan)):
        with pytest.raises(ValueError, match="not symmetric positive definite"):
            PlaneExtendedKalmanFilter(PARAMS, np.zeros(4), bad)
    with pytest.raises(ValueError, match="iterations"):
        PlaneExtendedKalmanFilter(PARAMS, np.zeros(4), np.eye(4), iterations=0)


# ========================================================================= 5. numba == Python
@numba.njit(error_model="numpy")
def _compiled(inp, iterations, k):
    out = np.empty((inp.shape[0], 14))
    for i in range(inp.shape[0]):
        r = inp[i]
        e = PlaneEstimate(r[0], r[1], r[2], r[3], Sym4(r[4], r[5], r[6], r[7], r[8], r[9],
                                                       r[10], r[11], r[12], r[13]))
        post = plane_iekf_update(e, r[14], r[15], r[16], r[17], r[18], r[19], iterations, k)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = post.x_m, post.y_m, post.vx_mps, post.vy_mps
        c = post.cov
        out[i, 4:] = (c.m00, c.m01, c.m02, c.m03, c.m11, c.m12, c.m13, c.m22, c.m23, c.m33)
    return out


def test_numba_equals_python():
    rows = []
    for seed in range(300):
        s_pred, P, H, vz, y = _case(seed, np.random.default_rng(seed + 7).random(4) < 0.1)
        rows.append([*s_pred, *sym4_from_array(P), *y, H, vz])
    inp = np.array(rows)
    got = _compiled(inp, ITER, K)
    assert np.all(np.isfinite(got))
    for r, g in zip(inp, got, strict=True):
        pred = PlaneEstimate(*r[:4], Sym4(*r[4:14]))
        ref_s, ref_m = _split(plane_iekf_update(pred, *r[14:18], r[18], r[19], ITER, K))
        # compiled and interpreted arithmetic differ in rounding only (libm, operation order)
        _assert_close_to_reference(g[:4], sym4_to_array(Sym4(*g[4:])), ref_s, ref_m, r[:4],
                                   sym4_to_array(Sym4(*r[4:14])))


# ============================================= 6. 10⁶ slots: SPD and consistency (compiled)
@numba.njit(error_model="numpy")
def _ldl_nees(c, e0, e1, e2, e3, a, lo, dg, u):
    """LDLᵀ factorisation of the Sym4 c by Gaussian elimination (no square roots; another
    algorithm than sym4's Cholesky): all pivots > 0 ⟺ c is positive definite (Sylvester).
    Returns (smallest pivot, eᵀ c⁻¹ e) using the work arrays a, lo, dg, u."""
    a[0, 0], a[0, 1], a[0, 2], a[0, 3] = c.m00, c.m01, c.m02, c.m03
    a[1, 1], a[1, 2], a[1, 3], a[2, 2], a[2, 3], a[3, 3] = (c.m11, c.m12, c.m13, c.m22,
                                                            c.m23, c.m33)
    a[1, 0], a[2, 0], a[3, 0], a[2, 1], a[3, 1], a[3, 2] = (c.m01, c.m02, c.m03, c.m12,
                                                            c.m13, c.m23)
    u[0], u[1], u[2], u[3] = e0, e1, e2, e3
    for j in range(4):
        d = a[j, j]
        for m in range(j):
            d -= lo[j, m] * lo[j, m] * dg[m]
        dg[j] = d
        for i in range(j + 1, 4):
            t = a[i, j]
            for m in range(j):
                t -= lo[i, m] * lo[j, m] * dg[m]
            lo[i, j] = t / d
    nees = 0.0
    for i in range(4):
        for m in range(i):
            u[i] -= lo[i, m] * u[m]
        nees += u[i] * u[i] / dg[i]
    return min(dg[0], dg[1], dg[2], dg[3]), nees


@numba.njit(error_model="numpy")
def _long_run(kt, k, tkey, n_slots, n_batches, iterations, linearised, step_tol):
    """The filter alone in a loop: CV truth with process noise on each axis, a control that
    steers the prediction towards (30, 10) m, an altitude profile H_n = 50 + 10 sin(2πn/500)
    m with v_z = (H_n − H_{n−1})/ΔT, measurements of the truth (true variances) or of the
    linearised model at the prediction, y = h(s̆) + H(s̆)(s − s̆) + σ(s̆) z (the model the
    one-step EKF linearises to: it is then exactly Bayesian and NEES ~ χ²(4)); the update
    plane_iekf_update_tol(iterations, step_tol) (step_tol = 0: fixed count).

    Returns the count of covariances (M_p and M) that are not positive definite, the
    smallest ratio of the smallest to the largest LDLᵀ pivot of M (the pivots lie in
    [λ_min, λ_max]: a collapse of the ratio would show a near-singular M), NEES batch means,
    the largest NEES and the range of ρ.
    """
    dt = k.slot_s
    q = kt.process_noise
    l11 = np.sqrt(q * dt**3 / 3.0)
    l21 = q * dt**2 / 2.0 / l11
    l22 = np.sqrt(q * dt - l21 * l21)
    tx, ty, tvx, tvy = 30.0, 10.0, 0.0, 0.0
    est = PlaneEstimate(tx + 1.0 * standard_normal(tkey, 0, 0),
                        ty + 1.0 * standard_normal(tkey, 0, 1),
                        tvx + 0.5 * standard_normal(tkey, 0, 2),
                        tvy + 0.5 * standard_normal(tkey, 0, 3),
                        Sym4(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.25, 0.0, 0.25))
    a = np.zeros((4, 4))
    lo = np.zeros((4, 4))
    dg = np.zeros(4)
    u = np.zeros(4)
    bad = 0
    min_ratio = 1.0
    batch = n_slots // n_batches
    nees_b = np.zeros(n_batches)
    nees_max = 0.0
    rho_lo = 1e300
    rho_hi = 0.0
    h_old = 50.0
    for n in range(1, n_slots + 1):
        h = 50.0 + 10.0 * np.sin(2.0 * np.pi * n / 500.0)
        vz = (h - h_old) / dt
        h_old = h
        dvx = est.vx_mps + (est.x_m - 30.0)
        dvy = est.vy_mps + (est.y_m - 10.0)
        z0 = standard_normal(tkey, n, 0)
        z1 = standard_normal(tkey, n, 1)
        z2 = standard_normal(tkey, n, 2)
        z3 = standard_normal(tkey, n, 3)
        tx = tx + dt * tvx - dt * dvx + l11 * z0
        tvx = tvx - dvx + l21 * z0 + l22 * z1
        ty = ty + dt * tvy - dt * dvy + l11 * z2
        tvy = tvy - dvy + l21 * z2 + l22 * z3
        rho = np.sqrt(tx * tx + ty * ty)
        rho_lo = min(rho_lo, rho)
        rho_hi = max(rho_hi, rho)
        pred = plane_ekf_predict(est, dvx * dt, dvx, dvy * dt, dvy, k)
        if linearised:
            px, py, pvx, pvy = pred.x_m, pred.y_m, pred.vx_mps, pred.vy_mps
            m1, m2, m3, m4 = plane_measurement(px, py, pvx, pvy, h, vz, kt)
            jt = plane_jacobian_terms(px, py, pvx, pvy, h, vz, kt)
            ex, ey, evx, evy = tx - px, ty - py, tvx - pvx, tvy - pvy
            m1 += jt.elev_x * ex + jt.elev_y * ey
            m2 += jt.azim_x * ex + jt.azim_y * ey
            m3 += jt.delay_x * ex + jt.delay_y * ey
            m4 += jt.dopp_x * ex + jt.dopp_y * ey + jt.dopp_vx * evx + jt.dopp_vy * evy
            s1, s2, s3, s4 = plane_noise_variances(px, py, h, kt)
        else:
            m1, m2, m3, m4 = plane_measurement(tx, ty, tvx, tvy, h, vz, kt)
            s1, s2, s3, s4 = plane_noise_variances(tx, ty, h, kt)
        y1 = m1 + np.sqrt(s1) * standard_normal(tkey, n, 4)
        y2 = m2 + np.sqrt(s2) * standard_normal(tkey, n, 5)
        y3 = m3 + np.sqrt(s3) * standard_normal(tkey, n, 6)
        y4 = m4 + np.sqrt(s4) * standard_normal(tkey, n, 7)
        est = plane_iekf_update_tol(pred, sym4_inverse(pred.cov), y1, y2, y3, y4, h, vz,
                                    iterations, step_tol, k)
        piv_p, _ = _ldl_nees(pred.cov, 0.0, 0.0, 0.0, 0.0, a, lo, dg, u)
        piv, nees = _ldl_nees(est.cov, tx - est.x_m, ty - est.y_m, tvx - est.vx_mps,
                              tvy - est.vy_mps, a, lo, dg, u)
        if not (piv_p > 0.0 and piv > 0.0):
            bad += 1
            continue
        min_ratio = min(min_ratio, piv / max(dg[0], dg[1], dg[2], dg[3]))
        nees_max = max(nees_max, nees)
        j = (n - 1) // batch
        if j < n_batches:
            nees_b[j] += nees / batch
    return bad, min_ratio, nees_b, nees_max, rho_lo, rho_hi


N_LONG = 1_000_000


def _key(seed):
    """Trial key; the uint64 wrap-around of SplitMix64 warns in Python mode (intended)."""
    with np.errstate(over="ignore"):
        return trial_key(run_key(seed), 0)


def _nees_in_band(nees_b, dof=4):
    """NEES of a 4-D state is χ²(4), mean 4; the standard error from batch means (it
    includes the slot-to-slot correlation of the errors)."""
    mean = nees_b.mean()
    se = nees_b.std(ddof=1) / math.sqrt(len(nees_b))
    assert se < 0.02
    assert abs(mean - dof) < 4.0 * se, (mean, se)


def test_million_slots_spd_and_consistent_on_the_linearised_model():
    """Measured: NEES 3.9998 ± 0.0029, largest 29.6, pivot ratio ≥ 7e-4, ρ in [30.7, 32.6]."""
    bad, min_ratio, nees_b, nees_max, rho_lo, rho_hi = _long_run(
        K, K, _key(20261213), N_LONG, 1000, 1, True, 0.0)
    assert bad == 0
    assert min_ratio > 1e-4
    assert 1.0 < rho_lo and rho_hi < 100.0  # the geometry stays meaningful (near (30, 10))
    _nees_in_band(nees_b)
    # P(χ²(4) > 60) ≈ 1e-11 per slot
    assert nees_max < 60.0


def test_million_slots_spd_on_the_paper_model_iterated():
    """y = h(s) + noise, two linearisations (the closed loop's setting): M stays SPD and the
    NEES stays near its χ²(4) mean (the second iteration removes most of the Doppler's
    linearisation error, as in the line geometry). Measured: NEES 4.045 ± 0.003; with one
    linearisation (the plain EKF) 26.6 ± 0.07: the poorly observed tangential velocity
    (σ ≈ 1 m/s) times the position error makes the bilinear Doppler term large."""
    bad, min_ratio, nees_b, _, rho_lo, rho_hi = _long_run(
        K, K, _key(20261214), N_LONG, 1000, ITER, False, 0.0)
    assert bad == 0
    assert min_ratio > 1e-4
    assert 1.0 < rho_lo and rho_hi < 100.0
    assert 3.9 < nees_b.mean() < 4.2


def test_million_slots_converged_update_on_the_paper_model():
    """At most 4 linearisations, stopping at steps below 1e-2 σ: the NEES of the fixed
    2-linearisation filter (measured 4.045 ± 0.003 both), SPD throughout."""
    bad, min_ratio, nees_b, _, _, _ = _long_run(K, K, _key(20261214), N_LONG, 1000, 4, False,
                                                1e-2)
    assert bad == 0 and min_ratio > 1e-4
    assert 3.9 < nees_b.mean() < 4.2


@pytest.mark.parametrize("field", ["process_noise", "var_scale_1", "var_scale_3", "var_scale_4"])
def test_nees_check_is_sensitive(field):
    """A truth with 2× the process or measurement noise the filter assumes fails the band."""
    k_truth = K._replace(**{field: 2 * getattr(K, field)})
    nees_b = _long_run(k_truth, K, _key(7), 100_000, 100, 1, True, 0.0)[2]
    se = nees_b.std(ddof=1) / math.sqrt(len(nees_b))
    assert nees_b.mean() - 4.0 > 6.0 * se  # the band above allows 4 se


@numba.njit(error_model="numpy")
def _first_slot_nees(k, rkey, n_trials, x0, sd, max_iterations, step_tol):
    """NEES after the first update of trials started from the reference prior (truth =
    (x0, 0, 0, 0) + sd·z, P_0 = sd² I, CV truth with process noise, zero control)."""
    dt = k.slot_s
    q = k.process_noise
    l11 = np.sqrt(q * dt**3 / 3.0)
    l21 = q * dt**2 / 2.0 / l11
    l22 = np.sqrt(q * dt - l21 * l21)
    h = k.altitude_m
    out = np.zeros(n_trials)
    a = np.zeros((4, 4))
    lo = np.zeros((4, 4))
    dg = np.zeros(4)
    u = np.zeros(4)
    for tr in range(n_trials):
        tkey = trial_key(rkey, tr)
        for j in range(4):
            u[j] = standard_normal(tkey, 0, j)
        vx0 = sd * u[2]
        vy0 = sd * u[3]
        w0 = standard_normal(tkey, 1, 0)
        w2 = standard_normal(tkey, 1, 2)
        tx = x0 + sd * u[0] + dt * vx0 + l11 * w0
        tvx = vx0 + l21 * w0 + l22 * standard_normal(tkey, 1, 1)
        ty = sd * u[1] + dt * vy0 + l11 * w2
        tvy = vy0 + l21 * w2 + l22 * standard_normal(tkey, 1, 3)
        s2 = sd * sd
        est = PlaneEstimate(x0, 0.0, 0.0, 0.0, Sym4(s2, 0.0, 0.0, 0.0, s2, 0.0, 0.0, s2, 0.0, s2))
        pred = plane_ekf_predict(est, 0.0, 0.0, 0.0, 0.0, k)
        m1, m2, m3, m4 = plane_measurement(tx, ty, tvx, tvy, h, 0.0, k)
        v1, v2, v3, v4 = plane_noise_variances(tx, ty, h, k)
        e = plane_iekf_update_tol(pred, sym4_inverse(pred.cov),
                                  m1 + np.sqrt(v1) * standard_normal(tkey, 1, 4),
                                  m2 + np.sqrt(v2) * standard_normal(tkey, 1, 5),
                                  m3 + np.sqrt(v3) * standard_normal(tkey, 1, 6),
                                  m4 + np.sqrt(v4) * standard_normal(tkey, 1, 7), h, 0.0,
                                  max_iterations, step_tol, k)
        out[tr] = _ldl_nees(e.cov, tx - e.x_m, ty - e.y_m, tvx - e.vx_mps, tvy - e.vy_mps,
                            a, lo, dg, u)[1]
    return out


def test_first_slot_needs_more_linearisations_and_the_converged_update_gives_them():
    """From the reference prior (σ = 1 m, 1 m/s per axis, 20 m ahead) the first update is
    overconfident with 2 linearisations (measured NEES 5.44 ± 0.04) and consistent to its
    linearisation with 3 or more (4.19 ± 0.02, the same for 3, 4 and 8); the converged
    update (at most 4, steps below 1e-2 σ) gives the 4-linearisation NEES (the reason for
    ``estimation.ekf_plane.PLANE_UPDATE_ITERATIONS = 3``, which gives the same)."""
    rkey = _key(5)
    n = 20_000
    two = _first_slot_nees(K, rkey, n, 20.0, 1.0, 2, 0.0)
    four = _first_slot_nees(K, rkey, n, 20.0, 1.0, 4, 0.0)
    conv = _first_slot_nees(K, rkey, n, 20.0, 1.0, 4, 1e-2)
    se = four.std() / math.sqrt(n)
    assert two.mean() > four.mean() + 20 * se
    assert abs(conv.mean() - four.mean()) < 0.1 * se
    assert 3.9 < four.mean() < 4.4
