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

Two forms of the bounds:

- :func:`plane_pcrb_from_information`: M̆ = (M_p⁻¹ + J)⁻¹ for any information J by the
  4 × 4 Cholesky factorisation (the general form; the reference of the design objective
  :func:`uavisac.design.p1_plane.plane_p1_value` and of the brute-force benchmarks);
- :func:`plane_pcrb_blocks` (through :func:`plane_predicted_pcrb`): the same traces by 2 × 2
  block algebra that uses the structure of the plane's J (an isotropic-plus-radial position
  block and the rank-one Doppler term), without square roots and with one 2 × 2 inverse; the
  closed loop's bounds and the design's objective (grid values and, differentiated, the
  Newton refinement's jets) are this form. Against ``numpy.linalg.inv`` (tests) the
  Cholesky form is within ~ε cond(M_p⁻¹ + J); the block form, whose Schur complement of the
  prior cancels when position and velocity information are strongly correlated, within
  ~100 ε cond(M_p⁻¹) (relative 2e-10 at cond 1e4); on the closed loop's priors (cond ~1e3)
  both are within 4e-12 of a 50-digit computation.
"""

from __future__ import annotations

from typing import NamedTuple

from uavisac._jit import jitable
from uavisac.model.plane import (
    plane_fisher_from_terms,
    plane_information_weights,
    plane_jacobian_terms,
)
from uavisac.model.radar import fisher_constants
from uavisac.sym4 import sym4_add, sym4_inverse_diag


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
def plane_pcrb_from_information(prior_info, j):
    """Traces of the position and velocity blocks of (M_p⁻¹ + J)⁻¹ for any information J
    (4 × 4 Cholesky factorisation; ``sym4.sym4_inverse_diag``).

    Parameters
    ----------
    prior_info, j : Sym4
        M_p⁻¹ (positive definite) and J (positive semidefinite), state order (x, y, v_x, v_y).

    Returns
    -------
    pcrb_pos_m2, pcrb_vel_m2ps2 : float
    """
    d0, d1, d2, d3 = sym4_inverse_diag(sym4_add(prior_info, j))
    return d0 + d1, d2 + d3


class PlanePriorBlocks(NamedTuple):
    """Constants of :func:`plane_pcrb_blocks` for one prior M_p⁻¹ and altitude H
    (:func:`plane_prior_blocks`).

    With the blocks P_pp, P_pv = Y, P_vv of M_p⁻¹: S = P_vv⁻¹, T0 = Y S and the Schur
    complement Z0 = P_pp − T0 Yᵀ; the measurement constants K1 = H⁴/c1, K2 = 4/(c² c2),
    K3 = 4 f_c²/(c² c3) (:func:`uavisac.model.radar.fisher_constants`), K4 = 1/c4
    (c_i = ``var_scale_i``); h2 = H².
    """

    h2: float
    k1: float
    k2: float
    k3: float
    k4: float
    s00: float
    s01: float
    s11: float
    t00: float
    t01: float
    t10: float
    t11: float
    z00: float
    z01: float
    z11: float


@jitable
def plane_prior_blocks(h, prior_info, k):
    """The :class:`PlanePriorBlocks` of the prior information ``prior_info`` (Sym4) at
    altitude ``h`` (m) for the constants ``k``."""
    h2, k1, k2, k3 = fisher_constants(h, k)
    p = prior_info
    idet = 1.0 / (p.m22 * p.m33 - p.m23 * p.m23)
    s00 = p.m33 * idet
    s01 = -p.m23 * idet
    s11 = p.m22 * idet
    t00 = p.m02 * s00 + p.m03 * s01
    t01 = p.m02 * s01 + p.m03 * s11
    t10 = p.m12 * s00 + p.m13 * s01
    t11 = p.m12 * s01 + p.m13 * s11
    return PlanePriorBlocks(h2, k1, k2, k3, 1.0 / k.var_scale_4, s00, s01, s11, t00, t01, t10, t11,
                            p.m00 - (t00 * p.m02 + t01 * p.m03),
                            p.m01 - (t00 * p.m12 + t01 * p.m13),
                            p.m11 - (t10 * p.m12 + t11 * p.m13))


class PlaneSchurTerms(NamedTuple):
    """The 2 × 2 blocks of M̆ = (M_p⁻¹ + J)⁻¹ in factored form (:func:`plane_schur_terms`):
    s = S r, β' = β/(1 + β rᵀ s), Z = Z0 + A + β' e eᵀ and T = T0 + β' e sᵀ."""

    sx: float
    sy: float
    bp: float
    w00: float
    w01: float
    w11: float
    u00: float
    u01: float
    u10: float
    u11: float


@jitable(inline="always")
def plane_schur_terms(x, y, nx, ny, a00, a01, a11, beta, b):
    """The Sherman–Morrison / Schur-complement step of :func:`plane_pcrb_blocks`, shared with
    the design's jet (:func:`uavisac.design.p1_plane.plane_fast_jet`).

    For J = [[A + β n nᵀ, β n rᵀ], [β r nᵀ, β r rᵀ]] (A = [[a00, a01], [a01, a11]], the
    Doppler's n = (nx, ny), r = (x, y)) and the prior constants ``b``: s = S r,
    β' = β/(1 + β rᵀ s), e = n − T0 r, Z = Z0 + A + β' e eᵀ (w00, w01, w11) and
    T = T0 + β' e sᵀ (u00, u01, u10, u11); then M̆_pp = Z⁻¹, M̆_pv = −Z⁻¹ T and
    M̆_vv = S − β' s sᵀ + Tᵀ Z⁻¹ T.

    Returns
    -------
    PlaneSchurTerms
    """
    sx = b.s00 * x + b.s01 * y
    sy = b.s01 * x + b.s11 * y
    bp = beta / (1.0 + beta * (x * sx + y * sy))
    ex = nx - (b.t00 * x + b.t01 * y)
    ey = ny - (b.t10 * x + b.t11 * y)
    bex = bp * ex
    bey = bp * ey
    return PlaneSchurTerms(sx, sy, bp, b.z00 + a00 + bex * ex, b.z01 + a01 + bex * ey,
                           b.z11 + a11 + bey * ey, b.t00 + bex * sx, b.t01 + bex * sy,
                           b.t10 + bey * sx, b.t11 + bey * sy)


@jitable(inline="always")
def plane_pcrb_blocks(x, y, vx, vy, hvz, b):
    """Predicted PCRBs at (x, y, v_x, v_y) by 2 × 2 block algebra (module docstring), with
    the prior constants ``b`` (:class:`PlanePriorBlocks`) and ``hvz`` = H v_z (m²/s).

    With p = 1/d², the information of :func:`plane_fisher_information` is
    J = [[A + β n nᵀ, β n rᵀ], [β r nᵀ, β r rᵀ]]: Doppler β = K3 p³, n = v − g p r,
    g = r·v + H v_z; elevation, delay and azimuth A = a_u u uᵀ + a_t t tᵀ (u = r/ρ,
    t ⟂ u), a_u = K1 p⁵ + K2 ρ² p³, a_t = K4 p³ (at ρ = 0: u = (1, 0), a_t = 0). With
    s = S r, γ = rᵀ s, β' = β/(1 + β γ) and e = n − T0 r, the velocity block V = P_vv + β r rᵀ
    has V⁻¹ = S − β' s sᵀ (Sherman–Morrison), T = (P_pv + β n rᵀ) V⁻¹ = T0 + β' e sᵀ and the
    Schur complement of V is Z = Z0 + A + β' e eᵀ (the rank-one Doppler terms combine
    without cancellation). Then M̆_pp = Z⁻¹, M̆_vv = V⁻¹ + Tᵀ Z⁻¹ T:

        PCRB_r = tr Z / det Z,   PCRB_v = ⟨adj Z, T Tᵀ⟩ / det Z + tr S − β' sᵀ s.

    Returns
    -------
    pcrb_pos_m2, pcrb_vel_m2ps2 : float
    """
    rho2 = x * x + y * y
    p = 1.0 / (rho2 + b.h2)
    p3 = p * p * p
    au = b.k1 * p3 * p * p + b.k2 * rho2 * p3
    # A = a_u u uᵀ + a_t t tᵀ; at ρ = 0 u = (1, 0) and a_t = 0, written without a branch
    # (a select: the kernel is inlined into vectorised loops and into numba parfors)
    nadir = 1.0 * (rho2 == 0.0)
    at = b.k4 * p3 * (1.0 - nadir)
    ir = 1.0 / (rho2 + nadir)
    xx = (x * x + nadir) * ir
    yy = y * y * ir
    a00 = au * xx + at * yy
    a11 = au * yy + at * xx
    a01 = (au - at) * x * y * ir
    g = (x * vx + y * vy + hvz) * p
    sx, sy, bp, w00, w01, w11, u00, u01, u10, u11 = plane_schur_terms(
        x, y, vx - g * x, vy - g * y, a00, a01, a11, b.k3 * p3, b)
    q00 = u00 * u00 + u01 * u01
    q01 = u00 * u10 + u01 * u11
    q11 = u10 * u10 + u11 * u11
    idet = 1.0 / (w00 * w11 - w01 * w01)
    return ((w00 + w11) * idet,
            (w11 * q00 - 2.0 * w01 * q01 + w00 * q11) * idet
            + (b.s00 + b.s11 - bp * (sx * sx + sy * sy)))


@jitable
def plane_predicted_pcrb(x, y, vx, vy, h, vz, prior_info, k):
    """Predicted PCRBs of position and velocity, the traces of the blocks of
    M̆ = (M_p⁻¹ + J)⁻¹ (eq. ``formu::PCRB`` in the plane), J at the state s.

    :func:`plane_pcrb_blocks` with :func:`plane_prior_blocks` (the closed loop computes the
    blocks once for its two bounds of a slot).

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
    return plane_pcrb_blocks(x, y, vx, vy, h * vz, plane_prior_blocks(h, prior_info, k))


__all__ = ["PlanePriorBlocks", "PlaneSchurTerms",
           "plane_fisher_information", "plane_pcrb_blocks", "plane_pcrb_from_information",
           "plane_predicted_pcrb", "plane_prior_blocks", "plane_schur_terms"]
