"""Extended Kalman filter of the relative state (paper Sec. II-A).

State x_n = [x_n, v_n] (relative position m, relative velocity m/s), control u_{A,n} (the
UAV's own motion increment), measurements y_n = [φ, τ, μ] (eq. ``MeasurementModel``).

Prediction (eq. ``SEmodel`` without noise)::

    x̆_n  = G x̂_{n-1} − u_{A,n}
    M_p,n = G M_{n-1} Gᵀ + Q_s

Update, written in information form with whitened measurements::

    Y   = M_p⁻¹ + Σ_i h_iᵀ h_i / σ̆_i²              (h_i: row i of H_n at x̆_n)
    M_n = Y⁻¹
    x̂_n = x̆_n + M_n Σ_i h_iᵀ (y_i − h_i(x̆_n)) / σ̆_i²

which is algebraically the paper's K_n = M_p H_nᵀ (Q̆_m + H_n M_p H_nᵀ)⁻¹ update but never
forms the 3 × 3 innovation covariance. In SI units that matrix has a condition number near
1e24 (delays ~1e-7 s with σ ~ 1e-11 s beside Doppler ~1e3 Hz); in the information form every
term is an O(1)-scaled whitened residual and the 2 × 2 information stays well conditioned.
The determinant of Y is assembled from non-negative parts (det J is known in closed form),
so M_n stays symmetric positive definite.

The measurement covariance is the predicted one (eq. ``predMeaNoiVar``), evaluated at the
predicted state: the filter never reads the truth. A NaN measurement component carries no
information; a slot whose three components are all NaN is a prediction-only slot.
"""

from __future__ import annotations

import numpy as np

from uavisac._jit import jitable
from uavisac.model.motion import inverse_2x2, predict_cov, predict_state
from uavisac.model.radar import jacobian_terms, measurement, noise_variances

#: Linearisations of the EKF update per slot in the closed loop (``simulation.closed_loop``)
#: and the line tracker. 1 is the paper's EKF; under the paper's process noise its Doppler
#: linearisation error makes it overconfident (NEES ≈ 5 instead of 2, docs/errata.md E20); a
#: second Gauss-Newton iteration restores consistency.
UPDATE_ITERATIONS = 2


@jitable
def ekf_predict(x, v, m11, m12, m22, dpos_m, dvel_mps, k):
    """EKF prediction step: x̆ = G x̂ − u_A, M_p = G M Gᵀ + Q_s (Sec. II-A).

    Parameters
    ----------
    x, v : float
        Posterior relative position (m) and velocity (m/s) of the previous slot.
    m11, m12, m22 : float
        Posterior MSE matrix M_{n-1} entries (m², m²/s, m²/s²).
    dpos_m, dvel_mps : float
        Control input u_{A,n} = ((v_{A,n} − v_{A,n−1}) ΔT, v_{A,n} − v_{A,n−1}).
    k : ModelConstants
        Uses slot_s and process_noise.

    Returns
    -------
    xp, vp, p11, p12, p22 : float
        Predicted state and state-prediction MSE matrix M_p.

    Notes
    -----
    The motion model's kernels :func:`uavisac.model.motion.predict_state` and
    :func:`~uavisac.model.motion.predict_cov` (the PCRB recursion uses the latter too).
    """
    xp, vp = predict_state(x, v, dpos_m, dvel_mps, k)
    p11, p12, p22 = predict_cov(m11, m12, m22, k)
    return xp, vp, p11, p12, p22


@jitable
def ekf_update(xp, vp, p11, p12, p22, y_elev, y_delay, y_doppler, k):
    """EKF measurement update in information form with whitened residuals (Sec. II-A).

    The paper's EKF: one linearisation at the predicted state. Same as
    :func:`iekf_update` with one iteration.

    Parameters
    ----------
    xp, vp : float
        Predicted relative position x̆ (m) and velocity v̆ (m/s).
    p11, p12, p22 : float
        State-prediction MSE matrix M_p.
    y_elev, y_delay, y_doppler : float
        Measured elevation (rad), round-trip delay (s), Doppler (Hz); NaN = missing.
    k : ModelConstants

    Returns
    -------
    x, v, m11, m12, m22 : float
        Posterior state and MSE matrix M_n.
    """
    return iekf_update(xp, vp, p11, p12, p22, y_elev, y_delay, y_doppler, 1, k)


@jitable
def iekf_update(xp, vp, p11, p12, p22, y_elev, y_delay, y_doppler, iterations, k):
    """Iterated EKF update (Gauss-Newton on the MAP cost), information form, whitened.

    Iteration i linearises h at the current iterate x_i (x_0 = x̆) and sets

        x_{i+1} = x̆ + M_i H_iᵀ Q̆_m⁻¹ (y − h(x_i) − H_i (x̆ − x_i)),
        M_i = (M_p⁻¹ + H_iᵀ Q̆_m⁻¹ H_i)⁻¹.

    One iteration is the paper's EKF. The noise covariance stays the predicted one,
    evaluated at x̆ (eq. ``predMeaNoiVar``). More iterations remove the linearisation error
    of the Doppler, which is bilinear in (x, v): under the paper's process noise (q~ = 5) the
    velocity prediction error (~1 m/s) times the position error makes the one-step EKF
    overconfident (see ``docs/errata.md``, E20).

    Parameters
    ----------
    xp, vp, p11, p12, p22, y_elev, y_delay, y_doppler, k
        As in :func:`ekf_update`.
    iterations : int
        Number of linearisations (>= 1).

    Returns
    -------
    x, v, m11, m12, m22 : float
    """
    have1 = y_elev == y_elev
    have2 = y_delay == y_delay
    have3 = y_doppler == y_doppler
    if not (have1 or have2 or have3):
        return xp, vp, p11, p12, p22
    s1, s2, s3 = noise_variances(xp, k)
    w1 = 1.0 / np.sqrt(s1)
    w2 = 1.0 / np.sqrt(s2)
    w3 = 1.0 / np.sqrt(s3)
    r11, r12, r22 = inverse_2x2(p11, p12, p22)
    det_r = r11 * r22 - r12 * r12
    xi = xp
    vi = vp
    m11 = p11
    m12 = p12
    m22 = p22
    for _ in range(max(iterations, 1)):
        iota, kappa, zeta, nu = jacobian_terms(xi, vi, k)
        h1, h2, h3 = measurement(xi, vi, k)
        # Whitened rows h_i / σ_i and residuals (y − h(x_i) − H_i (x̆ − x_i)) / σ_i.
        dx = xp - xi
        dv = vp - vi
        a1 = iota * w1 if have1 else 0.0
        a2 = kappa * w2 if have2 else 0.0
        b3 = zeta * w3 if have3 else 0.0
        c3 = nu * w3 if have3 else 0.0
        e1 = (y_elev - h1) * w1 - a1 * dx if have1 else 0.0
        e2 = (y_delay - h2) * w2 - a2 * dx if have2 else 0.0
        e3 = (y_doppler - h3) * w3 - b3 * dx - c3 * dv if have3 else 0.0
        # Measurement information J and the posterior information R + J.
        ja = a1 * a1 + a2 * a2  # position information from elevation and delay
        j11 = ja + b3 * b3
        j12 = b3 * c3
        j22 = c3 * c3
        y11 = r11 + j11
        y12 = r12 + j12
        y22 = r22 + j22
        # det(R + J) = det R + det J + (r11 j22 + r22 j11 − 2 r12 j12), det J = ja c3² exactly.
        det = det_r + ja * j22 + (r11 * j22 + r22 * j11 - 2.0 * r12 * j12)
        m11 = y22 / det
        m12 = -y12 / det
        m22 = y11 / det
        g1 = a1 * e1 + a2 * e2 + b3 * e3
        g2 = c3 * e3
        xi = xp + m11 * g1 + m12 * g2
        vi = vp + m12 * g1 + m22 * g2
    return xi, vi, m11, m12, m22


def checked_prior_cov(P0, n: int) -> np.ndarray:
    """The n × n prior MSE matrix the filter kernels use, or ValueError.

    The kernels read the upper triangle: P0 must be finite, symmetric (to ``allclose``) and
    its upper triangle positive definite; that symmetric matrix is returned.
    """
    P0 = np.asarray(P0, dtype=float).reshape(n, n)
    if (not np.all(np.isfinite(P0)) or not np.allclose(P0, P0.T)
            or np.any(np.linalg.eigvalsh(P0, UPLO="U") <= 0)):
        raise ValueError(f"P0={P0.tolist()!r} is not symmetric positive definite")
    return np.triu(P0) + np.triu(P0, 1).T


class ExtendedKalmanFilter:
    """A thin stateful EKF for one UAV (Sec. II-A); the equations live in the kernels.

    Parameters
    ----------
    params : SystemParams
        System parameters.
    x0 : array_like, shape (2,)
        Prior mean [relative position m, relative velocity m/s].
    P0 : array_like, shape (2, 2)
        Prior MSE matrix.

    Attributes
    ----------
    x : ndarray, shape (2,)
        Current estimate (posterior after :meth:`update`, prediction after :meth:`predict`).
    P : ndarray, shape (2, 2)
        Current MSE matrix.
    """

    def __init__(self, params, x0, P0):
        self._k = params.constants()
        self.x = np.asarray(x0, dtype=float).reshape(2).copy()
        self.P = checked_prior_cov(P0, 2)

    def predict(self, dpos_m: float = 0.0, dvel_mps: float = 0.0) -> None:
        """Predict with the UAV control input u_A = (dpos_m, dvel_mps)."""
        xp, vp, p11, p12, p22 = ekf_predict(
            self.x[0], self.x[1], self.P[0, 0], self.P[0, 1], self.P[1, 1], dpos_m, dvel_mps,
            self._k,
        )
        self.x = np.array([xp, vp])
        self.P = np.array([[p11, p12], [p12, p22]])

    def update(self, y) -> None:
        """Update with y = [elevation rad, delay s, Doppler Hz] (NaN entries: missing)."""
        y = np.asarray(y, dtype=float).reshape(3)
        x, v, m11, m12, m22 = ekf_update(
            self.x[0], self.x[1], self.P[0, 0], self.P[0, 1], self.P[1, 1], y[0], y[1], y[2],
            self._k,
        )
        self.x = np.array([x, v])
        self.P = np.array([[m11, m12], [m12, m22]])
