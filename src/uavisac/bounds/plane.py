"""Fisher information and predicted PCRBs of the plane geometry.

With the plane Jacobian rows h_i (elevation, azimuth, delay, Doppler; see
:mod:`uavisac.model.plane`) and the information weights w_i = 1/σ_i² evaluated at the
state (predicted: eq. ``predMeaNoiVar`` at the prediction; actual: at the true state), the
measurement Fisher information of s = [x, y, v_x, v_y] is

    J = Σ_i w_i h_iᵀ h_i,

and with the prior information M_p⁻¹ the predicted MSE matrix is M̆ = (M_p⁻¹ + J)⁻¹ (Sec.
II-C, eq. ``formu::PCRB``), whose position and velocity blocks give the predicted PCRBs

    PCRB_r = M̆_11 + M̆_22 (m²),   PCRB_v = M̆_33 + M̆_44 (m²/s²),

weighted in (P1) as α PCRB_r + (1 − α) PCRB_v. With y = v_y = v_z = 0 and no azimuth
(a4 → ∞) the (x, v_x) block of J is the line geometry's
(:func:`uavisac.bounds.pcrb.fisher_information`).
"""

from __future__ import annotations

from uavisac._jit import jitable
from uavisac.model.plane import plane_information_weights, plane_jacobian_terms
from uavisac.sym4 import Sym4, sym4_add, sym4_inverse_diag


@jitable
def plane_fisher_from_terms(jt, w_elev, w_azim, w_delay, w_dopp):
    """J = Σ_i w_i h_iᵀ h_i from Jacobian entries ``jt`` (PlaneJacobian) and weights."""
    ax = jt.elev_x * w_elev
    ay = jt.elev_y * w_elev
    bx = jt.azim_x * w_azim
    by = jt.azim_y * w_azim
    cx = jt.delay_x * w_delay
    cy = jt.delay_y * w_delay
    mx = jt.dopp_x * w_dopp
    my = jt.dopp_y * w_dopp
    mvx = jt.dopp_vx * w_dopp
    mvy = jt.dopp_vy * w_dopp
    return Sym4(
        ax * jt.elev_x + bx * jt.azim_x + cx * jt.delay_x + mx * jt.dopp_x,
        ax * jt.elev_y + bx * jt.azim_y + cx * jt.delay_y + mx * jt.dopp_y,
        mx * jt.dopp_vx,
        mx * jt.dopp_vy,
        ay * jt.elev_y + by * jt.azim_y + cy * jt.delay_y + my * jt.dopp_y,
        my * jt.dopp_vx,
        my * jt.dopp_vy,
        mvx * jt.dopp_vx,
        mvx * jt.dopp_vy,
        mvy * jt.dopp_vy,
    )


@jitable
def plane_fisher_information(x, y, vx, vy, h, vz, k):
    """Measurement Fisher information J(s) of the plane geometry at the state s.

    Jacobian and noise variances both at (x, y, v_x, v_y) and altitude h, vertical speed v_z
    (the predicted information of eq. ``predMeaNoiVar`` at the prediction, the actual one
    at the true state).

    Returns
    -------
    Sym4
        Upper triangle of J in state order (x, y, v_x, v_y); units m⁻², m⁻¹(m/s)⁻¹, (m/s)⁻².
    """
    jt = plane_jacobian_terms(x, y, vx, vy, h, vz, k)
    w1, w2, w3, w4 = plane_information_weights(x, y, h, k)
    return plane_fisher_from_terms(jt, w1, w2, w3, w4)


@jitable
def plane_predicted_pcrb(x, y, vx, vy, h, vz, prior_info, k):
    """Predicted PCRBs of position and velocity, the traces of the blocks of
    M̆ = (M_p⁻¹ + J)⁻¹ (eq. ``formu::PCRB`` in the plane).

    Parameters
    ----------
    x, y, vx, vy : float
        State at which J is evaluated (m, m/s).
    h, vz : float
        Altitude (m) and vertical speed (m/s) of the UAV.
    prior_info : Sym4
        Prior information M_p⁻¹ (positive definite).
    k : ModelConstants

    Returns
    -------
    pcrb_pos_m2, pcrb_vel_m2ps2 : float
        M̆_11 + M̆_22 and M̆_33 + M̆_44.
    """
    j = plane_fisher_information(x, y, vx, vy, h, vz, k)
    d0, d1, d2, d3 = sym4_inverse_diag(sym4_add(prior_info, j))
    return d0 + d1, d2 + d3


__all__ = ["plane_fisher_from_terms", "plane_fisher_information", "plane_predicted_pcrb"]
