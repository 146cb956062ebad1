"""Fisher information and Cramér-Rao bounds of the relative state.

Notation (paper Sec. II-C): with the Jacobian H_n = [[ι, 0], [κ, 0], [ζ, ν]] and the
(predicted) noise covariance Q_m = diag(σ_1², σ_2², σ_3²), the measurement Fisher information
is J = H_nᵀ Q_m⁻¹ H_n,

    J_11 = ι²/σ_1² + κ²/σ_2² + ζ²/σ_3²,  J_12 = ζ ν / σ_3²,  J_22 = ν² / σ_3²,

the predicted measurement MSE matrix is M̆_m = J⁻¹, and with the prior information
Mp⁻¹ = [[r_11, r_12], [r_12, r_22]] the predicted MSE matrix is M̆ = (J + Mp⁻¹)⁻¹ whose
diagonal gives the predicted PCRBs of eq. ``formu::PCRB`` (expanded in ``ABdef``, ``Ldef``):

    PCRB_x = [M̆⁻¹]_22 / det(M̆⁻¹),   PCRB_v = [M̆⁻¹]_11 / det(M̆⁻¹).

Everything stays in state units (m, m/s), where the information is well scaled, and singular
geometry (x = 0 without prior: the Doppler carries no velocity information) gives +inf bounds,
never NaN. All functions broadcast over arrays and compile under numba (error_model='numpy').
"""

from __future__ import annotations

import numpy as np

from uavisac._jit import jitable
from uavisac.model.motion import inverse_2x2, predict_cov
from uavisac.model.radar import jacobian_terms, noise_variances


@jitable
def fisher_information(x, v, k):
    """Measurement Fisher information J = H_nᵀ Q_m⁻¹ H_n at the state (x, v).

    Parameters
    ----------
    x, v : array_like
        Relative position (m) and velocity (m/s) at which H_n and Q_m are evaluated: the
        predicted state for eq. ``predMeaNoiVar``, the true state for the actual bound.
    k : ModelConstants

    Returns
    -------
    j11, j12, j22 : array_like
        In m⁻², m⁻¹(m/s)⁻¹, (m/s)⁻².
    """
    iota, kappa, zeta, nu = jacobian_terms(x, v, k)
    s1, s2, s3 = noise_variances(x, k)
    j11 = iota * iota / s1 + kappa * kappa / s2 + zeta * zeta / s3
    j12 = zeta * nu / s3
    j22 = nu * nu / s3
    return j11, j12, j22


@jitable
def inverse_diag_2x2(a, b, d):
    """Diagonal of the inverse of the symmetric positive definite 2×2 [[a, b], [b, d]].

    Returns (d / det, a / det) with det = a d - b². Arithmetic only (numba-compatible);
    the matrix must be positive definite (a prior information Mp⁻¹ makes it so).
    """
    det = a * d - b * b
    return d / det, a / det


def measurement_mse(x, v, k):
    """Predicted measurement MSE matrix M̆_m = (H_nᵀ Q̆_m⁻¹ H_n)⁻¹ (Sec. II-C).

    Returns
    -------
    m11, m12, m22 : array_like
        Entries of M̆_m (m², m²/s, m²/s²); +inf where the matrix is singular (x = 0).
    """
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    m11 = crb_pos(x, k)
    m22 = crb_vel(x, v, k)
    # m12 = -J_12 / det(J) = -ζ CRB_x / ν; at x = 0 the velocity is unobservable and the
    # cross term is reported as 0 (its bound m22 is +inf).
    _, _, zeta, nu = jacobian_terms(x, v, k)
    with np.errstate(divide="ignore", invalid="ignore"):
        m12 = np.where(nu != 0.0, -zeta * m11 / np.where(nu != 0.0, nu, 1.0), 0.0)
    return m11, m12, m22


@jitable
def measurement_crb(x, v, k):
    """Measurement CRBs without prior, the diagonal of M̆_m = J⁻¹ (Sec. III-B).

    CRB_x = (ι²/σ_1² + κ²/σ_2²)⁻¹ and CRB_v = σ_3²/ν² + (ζ²/ν²) CRB_x = (σ_3² + ζ² CRB_x)/ν²,
    evaluated at (x, v). Kernel: at x = 0 (ν = 0) CRB_v is a division by zero, +inf under
    NumPy semantics; use :func:`crb_vel` from Python.

    Returns
    -------
    crb_pos_m2, crb_vel_m2ps2 : float or ndarray
    """
    iota, kappa, zeta, nu = jacobian_terms(x, v, k)
    s1, s2, s3 = noise_variances(x, k)
    cx = 1.0 / (iota * iota / s1 + kappa * kappa / s2)
    return cx, (s3 + zeta * zeta * cx) / (nu * nu)


def crb_pos(x, k):
    """Measurement CRB of the relative position, CRB_x(x) = (ι²/σ_1² + κ²/σ_2²)⁻¹ (Sec. III-B).

    Independent of the velocity; finite everywhere. m².
    """
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore"):
        return measurement_crb(x, 0.0 * x, k)[0]


def crb_vel(x, v, k):
    """Measurement CRB of the relative velocity (Sec. III-B),

    CRB_v(x, v) = σ_3²/ν² + (ζ²/ν²) CRB_x(x) = (σ_3² + ζ² CRB_x) / ν²,

    +inf at x = 0 (ν = 0), never NaN. m²/s².
    """
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    with np.errstate(divide="ignore"):
        return measurement_crb(x, v, k)[1]


def sp1_objective(x, v, alpha, k):
    """Objective of (SP1) (eq. ``opt-sp``): g(x, v) = α CRB_x(x) + (1 - α) CRB_v(x, v)."""
    cx = crb_pos(x, k)
    cv = crb_vel(x, v, k)
    # α = 1 ignores the velocity bound entirely (0 · inf at x = 0 is not NaN but 0).
    with np.errstate(invalid="ignore"):
        return np.where(np.asarray(alpha) == 1.0, cx, alpha * cx + (1.0 - alpha) * cv)


@jitable
def predicted_pcrb(x, v, r11, r12, r22, k):
    """Predicted PCRBs of position and velocity (eqs. ``formu::PCRB``, ``ABdef``, ``Ldef``).

    Parameters
    ----------
    x, v : array_like
        Predicted relative position x̆ (m) and velocity v̆ (m/s) at which the predicted
        noise variances (eq. ``predMeaNoiVar``) and H_n are evaluated.
    r11, r12, r22 : array_like
        Entries of the prior information Mp⁻¹ (inverse state-prediction MSE matrix).
    k : ModelConstants

    Returns
    -------
    pcrb_pos_m2, pcrb_vel_m2ps2 : array_like
        [M̆]_11 and [M̆]_22 with M̆ = (M̆_m⁻¹ + Mp⁻¹)⁻¹.

    Notes
    -----
    Arithmetic only, so numba compiles it for the Monte Carlo engine. The prior information
    must be positive definite (it always is inside the filter); for bounds without a prior use
    :func:`crb_pos`, :func:`crb_vel` and :func:`measurement_mse`, which handle x = 0.
    """
    j11, j12, j22 = fisher_information(x, v, k)
    return inverse_diag_2x2(r11 + j11, r12 + j12, r22 + j22)


@jitable
def pcrb_recursion_step(m11, m12, m22, j11, j12, j22, k):
    """One step of the PCRB recursion M⁺ = ((G M Gᵀ + Q_s)⁻¹ + J)⁻¹ (Sec. II-C).

    The prediction is eq. ``SEmodel``'s covariance (``model.motion.predict_cov``), the
    update adds the measurement Fisher information J of the next slot, evaluated by the
    caller at the (planned) geometry: the only geometry-specific input, so the same step
    serves every geometry. With J = J(x̆, v̆) at a designed state this is the predicted MSE
    M̆ of eq. ``formu::PCRB`` (certainty equivalent: the posterior MSE is taken equal to the
    predicted PCRB).

    Parameters
    ----------
    m11, m12, m22 : float
        MSE matrix M of the previous slot (m², m²/s, m²/s²), positive definite.
    j11, j12, j22 : float
        Fisher information J of the next slot (m⁻², m⁻¹(m/s)⁻¹, (m/s)⁻²), positive
        semi-definite.
    k : ModelConstants
        Uses slot_s and process_noise.

    Returns
    -------
    m11, m12, m22 : float
        M⁺.
    """
    p11, p12, p22 = predict_cov(m11, m12, m22, k)
    r11, r12, r22 = inverse_2x2(p11, p12, p22)
    return inverse_2x2(r11 + j11, r12 + j12, r22 + j22)
