"""Verification of the EKF kernels and filter class (paper Sec. II-A, estimation/ekf.py).

Every expected number here comes from an independent computation, never from ekf.py:

* an mpmath reference at 60 digits in the paper's naive Kalman-gain form
  K = M_p Hᵀ (Q_m + H M_p Hᵀ)⁻¹, with h, the Jacobian (mpmath numerical differentiation) and
  the noise variances (eq. ``measuresigma`` from the raw SystemParams fields) all re-derived;
* a textbook NumPy Kalman update (Joseph form) in fully whitened units (measurement rows
  divided by σ, state expressed in units of chol(M_p)), where the naive form is accurate;
* the exact Bayesian posterior of the linearised (affine-Gaussian) model over a whole
  sequence, by a batch QR least-squares solve over the full trajectory;
* filterpy's ``ExtendedKalmanFilter`` on the same measurements (whitened and unscaled).
"""

from __future__ import annotations

import math

import mpmath
import numba
import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter as FilterpyEKF
from hypothesis import given, settings
from hypothesis import strategies as st

from uavisac.estimation.ekf import (
    ExtendedKalmanFilter,
    ekf_predict,
    ekf_update,
    iekf_update,
)
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.model.radar import jacobian, jacobian_terms, measurement, noise_variances
from uavisac.params import SystemParams
from uavisac.simulation.random import run_key, standard_normal, trial_key

PARAMS = SystemParams()
K = PARAMS.constants()
DT = PARAMS.slot_s
G = transition_matrix(DT)
QS = process_noise_cov(DT, PARAMS.process_noise)
MP_DPS = 60


# --------------------------------------------------------------------------------- helpers
def _cov(p11, p12, p22):
    return np.array([[p11, p12], [p12, p22]])


def _state_err(a, b, m):
    """Largest difference of the states a, b = (x, v) in posterior standard deviations."""
    return max(abs(a[0] - b[0]) / math.sqrt(m[0][0]), abs(a[1] - b[1]) / math.sqrt(m[1][1]))


def _state_rel(a, b):
    """Largest relative difference of the states a, b (relative to |b|; 0 where equal)."""
    return max(0.0 if a[i] == b[i] else abs(a[i] - b[i]) / abs(b[i]) for i in range(2))


def _cov_err(a, b):
    """max_ij |a_ij − b_ij| / sqrt(b_ii b_jj): relative error, correlation-scaled off-diagonal."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    d = np.sqrt(np.diag(b))
    return float(np.max(np.abs(a - b) / np.outer(d, d)))


def _post(out):
    """Kernel output (x, v, m11, m12, m22) as (state, covariance)."""
    x, v, m11, m12, m22 = out
    return (x, v), _cov(m11, m12, m22)


# --------------------------------------------------------------- mpmath reference (60 digits)
def _mp_model(params):
    """h(x), σ²(x) of eqs. MeasurementModel / measuresigma in mpmath from the raw parameters."""
    mpf = mpmath.mpf
    c = mpf(300000000)  # the paper's c
    H = mpf(params.altitude_m)
    fc = mpf(params.carrier_hz)

    def dbm_w(p):
        return mpf(10) ** ((mpf(p) - 30) / 10)

    lam = c / fc
    beta_r = lam**2 * mpf(params.rcs_m2) / (64 * mpmath.pi**3)
    denom0 = (dbm_w(params.tx_power_dbm) * params.n_symbols * params.n_tx * params.n_rx
              / dbm_w(params.radar_noise_dbm))
    a = [mpf(params.a1), mpf(params.a2), mpf(params.a3)]

    def h(x, v):
        d = mpmath.sqrt(x * x + H * H)
        return [mpmath.atan2(H, x), 2 * d / c, -2 * fc * v * x / (c * d)]

    def var(x):
        d2 = x * x + H * H
        gr = beta_r / d2**2
        sin2 = H * H / d2
        return [a[0] ** 2 / (denom0 * gr * sin2), a[1] ** 2 / (denom0 * gr),
                a[2] ** 2 / (denom0 * gr)]

    return h, var


def _mp_update(xp, vp, P, y, h, var):
    """One naive-form update on mpmath numbers: K = P Hᵀ (R + H P Hᵀ)⁻¹, Joseph form.

    xp, vp: mpf; P: 2 × 2 mpmath matrix; y: floats (NaN components dropped). The Jacobian
    is mpmath's numerical derivative of h, not the closed form of radar.py.
    """
    keep = [i for i in range(3) if not math.isnan(y[i])]
    if not keep:
        return xp, vp, P
    hx = h(xp, vp)
    s = var(xp)
    rows = [[mpmath.diff(lambda t, i=i: h(t, vp)[i], xp),
             mpmath.diff(lambda t, i=i: h(xp, t)[i], vp)] for i in keep]
    Hm = mpmath.matrix(rows)
    Rm = mpmath.diag([s[i] for i in keep])
    e = mpmath.matrix([mpmath.mpf(y[i]) - hx[i] for i in keep])
    S = Rm + Hm * P * Hm.T
    Kg = P * Hm.T * mpmath.inverse(S)
    xn = Kg * e
    ikh = mpmath.eye(2) - Kg * Hm
    Mn = ikh * P * ikh.T + Kg * Rm * Kg.T
    Mn = (Mn + Mn.T) / 2
    return xp + xn[0], vp + xn[1], Mn


def _mp_to_float(x, v, M):
    return ((float(x), float(v)),
            np.array([[float(M[0, 0]), float(M[0, 1])], [float(M[1, 0]), float(M[1, 1])]]))


def mp_update(xp, vp, P, y, params=PARAMS, dps=MP_DPS):
    """EKF update in the naive Kalman-gain form with mpmath at ``dps`` digits (floats in/out)."""
    with mpmath.workdps(dps):
        h, var = _mp_model(params)
        Pm = mpmath.matrix([[mpmath.mpf(float(P[i][j])) for j in range(2)] for i in range(2)])
        return _mp_to_float(*_mp_update(mpmath.mpf(xp), mpmath.mpf(vp), Pm, y, h, var))


def mp_run(x0, P0, controls, ys, params=PARAMS, dps=MP_DPS):
    """The whole filter (predict x̆ = G x̂ − u, M_p = G M Gᵀ + Q_s; update) in mpmath."""
    out = []
    with mpmath.workdps(dps):
        h, var = _mp_model(params)
        dt = mpmath.mpf(params.slot_s)
        q = mpmath.mpf(params.process_noise)
        Gm = mpmath.matrix([[1, dt], [0, 1]])
        Qm = q * mpmath.matrix([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        x, v = mpmath.mpf(float(x0[0])), mpmath.mpf(float(x0[1]))
        M = mpmath.matrix([[mpmath.mpf(float(P0[i][j])) for j in range(2)] for i in range(2)])
        for u, y in zip(controls, ys, strict=True):
            x, v = x + dt * v - mpmath.mpf(float(u[0])), v - mpmath.mpf(float(u[1]))
            M = Gm * M * Gm.T + Qm
            x, v, M = _mp_update(x, v, M, y, h, var)
            xs, Ms = _mp_to_float(x, v, M)
            out.append((np.array(xs), Ms))
    return out


# ---------------------------------------------------- textbook KF in fully whitened units
def whitened_update(xp, vp, P, y):
    """Textbook Kalman update (Joseph form) with whitened measurements and state.

    Measurement rows and residuals are divided by σ̆_i (R = I); the state is expressed as
    x = x̆ + L ξ with L = chol(M_p), so the prior of ξ is N(0, I) and S = I + H̃ H̃ᵀ has
    condition number 1 + ‖H̃‖², for which the naive inverse is accurate: its rounding error
    is of order eps · cond(S) (the cancellation in I − K H̃), returned as the third value.
    """
    y = np.asarray(y, float)
    keep = ~np.isnan(y)
    xp_v = np.array([xp, vp])
    if not keep.any():
        return (xp, vp), np.array(P, float), 1.0
    P = np.asarray(P, float)
    L = np.linalg.cholesky(P)
    w = 1.0 / np.sqrt(np.array(noise_variances(xp, K)))
    Hw = (jacobian(xp, vp, K) * w[:, None])[keep]
    e = ((y - np.array(measurement(xp, vp, K))) * w)[keep]
    Ht = Hw @ L
    S = np.eye(int(keep.sum())) + Ht @ Ht.T
    Kt = Ht.T @ np.linalg.inv(S)
    ikh = np.eye(2) - Kt @ Ht
    Pxi = ikh @ ikh.T + Kt @ Kt.T
    x = xp_v + L @ (Kt @ e)
    M = L @ Pxi @ L.T
    M = 0.5 * (M + M.T)
    return (float(x[0]), float(x[1])), M, float(np.linalg.cond(S))


def _measure(x, v, z):
    """y = h(x) + σ(x) z at the true state (true noise variances)."""
    h = np.array(measurement(x, v, K))
    s = np.array(noise_variances(x, K))
    return h + np.sqrt(s) * np.asarray(z, float)


# ------------------------------------------------------------------ hypothesis strategies
positions = st.floats(-150.0, 150.0)
velocities = st.floats(-30.0, 30.0)
log_sd = st.floats(-2.0, 1.5)  # standard deviations 0.01 .. 31.6
corr = st.floats(-0.95, 0.95)
noise = st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3)


def _prior(lsx, lsv, rho):
    sx, sv = 10.0**lsx, 10.0**lsv
    return _cov(sx * sx, rho * sx * sv, sv * sv)


# ============================================================ 1. textbook KF, linear-Gaussian
@settings(max_examples=300, deadline=None)
@given(positions, velocities, log_sd, log_sd, corr, noise)
def test_update_equals_whitened_textbook_kalman(xp, vp, lsx, lsv, rho, z):
    P = _prior(lsx, lsv, rho)
    y = _measure(xp, vp, z)
    got_x, got_m = _post(ekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], *y, K))
    ref_x, ref_m, cond = whitened_update(xp, vp, P, y)
    # The reference is accurate to ~eps·cond(S) (cancellation in I − K H̃; cond up to ~1e8
    # here), plus, for the state, the spacing of floats at x̆ in posterior standard
    # deviations. Measured: both errors below 1 in these units. The tight check is mpmath's.
    eps = np.finfo(float).eps
    digits = abs(xp) / math.sqrt(ref_m[0, 0]) + abs(vp) / math.sqrt(ref_m[1, 1])
    assert _state_err(got_x, ref_x, ref_m) <= 8 * eps * (cond + digits)
    assert _cov_err(got_m, ref_m) <= 8 * eps * cond


def _linearised_sequence(n_slots, seed, missing):
    """Run the kernels over a sequence; return what defines the linearised model.

    missing: dict slot -> boolean mask of absent components (NaN).
    """
    rng = np.random.default_rng(seed)
    lq = np.linalg.cholesky(QS)
    truth = np.array([40.0, -3.0])
    P0 = _cov(4.0, 0.3, 1.0)
    m0 = truth + np.linalg.cholesky(P0) @ rng.standard_normal(2)
    xh, M = m0.copy(), P0.copy()
    steps = []
    for n in range(1, n_slots + 1):
        dvel = 0.5 * rng.standard_normal()
        u = np.array([dvel * DT, dvel])
        truth = G @ truth - u + lq @ rng.standard_normal(2)
        xp, vp, p11, p12, p22 = ekf_predict(xh[0], xh[1], M[0, 0], M[0, 1], M[1, 1],
                                            u[0], u[1], K)
        y = _measure(truth[0], truth[1], rng.standard_normal(3))
        y[missing.get(n, np.zeros(3, bool))] = np.nan
        out = ekf_update(xp, vp, p11, p12, p22, *y, K)
        xh, M = np.array(out[:2]), _cov(*out[2:])
        steps.append((u, np.array([xp, vp]), y))
    return m0, P0, steps, xh, M


def _batch_posterior(m0, P0, steps):
    """Exact posterior of x_N for the affine-Gaussian model, by QR over the trajectory.

    Unknowns X = (x_0, ..., x_N). Whitened residual rows: prior L0⁻¹(x_0 − m0), dynamics
    Lq⁻¹(x_n − G x_{n−1} + u_n), and each present measurement
    (y_i − h_i(x̆_n) − H_i (x_n − x̆_n)) / σ_i(x̆_n) (the linearisation at the given x̆_n).
    x_N is the last block, so its marginal covariance is R_NN⁻¹ R_NN⁻ᵀ.
    """
    n = len(steps)
    nx = 2 * (n + 1)
    rows, rhs = [], []
    l0i = np.linalg.inv(np.linalg.cholesky(P0))
    a = np.zeros((2, nx))
    a[:, 0:2] = l0i
    rows.append(a)
    rhs.append(l0i @ m0)
    lqi = np.linalg.inv(np.linalg.cholesky(QS))
    for j, (u, xpv, y) in enumerate(steps, start=1):
        a = np.zeros((2, nx))
        a[:, 2 * j:2 * j + 2] = lqi
        a[:, 2 * j - 2:2 * j] = -lqi @ G
        rows.append(a)
        rhs.append(-lqi @ u)
        keep = ~np.isnan(y)
        if not keep.any():
            continue
        w = 1.0 / np.sqrt(np.array(noise_variances(xpv[0], K)))
        Hj = jacobian(xpv[0], xpv[1], K)
        hx = np.array(measurement(xpv[0], xpv[1], K))
        a = np.zeros((3, nx))
        a[:, 2 * j:2 * j + 2] = Hj * w[:, None]
        rows.append(a[keep])
        rhs.append(((y - hx + Hj @ xpv) * w)[keep])
    A = np.vstack(rows)
    b = np.concatenate(rhs)
    q, r = np.linalg.qr(A)
    sol = np.linalg.solve(r, q.T @ b)
    rnn_inv = np.linalg.inv(r[-2:, -2:])
    return sol[-2:], rnn_inv @ rnn_inv.T


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sequence_equals_exact_bayesian_posterior(seed):
    """Sequential predict/update == exact batch posterior of the linearised model."""
    missing = {4: np.array([True, True, True]), 5: np.array([False, True, False]),
               9: np.array([True, False, True]), 12: np.array([True, True, True])}
    m0, P0, steps, xh, M = _linearised_sequence(20, seed, missing)
    ref_x, ref_m = _batch_posterior(m0, P0, steps)
    assert _state_err(xh, ref_x, ref_m) < 1e-8
    assert _cov_err(M, ref_m) < 1e-8


def test_batch_reference_can_tell_a_wrong_process_noise():
    """The batch reference is sensitive: a filter with a slightly different Q_s fails it."""
    m0, P0, steps, xh, M = _linearised_sequence(20, 0, {})
    ref_x, ref_m = _batch_posterior(m0, P0, steps)
    k2 = K._replace(process_noise=K.process_noise * 1.01)
    x, Mw = m0.copy(), P0.copy()
    for u, _, y in steps:
        pred = ekf_predict(x[0], x[1], Mw[0, 0], Mw[0, 1], Mw[1, 1], u[0], u[1], k2)
        out = ekf_update(*pred, *y, k2)
        x, Mw = np.array(out[:2]), _cov(*out[2:])
    assert _cov_err(Mw, ref_m) > 1e-4


# ===================================================================== 3. mpmath reference
@settings(max_examples=300, deadline=None)
@given(positions, velocities, log_sd, log_sd, corr, noise)
def test_update_equals_mpmath_naive_kalman_gain(xp, vp, lsx, lsv, rho, z):
    """Kernel == 60-digit naive-form EKF update (3 × 3 innovation covariance, cond ~1e24)."""
    P = _prior(lsx, lsv, rho)
    y = _measure(xp, vp, z)
    got_x, got_m = _post(ekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], *y, K))
    ref_x, ref_m = mp_update(xp, vp, P, y)
    assert _state_err(got_x, ref_x, ref_m) < 1e-10
    assert _state_rel(got_x, ref_x) < 1e-10 or _state_err(got_x, ref_x, ref_m) < 1e-12
    assert _cov_err(got_m, ref_m) < 1e-10


def test_mpmath_reference_is_sensitive():
    """The mpmath reference tells a wrong Jacobian sign (the paper's printed +H/d²) apart."""
    xp, vp = 30.0, 4.0
    P = _cov(1.0, 0.2, 0.5)
    y = _measure(xp, vp, [1.0, -0.5, 0.3])
    ref_x, ref_m = mp_update(xp, vp, P, y)
    # An update with the elevation row of the opposite sign must differ.
    y_flip = y.copy()
    y_flip[0] = 2 * measurement(xp, vp, K)[0] - y[0]
    bad_x, bad_m = _post(ekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], *y_flip, K))
    assert _state_err(bad_x, ref_x, ref_m) > 1e-3


# ===================================================================== 4. NaN measurements
@settings(max_examples=100, deadline=None)
@given(positions, velocities, log_sd, log_sd, corr)
def test_all_nan_slot_is_prediction_only(xp, vp, lsx, lsv, rho):
    P = _prior(lsx, lsv, rho)
    out = ekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], np.nan, np.nan, np.nan, K)
    assert out == (xp, vp, P[0, 0], P[0, 1], P[1, 1])


@settings(max_examples=150, deadline=None)
@given(positions, velocities, log_sd, log_sd, corr, noise,
       st.sampled_from([(0,), (1,), (2,), (0, 1), (0, 2), (1, 2)]))
def test_nan_components_equal_update_without_them(xp, vp, lsx, lsv, rho, z, missing):
    """NaN components == the mpmath update with those rows removed (smaller S)."""
    P = _prior(lsx, lsv, rho)
    y = _measure(xp, vp, z)
    y[list(missing)] = np.nan
    got_x, got_m = _post(ekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], *y, K))
    ref_x, ref_m = mp_update(xp, vp, P, y)
    assert np.all(np.isfinite(got_m))
    assert _state_err(got_x, ref_x, ref_m) < 1e-10
    assert _cov_err(got_m, ref_m) < 1e-10


def test_nan_component_is_not_ignored_silently():
    """Dropping a component changes the result (the NaN test is not vacuous)."""
    xp, vp = 30.0, 4.0
    P = _cov(1.0, 0.2, 0.5)
    y = _measure(xp, vp, [1.0, -0.5, 0.3])
    full = ekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], *y, K)
    for i in range(3):
        yi = y.copy()
        yi[i] = np.nan
        part = ekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], *yi, K)
        assert _cov_err(_cov(*part[2:]), _cov(*full[2:])) > 1e-6


# ========================================================================= 2. filterpy
def _scenario(n_slots, seed):
    """Truth (CV model with process noise), steering control, measurements, prior."""
    rng = np.random.default_rng(seed)
    lq = np.linalg.cholesky(QS)
    truth = np.array([35.0, 2.0])
    P0 = _cov(1.0, 0.0, 0.25)
    x0 = truth + np.linalg.cholesky(P0) @ rng.standard_normal(2)
    controls, ys, truths = [], [], []
    for _ in range(n_slots):
        v_target = -(truth[0] - 30.0) / 1.0  # steer the relative position towards +30 m
        dvel = truth[1] - v_target
        u = np.array([dvel * DT, dvel])
        truth = G @ truth - u + lq @ rng.standard_normal(2)
        controls.append(u)
        ys.append(_measure(truth[0], truth[1], rng.standard_normal(3)))
        truths.append(truth)
    return x0, P0, controls, ys, truths


def _run_kernels(x0, P0, controls, ys):
    x, M = np.array(x0, float), np.array(P0, float)
    out = []
    for u, y in zip(controls, ys, strict=True):
        pred = ekf_predict(x[0], x[1], M[0, 0], M[0, 1], M[1, 1], u[0], u[1], K)
        post = ekf_update(*pred, *y, K)
        x, M = np.array(post[:2]), _cov(*post[2:])
        out.append((x, M))
    return out


def _run_filterpy(x0, P0, controls, ys, whitened):
    f = FilterpyEKF(dim_x=2, dim_z=3)
    f.x = np.array(x0, float).reshape(2, 1)
    f.P = np.array(P0, float)
    f.F = G.copy()
    f.Q = QS.copy()
    f.B = -np.eye(2)  # x̆ = G x̂ − u_A
    out = []
    for u, y in zip(controls, ys, strict=True):
        f.predict(u=np.asarray(u, float).reshape(2, 1))
        xp = float(f.x[0, 0])
        s = np.array(noise_variances(xp, K))  # predicted variances at the prediction
        w = 1.0 / np.sqrt(s) if whitened else np.ones(3)

        def hjac(x, w=w):
            return jacobian(x[0, 0], x[1, 0], K) * w[:, None]

        def hx(x, w=w):
            return (np.array(measurement(x[0, 0], x[1, 0], K)) * w).reshape(3, 1)

        R = np.eye(3) if whitened else np.diag(s)
        f.update((np.asarray(y) * w).reshape(3, 1), hjac, hx, R=R)
        out.append((f.x.ravel().copy(), 0.5 * (f.P + f.P.T)))
    return out


def _trajectory_err(a, b):
    """Largest state (in posterior σ of b) and covariance error between two runs."""
    es = max(_state_err(xa, xb, mb) for (xa, _), (xb, mb) in zip(a, b, strict=True))
    ec = max(_cov_err(ma, mb) for (_, ma), (_, mb) in zip(a, b, strict=True))
    return es, ec


FILTERPY_SEEDS = range(8)


@pytest.mark.parametrize("seed", FILTERPY_SEEDS)
def test_equals_filterpy_whitened(seed):
    """Kernels == filterpy's EKF run on measurements whitened by the predicted σ (R = I)."""
    x0, P0, controls, ys, _ = _scenario(50, seed)
    ours = _run_kernels(x0, P0, controls, ys)
    ref = _run_filterpy(x0, P0, controls, ys, whitened=True)
    es, ec = _trajectory_err(ours, ref)
    assert es < 1e-9
    assert ec < 1e-9
    for (xa, _), (xb, _) in zip(ours, ref, strict=True):
        assert _state_rel(xa, xb) < 1e-9


@pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")
def test_unscaled_filterpy_drifts_more_than_kernels_from_mpmath():
    """Against the 60-digit mpmath filter run, our kernels stay ~1e-12 σ; filterpy in SI
    units (S with condition number ~1e24, naive inverse) drifts much further (measured on
    these seeds: ~1e-10 σ, 5-300 times ours); whitened filterpy is in between."""
    ours_e, unscaled_e, white_e = [], [], []
    for seed in FILTERPY_SEEDS:
        x0, P0, controls, ys, _ = _scenario(50, seed)
        ref = mp_run(x0, P0, controls, ys)
        ours = _run_kernels(x0, P0, controls, ys)
        es, ec = _trajectory_err(ours, ref)
        assert es < 1e-10 and ec < 1e-12
        ours_e.append(es)
        unscaled_e.append(_trajectory_err(_run_filterpy(x0, P0, controls, ys, False), ref)[0])
        white_e.append(_trajectory_err(_run_filterpy(x0, P0, controls, ys, True), ref)[0])
    ours_e, unscaled_e = np.array(ours_e), np.array(unscaled_e)
    assert np.all(unscaled_e > ours_e)
    assert unscaled_e.max() > 20 * ours_e.max()
    assert np.median(unscaled_e / ours_e) > 10
    assert max(white_e) < 1e-9  # whitening makes filterpy accurate


# ======================================================== 5. 10^6 slots: SPD and consistency
@numba.njit(error_model="numpy")
def _long_run(kt, k, tkey, n_slots, target_m, tau_s, n_batches, linearised):
    """Closed loop of the filter alone: CV truth with process noise, model measurements.

    The control steers the prediction towards target_m: the new relative velocity is
    v_t = −(x̂ − target)/τ, i.e. Δv = v̂ − v_t, so x̆ = x̂ + ΔT v_t. Returns counters of
    non-PD matrices, the smallest eigenvalue ratio λ_min/λ_max of M and M_p, the NEES
    batch means (posterior), the largest NEES and the range of the true x.
    kt: constants of the truth (process noise, measurement noise), k: those of the filter.
    linearised: measure y = h(x̆) + H(x̆)(x − x̆) + σ(x̆) z (the model the EKF linearises
    to, conditionally linear-Gaussian given the past: the filter is then exactly Bayesian
    and NEES ~ χ²(2) each slot) instead of y = h(x) + σ(x) z.
    """
    dt = k.slot_s
    q = kt.process_noise
    # L_Q = chol(Q_s), by hand
    l11 = np.sqrt(q * dt**3 / 3.0)
    l21 = q * dt**2 / 2.0 / l11
    l22 = np.sqrt(q * dt - l21 * l21)
    xt, vt = target_m, 0.0
    # prior: P0 = diag(1, 0.25), x̂_0 = x_0 + chol(P0) z (slot 0 draws 0, 1)
    m11, m12, m22 = 1.0, 0.0, 0.25
    xh = xt + 1.0 * standard_normal(tkey, 0, 0)
    vh = vt + 0.5 * standard_normal(tkey, 0, 1)
    bad = 0
    min_ratio_post = 1.0
    min_ratio_pred = 1.0
    batch = n_slots // n_batches
    nees_b = np.zeros(n_batches)
    nees_max = 0.0
    x_lo, x_hi = xt, xt
    for n in range(1, n_slots + 1):
        v_target = -(xh - target_m) / tau_s
        dvel = vh - v_target
        # truth
        z0 = standard_normal(tkey, n, 0)
        z1 = standard_normal(tkey, n, 1)
        xt = xt + dt * vt - dt * dvel + l11 * z0
        vt = vt - dvel + l21 * z0 + l22 * z1
        x_lo = min(x_lo, xt)
        x_hi = max(x_hi, xt)
        # filter prediction
        xp, vp, p11, p12, p22 = ekf_predict(xh, vh, m11, m12, m22, dvel * dt, dvel, k)
        # measurement at the truth with the true variances
        if linearised:
            h1, h2, h3 = measurement(xp, vp, kt)
            iota, kappa, zeta, nu = jacobian_terms(xp, vp, kt)
            h1 += iota * (xt - xp)
            h2 += kappa * (xt - xp)
            h3 += zeta * (xt - xp) + nu * (vt - vp)
            s1, s2, s3 = noise_variances(xp, kt)
        else:
            h1, h2, h3 = measurement(xt, vt, kt)
            s1, s2, s3 = noise_variances(xt, kt)
        y1 = h1 + np.sqrt(s1) * standard_normal(tkey, n, 2)
        y2 = h2 + np.sqrt(s2) * standard_normal(tkey, n, 3)
        y3 = h3 + np.sqrt(s3) * standard_normal(tkey, n, 4)
        xh, vh, m11, m12, m22 = ekf_update(xp, vp, p11, p12, p22, y1, y2, y3, k)
        for a, b, d, is_post in ((p11, p12, p22, False), (m11, m12, m22, True)):
            det = a * d - b * b
            if not (a > 0.0 and d > 0.0 and det > 0.0):
                bad += 1
                continue
            tr = a + d
            disc = np.sqrt((a - d) ** 2 + 4.0 * b * b)
            lmin = det / (0.5 * (tr + disc))  # = (tr − disc)/2 without cancellation
            ratio = lmin / (0.5 * (tr + disc))
            if is_post:
                min_ratio_post = min(min_ratio_post, ratio)
            else:
                min_ratio_pred = min(min_ratio_pred, ratio)
        ex = xt - xh
        ev = vt - vh
        det = m11 * m22 - m12 * m12
        nees = (m22 * ex * ex - 2.0 * m12 * ex * ev + m11 * ev * ev) / det
        nees_max = max(nees_max, nees)
        j = (n - 1) // batch
        if j < n_batches:
            nees_b[j] += nees / batch
    return bad, min_ratio_post, min_ratio_pred, nees_b, nees_max, x_lo, x_hi


N_LONG = 1_000_000


def _key(seed):
    """Trial key; the uint64 wrap-around of SplitMix64 warns in Python mode (intended)."""
    with np.errstate(over="ignore"):
        return trial_key(run_key(seed), 0)


LONG_KEY = _key(20240601)


def _check_spd_and_geometry(bad, r_post, r_pred, x_lo, x_hi):
    assert bad == 0  # m11 > 0, m22 > 0, det > 0 for every M_p and M
    assert r_post > 1e-3 and r_pred > 1e-4  # λ_min/λ_max: far from singular (~3e-2, ~3e-3)
    assert 20.0 < x_lo and x_hi < 40.0  # the geometry stays meaningful (near +30 m)


def _nees_in_band(nees_b):
    """NEES of a 2-D state is χ²(2), mean 2. The standard error comes from batch means of
    1000 slots (it includes the slot-to-slot correlation of the errors)."""
    mean = nees_b.mean()
    se = nees_b.std(ddof=1) / math.sqrt(len(nees_b))
    assert se < 0.01
    assert abs(mean - 2.0) < 4.0 * se, (mean, se)


def test_million_slots_spd_and_consistent_on_the_linearised_model():
    """10^6 slots at the paper's parameters, measurements from the linearised model: the
    filter is then exactly Bayesian, so NEES must be χ²(2) (measured 1.9998 ± 0.0020)."""
    bad, r_post, r_pred, nees_b, nees_max, x_lo, x_hi = _long_run(
        K, K, LONG_KEY, N_LONG, 30.0, 1.0, 1000, True)
    _check_spd_and_geometry(bad, r_post, r_pred, x_lo, x_hi)
    _nees_in_band(nees_b)
    # P(χ²(2) > 40) = e^-20 ≈ 2e-9 per slot.
    assert nees_max < 40.0


def test_million_slots_spd_on_the_paper_model():
    """10^6 slots with y = h(x) + noise at the paper's parameters: M stays SPD. NEES is not
    χ²(2) here: with q̃ = 5 the predicted velocity σ is 1 m/s and the bilinear Doppler term
    (∂²μ/∂x∂v ≈ 2.5 Hz per m·m/s, times σ_x̆ σ_v̆ ≈ 0.1 · 1) is ~1 σ_3, which the EKF
    ignores: it is overconfident by a factor ~2.3 (measured NEES 4.64 ± 0.01)."""
    bad, r_post, r_pred, nees_b, _, x_lo, x_hi = _long_run(
        K, K, LONG_KEY, N_LONG, 30.0, 1.0, 1000, False)
    _check_spd_and_geometry(bad, r_post, r_pred, x_lo, x_hi)
    assert 3.0 < nees_b.mean() < 7.0


def test_million_slots_consistent_on_the_paper_model_when_nearly_linear():
    """With q̃ = 0.05 the second-order terms are ~1e-3 σ: NEES is χ²(2) (measured 1.9999)."""
    k = K._replace(process_noise=0.05)
    bad, r_post, r_pred, nees_b, nees_max, x_lo, x_hi = _long_run(
        k, k, LONG_KEY, N_LONG, 30.0, 1.0, 1000, False)
    _check_spd_and_geometry(bad, r_post, r_pred, x_lo, x_hi)
    _nees_in_band(nees_b)
    assert nees_max < 40.0


@pytest.mark.parametrize("field", ["process_noise", "var_scale_1", "var_scale_2", "var_scale_3"])
def test_nees_check_is_sensitive(field):
    """A truth with 2× the process or measurement noise the filter assumes fails the band."""
    tkey = _key(7)
    k_truth = K._replace(**{field: 2 * getattr(K, field)})
    nees_b = _long_run(k_truth, K, tkey, 100_000, 30.0, 1.0, 100, True)[3]
    se = nees_b.std(ddof=1) / math.sqrt(len(nees_b))
    assert nees_b.mean() - 2.0 > 6.0 * se  # the band above allows 4 se


# ====================================================================== 6. the filter class
@pytest.mark.parametrize(
    "P0",
    [
        [[1.0, 2.0], [2.0, 1.0]],  # indefinite
        [[-1.0, 0.0], [0.0, 1.0]],  # negative variance
        [[1.0, 1.0], [1.0, 1.0]],  # singular
        [[0.0, 0.0], [0.0, 0.0]],
        [[1.0, 0.5], [0.0, 1.0]],  # not symmetric
        [[1.0, 0.0], [0.0, np.nan]],
        [[np.inf, 0.0], [0.0, 1.0]],
        # symmetric to allclose's tolerance, but the entries the kernels use (the upper
        # triangle: P[0, 1]) form an indefinite matrix, det = 1 − 1.000005² < 0
        [[1.0, 1.000005], [0.999996, 1.0]],
    ],
)
def test_class_rejects_non_spd_prior(P0):
    with pytest.raises(ValueError, match="not symmetric positive definite"):
        ExtendedKalmanFilter(PARAMS, [30.0, 0.0], P0)


def test_class_accepts_spd_prior_and_does_not_alias_it():
    P0 = np.array([[2.0, 0.3], [0.3, 0.5]])
    x0 = np.array([30.0, -1.0])
    f = ExtendedKalmanFilter(PARAMS, x0, P0)
    P0[0, 0] = 99.0
    x0[0] = 99.0
    assert f.P[0, 0] == 2.0 and f.x[0] == 30.0
    # asymmetric within rounding: accepted, and P is the symmetric matrix the kernels use
    f = ExtendedKalmanFilter(PARAMS, x0, [[1.0, 0.5 + 1e-12], [0.5, 1.0]])
    assert f.P[1, 0] == f.P[0, 1] == 0.5 + 1e-12


def test_class_predict_update_equal_the_kernels():
    x0, P0, controls, ys, _ = _scenario(30, 11)
    ys = [y.copy() for y in ys]
    ys[3][:] = np.nan
    ys[7][1] = np.nan
    f = ExtendedKalmanFilter(PARAMS, x0, P0)
    x, M = np.array(x0, float), np.array(P0, float)
    for u, y in zip(controls, ys, strict=True):
        f.predict(u[0], u[1])
        pred = ekf_predict(x[0], x[1], M[0, 0], M[0, 1], M[1, 1], u[0], u[1], K)
        assert f.x.tolist() == list(pred[:2])
        assert f.P.tolist() == _cov(*pred[2:]).tolist()
        f.update(y)
        post = ekf_update(*pred, *y, K)
        x, M = np.array(post[:2]), _cov(*post[2:])
        assert f.x.tolist() == x.tolist()
        assert f.P.tolist() == M.tolist()
    # and the class follows the mpmath filter of the same sequence
    ref = mp_run(x0, P0, controls, ys)
    assert _state_err(f.x, ref[-1][0], ref[-1][1]) < 1e-10
    assert _cov_err(f.P, ref[-1][1]) < 1e-10


def test_class_default_predict_is_zero_control():
    f = ExtendedKalmanFilter(PARAMS, [30.0, 2.0], np.eye(2))
    f.predict()
    assert f.x.tolist() == [30.0 + DT * 2.0, 2.0]
    np.testing.assert_allclose(f.P, G @ np.eye(2) @ G.T + QS, rtol=1e-15)


# ======================================================================== 7. numba == Python
@numba.njit(error_model="numpy")
def _kernels_compiled(inp, k):
    out = np.empty((inp.shape[0], 10))
    for i in range(inp.shape[0]):
        r = inp[i]
        xp, vp, p11, p12, p22 = ekf_predict(r[0], r[1], r[2], r[3], r[4], r[5], r[6], k)
        x, v, m11, m12, m22 = ekf_update(xp, vp, p11, p12, p22, r[7], r[8], r[9], k)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4] = xp, vp, p11, p12, p22
        out[i, 5], out[i, 6], out[i, 7], out[i, 8], out[i, 9] = x, v, m11, m12, m22
    return out


def _random_inputs(n, seed):
    rng = np.random.default_rng(seed)
    inp = np.empty((n, 10))
    for i in range(n):
        P = _prior(rng.uniform(-2, 1.5), rng.uniform(-2, 1.5), rng.uniform(-0.95, 0.95))
        x, v = rng.uniform(-150, 150), rng.uniform(-30, 30)
        dv = rng.normal(0, 2)
        xp, vp = x + DT * v - DT * dv, v - dv
        y = _measure(xp, vp, rng.standard_normal(3))
        y[rng.random(3) < 0.15] = np.nan
        inp[i] = [x, v, P[0, 0], P[0, 1], P[1, 1], DT * dv, dv, *y]
    return inp


def _rel_diff(a, b):
    """Relative difference per output; m12 columns scaled by sqrt(m11 m22)."""
    scale = np.abs(b).copy()
    for j in (3, 8):
        scale[:, j] = np.sqrt(b[:, j - 1] * b[:, j + 1])
    d = np.abs(a - b)
    return np.where(d == 0, 0.0, d / scale)


def test_numba_equals_python():
    inp = _random_inputs(3000, 3)
    got = _kernels_compiled(inp, K)
    ref = np.array([
        [*ekf_predict(*r[:7], K), *ekf_update(*ekf_predict(*r[:7], K), *r[7:], K)]
        for r in inp
    ])
    assert np.all(np.isfinite(got))
    assert _rel_diff(got, ref).max() < 1e-12


@numba.njit(error_model="numpy")
def _trajectory_compiled(x0, P0, controls, ys, k):
    x, v, m11, m12, m22 = x0[0], x0[1], P0[0, 0], P0[0, 1], P0[1, 1]
    out = np.empty((controls.shape[0], 5))
    for n in range(controls.shape[0]):
        xp, vp, p11, p12, p22 = ekf_predict(x, v, m11, m12, m22, controls[n, 0],
                                            controls[n, 1], k)
        x, v, m11, m12, m22 = ekf_update(xp, vp, p11, p12, p22, ys[n, 0], ys[n, 1],
                                         ys[n, 2], k)
        out[n, 0], out[n, 1], out[n, 2], out[n, 3], out[n, 4] = x, v, m11, m12, m22
    return out


def test_numba_trajectory_equals_python():
    x0, P0, controls, ys, _ = _scenario(500, 4)
    got = _trajectory_compiled(np.asarray(x0), P0, np.array(controls), np.array(ys), K)
    ref = _run_kernels(x0, P0, controls, ys)
    for (xr, Mr), g in zip(ref, got, strict=True):
        assert _state_rel(g[:2], xr) < 1e-12
        assert _cov_err(_cov(*g[2:]), Mr) < 1e-12


# ================================================ iterated update (iekf_update, added later)
def test_iekf_one_iteration_is_the_ekf():
    inp = _random_inputs(200, 8)
    for r in inp:
        pred = ekf_predict(*r[:7], K)
        assert iekf_update(*pred, *r[7:], 1, K) == ekf_update(*pred, *r[7:], K)


@settings(max_examples=40, deadline=None)
@given(st.floats(10.0, 120.0), st.floats(-20.0, 20.0), st.floats(-1.5, 0.0),
       st.floats(-1.0, 0.5), corr, noise)
def test_iekf_converges_to_the_map_estimate(xp, vp, lsx, lsv, rho, z):
    """Gauss-Newton fixed point: the gradient of the MAP cost (mpmath, 60 digits)
    J(x) = (x − x̆)ᵀ M_p⁻¹ (x − x̆) + Σ_i (y_i − h_i(x))² / σ̆_i² vanishes there."""
    P = _prior(lsx, lsv, rho)
    y = _measure(xp + math.sqrt(P[0, 0]), vp + math.sqrt(P[1, 1]), z)  # a 1σ-off truth
    x, v = iekf_update(xp, vp, P[0, 0], P[0, 1], P[1, 1], *y, 30, K)[:2]
    with mpmath.workdps(MP_DPS):
        h, var = _mp_model(PARAMS)
        s = var(mpmath.mpf(xp))
        Pi = mpmath.inverse(mpmath.matrix(P.tolist()))

        def cost(a, b):
            d = mpmath.matrix([a - xp, b - vp])
            hv = h(a, b)
            return (d.T * Pi * d)[0] + sum((y[i] - hv[i]) ** 2 / s[i] for i in range(3))

        gx = mpmath.diff(lambda t: cost(t, mpmath.mpf(v)), mpmath.mpf(x))
        gv = mpmath.diff(lambda t: cost(mpmath.mpf(x), t), mpmath.mpf(v))
        # gradient in units of the posterior information scale: the float iterate can be
        # off by a few ulps of x, which moves the gradient by ~ulp · information
        ulp_x = 4 * np.spacing(abs(x)) * (1 + abs(x) / math.sqrt(P[0, 0]))
        ulp_v = 4 * np.spacing(abs(v)) * (1 + abs(v) / math.sqrt(P[1, 1]))
        d2 = mpmath.diff(lambda t: cost(t, mpmath.mpf(v)), mpmath.mpf(x), 2)
        e2 = mpmath.diff(lambda t: cost(mpmath.mpf(x), t), mpmath.mpf(v), 2)
        assert abs(gx) / d2 < 1e-9 * math.sqrt(P[0, 0]) + 1e3 * ulp_x
        assert abs(gv) / e2 < 1e-9 * math.sqrt(P[1, 1]) + 1e3 * ulp_v
