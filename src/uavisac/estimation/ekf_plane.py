"""Iterated extended Kalman filter of the plane geometry (paper Sec. II-A, footnote 1).

State s = [x, y, v_x, v_y] (object minus UAV, horizontal; m and m/s), covariance a
:class:`~uavisac.sym4.Sym4`; the UAV's altitude H (m) and vertical speed v_z (m/s) of the
slot are known inputs; measurements y = [φ, θ, τ, μ] (:mod:`uavisac.model.plane`).

Prediction (eq. ``SEmodel`` on each horizontal axis, the axes independent)::

    s̆   = G s − u_A,   G = [[I, ΔT I], [0, I]],  u_A = (Δv ΔT, Δv) per axis
    M_p = G M Gᵀ + Q_s,  Q_s = q~ [[ΔT³/3 I, ΔT²/2 I], [ΔT²/2 I, ΔT I]]

Each axis is the line geometry's prediction (:func:`uavisac.model.motion.predict_state`,
:func:`~uavisac.model.motion.predict_cov`, bit for bit); the cross-axis covariance blocks move
by G alone (:func:`uavisac.model.motion.plane_predict_cov`).

Update: the line geometry's iterated EKF (:func:`uavisac.estimation.ekf.iekf_update`) in
4-D. Gauss-Newton on the MAP cost with the noise variances at the prediction s̆ (eq.
``predMeaNoiVar``): iteration i linearises h at s_i (s_0 = s̆) and sets

    Y_i     = M_p⁻¹ + Σ_j w_j h_jᵀ h_j                 (w_j = 1/σ̆_j², h_j: row j of H(s_i))
    s_{i+1} = s̆ + Y_i⁻¹ Σ_j w_j h_jᵀ (y_j − h_j(s_i) − h_j (s̆ − s_i)),
    M       = Y_i⁻¹  (last iteration),

the information form, which never forms the 4 × 4 innovation covariance (condition number
~1e24 in SI units). The weights w_j multiply the residuals directly rather than whitening
rows and residuals by √w_j: the products are the same up to rounding (double precision has
the range) and four square roots per update are saved. The azimuth residual y_θ − θ(s_i) is
wrapped to (−π, π]. Near the nadir (the prediction within ``NADIR_SIGMAS`` = 3 standard
deviations of ρ = 0), where (φ, θ) is singular, the angle pair is used as direction cosines
(x, y)/d instead (errata E22). A NaN (or infinite) component carries no information (weight and
residual 0); all four NaN: prediction only. Y_i is inverted through its Cholesky factor, Y_i = L Lᵀ,
W = L⁻¹ (:func:`uavisac.sym4.sym4_inverse_factor`): the step is Wᵀ(W g), and the last
iteration's M = Wᵀ W is symmetric by construction and positive definite whenever the
factorisation succeeds (Y_i = M_p⁻¹ + J with J positive semidefinite).

All functions are kernels (:mod:`uavisac._jit`): floats and named tuples in and out, no
arrays allocated, compiled unchanged into the Monte Carlo engine.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.estimation.ekf import checked_prior_cov
from uavisac.model.motion import plane_predict_cov, predict_state
from uavisac.model.plane import (
    PlaneJacobian,
    plane_fisher_from_terms,
    plane_information_weights,
    plane_jacobian_terms,
    plane_measurement,
    wrap_angle_scalar,
)
from uavisac.sym4 import (
    Lower4,
    Sym4,
    lower4_gram,
    lower4_gram_matvec,
    sym4_add,
    sym4_from_array,
    sym4_inverse,
    sym4_inverse_factor,
    sym4_quadform,
    sym4_to_array,
)

#: Linearisations of the plane EKF update per slot in the closed loop
#: (``simulation.plane_loop``) and the plane tracker. The line geometry's 2
#: (:data:`uavisac.estimation.ekf.UPDATE_ITERATIONS`) leave the first update overconfident in
#: the plane (mean NEES 5.44 ± 0.04 at slot 1 instead of 4, 20 000 trials: the tangential
#: velocity is known only to ~1 m/s there, and the Doppler is bilinear); 3 bring it to
#: 4.19 ± 0.02, the same as 4 or 8 (after 3 the estimate is within ~1e-8 σ of the converged
#: one).
PLANE_UPDATE_ITERATIONS = 3


class PlaneEstimate(NamedTuple):
    """State estimate of the plane filter and its MSE matrix.

    Attributes
    ----------
    x_m, y_m : float
        Relative position (object − UAV), m.
    vx_mps, vy_mps : float
        Relative velocity, m/s.
    cov : Sym4
        MSE (covariance) matrix in state order (x, y, v_x, v_y); m², m²/s, m²/s².
    """

    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    cov: Sym4


@jitable
def plane_ekf_predict(est, dpos_x_m, dvel_x_mps, dpos_y_m, dvel_y_mps, k):
    """Prediction s̆ = G s − u_A, M_p = G M Gᵀ + Q_s (eq. ``SEmodel`` on each axis).

    Parameters
    ----------
    est : PlaneEstimate
        Posterior of the previous slot.
    dpos_x_m, dvel_x_mps, dpos_y_m, dvel_y_mps : float
        Control input per axis, ((v_A,n − v_A,n−1) ΔT, v_A,n − v_A,n−1), m and m/s.
    k : ModelConstants
        Uses slot_s and process_noise.

    Returns
    -------
    PlaneEstimate
        Predicted state s̆ and state-prediction MSE matrix M_p.
    """
    xp, vxp = predict_state(est.x_m, est.vx_mps, dpos_x_m, dvel_x_mps, k)
    yp, vyp = predict_state(est.y_m, est.vy_mps, dpos_y_m, dvel_y_mps, k)
    return PlaneEstimate(xp, yp, vxp, vyp, plane_predict_cov(est.cov, k))


#: The update switches to direction cosines when the predicted horizontal distance is below
#: this many standard deviations of the predicted position (see plane_iekf_update_info).
NADIR_SIGMAS = 3.0


@jitable(inline="always")
def _direction_cosine_rows(jt, xi, yi, h_m, ux, uy, pu, pt, w_u, w_t, dx, dy):
    """The angle rows of the update in direction cosines (see
    :func:`plane_iekf_update_info`): the Jacobian ``jt`` with its elevation / azimuth rows
    replaced by the radial / tangential projections of ∂((x, y)/d)/∂(x, y) at the iterate,
    and the two weighted residuals."""
    d2 = xi * xi + yi * yi + h_m * h_m
    d = np.sqrt(d2)
    i1 = 1.0 / d
    i3 = i1 / d2
    j00 = i1 - xi * xi * i3
    j01 = -xi * yi * i3
    j11 = i1 - yi * yi * i3
    hu = (ux * xi + uy * yi) * i1
    ht = (-uy * xi + ux * yi) * i1
    rux = ux * j00 + uy * j01
    ruy = ux * j01 + uy * j11
    rtx = -uy * j00 + ux * j01
    rty = -uy * j01 + ux * j11
    re = w_u * (pu - hu - rux * dx - ruy * dy)
    ra = w_t * (pt - ht - rtx * dx - rty * dy)
    rows = PlaneJacobian(rux, ruy, rtx, rty, jt.delay_x, jt.delay_y, jt.dopp_x, jt.dopp_y,
                         jt.dopp_vx, jt.dopp_vy)
    return rows, re, ra


@jitable
def plane_iekf_update_info(pred, prior_info, y_elev, y_azim, y_delay, y_doppler, h_m, vz_mps,
                           iterations, k):
    """Iterated EKF update from the prior information M_p⁻¹ (see the module docstring).

    The form for callers that already hold M_p⁻¹ (the design needs it too): one 4 × 4
    inversion fewer than :func:`plane_iekf_update`. Always ``iterations`` linearisations:
    :func:`plane_iekf_update_tol` with ``step_tol = 0`` (bit for bit).

    Parameters
    ----------
    pred : PlaneEstimate
        Prediction s̆ and M_p (M_p is returned unchanged when all four components are NaN).
    prior_info : Sym4
        M_p⁻¹.
    y_elev, y_azim, y_delay, y_doppler : float
        Measured elevation (rad), azimuth (rad), round-trip delay (s), Doppler (Hz); NaN =
        missing.
    h_m, vz_mps : float
        UAV altitude (m, > 0) and vertical speed (m/s) of the slot.
    iterations : int
        Number of linearisations (>= 1; 1 is the plain EKF;
        :data:`PLANE_UPDATE_ITERATIONS` in the closed loop).
    k : ModelConstants

    Returns
    -------
    PlaneEstimate
        Posterior ŝ and M.
    """
    return plane_iekf_update_tol(pred, prior_info, y_elev, y_azim, y_delay, y_doppler, h_m,
                                 vz_mps, iterations, 0.0, k)


@jitable
def plane_iekf_update_tol(pred, prior_info, y_elev, y_azim, y_delay, y_doppler, h_m, vz_mps,
                          max_iterations, step_tol, k):
    """Iterated EKF update that stops when the Gauss-Newton step has converged.

    As :func:`plane_iekf_update_info`, but after linearisation i >= 2 it stops when the step
    Δ = s_i − s_{i−1} is shorter than ``step_tol`` posterior standard deviations,
    Δᵀ Y_i Δ <= step_tol², returning s_i and M = Y_i⁻¹ (exactly what ``iterations = i``
    returns); at most ``max_iterations`` linearisations. ``step_tol = 0`` never stops early
    (a zero step would repeat the same linearisation). Gauss-Newton converges fast here:
    in steady state (reference set-up, q̃ = 5) the estimate after 2 linearisations is within
    2.5e-5 σ (median; 1.3e-3 σ at the 99th percentile) of the converged one, after 3
    within 7e-9 σ, so a tolerance of 1e-2 typically stops after 3.

    Parameters
    ----------
    pred, prior_info, y_elev, y_azim, y_delay, y_doppler, h_m, vz_mps, k
        As in :func:`plane_iekf_update_info`.
    max_iterations : int
        Largest number of linearisations (>= 1).
    step_tol : float
        Convergence threshold of the step, in posterior standard deviations (>= 0).

    Returns
    -------
    PlaneEstimate
        Posterior ŝ and M.
    """
    # NaN (missing) and ±inf (e.g. the azimuth measured at ρ = 0, where σ_θ = ∞) carry no
    # information
    have_e = abs(y_elev) < np.inf
    have_a = abs(y_azim) < np.inf
    have_d = abs(y_delay) < np.inf
    have_m = abs(y_doppler) < np.inf
    if not (have_e or have_a or have_d or have_m):
        return pred
    xp = pred.x_m
    yp = pred.y_m
    vxp = pred.vx_mps
    vyp = pred.vy_mps
    # information weights at the prediction (eq. predMeaNoiVar); missing components: 0
    w_e, w_a, w_d, w_m = plane_information_weights(xp, yp, h_m, k)
    w_e = w_e if have_e else 0.0
    w_a = w_a if have_a else 0.0
    w_d = w_d if have_d else 0.0
    w_m = w_m if have_m else 0.0
    tol2 = step_tol * step_tol
    # Near the nadir (the prediction within 3σ of ρ = 0, NADIR_SIGMAS) with both angles
    # measured, the update uses the direction cosines (a, b) = cos φ (cos θ, sin θ) =
    # (x, y)/d, smooth where (φ, θ) is singular, projected on the radial and tangential unit
    # vectors u, t of the prediction (errata E22). Their linearly propagated noise is
    # d⁴ (c1 u uᵀ + c4 t tᵀ): weights 1/(c1 d⁴), 1/(c4 d⁴), the same Fisher information as
    # (φ, θ) wherever ρ > 0.
    mp = pred.cov
    dc = (have_e and have_a
          and xp * xp + yp * yp < NADIR_SIGMAS * NADIR_SIGMAS * (mp.m00 + mp.m11))
    ux = 1.0
    uy = 0.0
    pu = 0.0
    pt = 0.0
    if dc:
        rho_p = np.sqrt(xp * xp + yp * yp)
        if rho_p > 0.0:
            ux = xp / rho_p
            uy = yp / rho_p
        d2p = xp * xp + yp * yp + h_m * h_m
        d4p = d2p * d2p
        w_e = 1.0 / (k.var_scale_1 * d4p)
        w_a = 1.0 / (k.var_scale_4 * d4p)
        cphi = np.cos(y_elev)
        am = cphi * np.cos(y_azim)
        bm = cphi * np.sin(y_azim)
        pu = ux * am + uy * bm
        pt = -uy * am + ux * bm
    xi = xp
    yi = yp
    vxi = vxp
    vyi = vyp
    w = Lower4(1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    for it in range(max(max_iterations, 1)):
        jt = plane_jacobian_terms(xi, yi, vxi, vyi, h_m, vz_mps, k)
        he, ha, hd, hm = plane_measurement(xi, yi, vxi, vyi, h_m, vz_mps, k)
        dx = xp - xi
        dy = yp - yi
        dvx = vxp - vxi
        dvy = vyp - vyi
        if dc:
            jt, re, ra = _direction_cosine_rows(jt, xi, yi, h_m, ux, uy, pu, pt, w_e, w_a,
                                                dx, dy)
        else:
            # weighted residuals w_j (y_j − h_j(s_i) − h_j (s̆ − s_i))
            re = w_e * (y_elev - he - jt.elev_x * dx - jt.elev_y * dy) if have_e else 0.0
            ra = (w_a * (wrap_angle_scalar(y_azim - ha) - jt.azim_x * dx - jt.azim_y * dy)
                  if have_a else 0.0)
        rd = w_d * (y_delay - hd - jt.delay_x * dx - jt.delay_y * dy) if have_d else 0.0
        rm = (w_m * (y_doppler - hm - jt.dopp_x * dx - jt.dopp_y * dy - jt.dopp_vx * dvx
                     - jt.dopp_vy * dvy) if have_m else 0.0)
        g0 = jt.elev_x * re + jt.azim_x * ra + jt.delay_x * rd + jt.dopp_x * rm
        g1 = jt.elev_y * re + jt.azim_y * ra + jt.delay_y * rd + jt.dopp_y * rm
        g2 = jt.dopp_vx * rm
        g3 = jt.dopp_vy * rm
        # Y_i = M_p⁻¹ + J_i = L Lᵀ; the step Y_i⁻¹ g = Wᵀ(W g) with W = L⁻¹
        yinfo = sym4_add(prior_info, plane_fisher_from_terms(jt, w_e, w_a, w_d, w_m))
        w = sym4_inverse_factor(yinfo)
        d0, d1, d2, d3 = lower4_gram_matvec(w, g0, g1, g2, g3)
        xo = xi
        yo = yi
        vxo = vxi
        vyo = vyi
        xi = xp + d0
        yi = yp + d1
        vxi = vxp + d2
        vyi = vyp + d3
        if it >= 1 and sym4_quadform(yinfo, xi - xo, yi - yo, vxi - vxo, vyi - vyo) <= tol2:
            break
    return PlaneEstimate(xi, yi, vxi, vyi, lower4_gram(w))


@jitable
def plane_iekf_update(pred, y_elev, y_azim, y_delay, y_doppler, h_m, vz_mps, iterations, k):
    """Iterated EKF update of the plane geometry from the prediction and M_p.

    :func:`plane_iekf_update_info` with M_p⁻¹ computed here (through the Cholesky factor of
    M_p). Parameters and return value as there.
    """
    return plane_iekf_update_info(pred, sym4_inverse(pred.cov), y_elev, y_azim, y_delay,
                                  y_doppler, h_m, vz_mps, iterations, k)


@jitable
def plane_ekf_update(pred, y_elev, y_azim, y_delay, y_doppler, h_m, vz_mps, k):
    """The plain EKF update (one linearisation at the prediction): :func:`plane_iekf_update`
    with ``iterations = 1``."""
    return plane_iekf_update(pred, y_elev, y_azim, y_delay, y_doppler, h_m, vz_mps, 1, k)


class PlaneExtendedKalmanFilter:
    """A thin stateful iterated EKF of the plane geometry; the equations live in the kernels.

    Parameters
    ----------
    params : SystemParams
        System parameters.
    s0 : array_like, shape (4,)
        Prior mean [x m, y m, v_x m/s, v_y m/s].
    P0 : array_like, shape (4, 4)
        Prior MSE matrix (symmetric positive definite).
    iterations : int, optional
        Linearisations per update (default :data:`PLANE_UPDATE_ITERATIONS`, the closed
        loop's).

    Attributes
    ----------
    s : ndarray, shape (4,)
        Current estimate (posterior after :meth:`update`, prediction after :meth:`predict`).
    P : ndarray, shape (4, 4)
        Current MSE matrix.
    """

    def __init__(self, params, s0, P0, iterations: int | None = None):
        self._k = params.constants()
        self.iterations = PLANE_UPDATE_ITERATIONS if iterations is None else int(iterations)
        if self.iterations < 1:
            raise ValueError(f"iterations={iterations!r} out of range; allowed: >= 1")
        s0 = np.asarray(s0, dtype=float).reshape(4)
        self._est = PlaneEstimate(*(float(a) for a in s0),
                                  sym4_from_array(checked_prior_cov(P0, 4)))

    @property
    def estimate(self) -> PlaneEstimate:
        """The current estimate as the kernels' :class:`PlaneEstimate`."""
        return self._est

    @property
    def s(self) -> np.ndarray:
        e = self._est
        return np.array([e.x_m, e.y_m, e.vx_mps, e.vy_mps])

    @property
    def P(self) -> np.ndarray:
        return sym4_to_array(self._est.cov)

    def predict(self, dpos_x_m: float = 0.0, dvel_x_mps: float = 0.0, dpos_y_m: float = 0.0,
                dvel_y_mps: float = 0.0) -> None:
        """Predict with the UAV control input per axis (position m, velocity m/s parts)."""
        self._est = plane_ekf_predict(self._est, float(dpos_x_m), float(dvel_x_mps),
                                      float(dpos_y_m), float(dvel_y_mps), self._k)

    def update(self, y, altitude_m: float | None = None, vz_mps: float = 0.0) -> None:
        """Update with y = [elevation rad, azimuth rad, delay s, Doppler Hz] (NaN: missing).

        ``altitude_m`` defaults to the parameters' ``altitude_m``.
        """
        y = np.asarray(y, dtype=float).reshape(4)
        h = self._k.altitude_m if altitude_m is None else float(altitude_m)
        self._est = plane_iekf_update(self._est, float(y[0]), float(y[1]), float(y[2]),
                                      float(y[3]), h, float(vz_mps), self.iterations, self._k)


__all__ = ["PLANE_UPDATE_ITERATIONS", "PlaneEstimate", "PlaneExtendedKalmanFilter",
           "plane_ekf_predict", "plane_ekf_update", "plane_iekf_update", "plane_iekf_update_info",
           "plane_iekf_update_tol"]
