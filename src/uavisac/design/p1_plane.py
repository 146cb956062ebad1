"""Trajectory design (P1) in the plane geometry (paper footnote 1; issue 8) and its policies.

Each slot the UAV chooses the predicted relative position r̆ = (x̆, y̆) (and, when climbing is
allowed, its altitude H̆) minimising

    f(r̆, H̆) = α (M̆_11 + M̆_22) + (1 − α) (M̆_33 + M̆_44),
    M̆ = (M_p⁻¹ + J(r̆, v̆, H̆, v̆_z))⁻¹,  v̆ = (r̆ − r̂_{n−1})/ΔT,  v̆_z = (H̆ − H_{n−1})/ΔT,

the weighted predicted PCRB of eq. ``formu::PCRB`` in the plane with the Fisher information J
of :func:`uavisac.bounds.plane.plane_fisher_information` (predicted noise variances of eq.
``predMeaNoiVar`` at the prediction). The feasible set is

- the speed disc |r̆ − η| <= v_max ΔT, η = r̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT (vectors;
  the relative position reached when the UAV hovers, constraint ``opt-1k-cstrt-b``);
- the QoS disc |r̆| <= x_c(H̆), x_c(H)² = snr_const_m2 / qos_gain − H² (``opt-1k-cstrt-a``;
  no constraint when qos_gain = 0);
- with climbing (``max_climb_mps`` > 0): H̆ in [max(H_min, H_{n−1} − v_z,max ΔT),
  min(H_max, H_{n−1} + v_z,max ΔT)]; otherwise H̆ = H_{n−1}.

When the set is empty (the QoS region is out of reach within one slot) the UAV flies at full
speed towards the QoS region, r̆ = η − v_max ΔT η/|η|, at the lowest reachable altitude when
climbing (which widens the QoS disc), and the slot is flagged ``qos_ok = False``, as the line
geometry does (errata E11).

The plane's policies (:mod:`uavisac.design.plane_policies`) call these kernels with the
slot's :class:`~uavisac.design.context.PlaneContext`: η, r̂ in m, H_{n−1} in m, M_p⁻¹ as a
:class:`uavisac.sym4.Sym4`, α in [0, 1], the model constants, and (NaN = none) the previous
design as a warm start of ``proposed``.

Optimality gaps against a brute force (``benchmarks/design_gaps_plane.py``) and the time
per call: ``docs/results.md`` and ``docs/benchmarks.md``, entry 2026-12-13.

The grid is evaluated by :func:`plane_fast_value` (2 × 2 block algebra, no square roots;
tested equal to the reference :func:`plane_p1_value` on :mod:`uavisac.bounds.plane`) in
vectorised batches of 8 points (:func:`plane_fast_values`); the Newton refinement by
:func:`plane_fast_jet`, the value with its exact gradient and Hessian (tested against finite
differences of an independent NumPy form). With exact derivatives the refinement converges
quadratically and ends on the optimum to ~1e-8 m (a last Newton step below the 1e-4 m step
tolerance is taken without evaluation; ``docs/benchmarks.md``, entry 2026-12-13), so that
last-bit differences of the inputs (engine against ``simulate``, Stone Soup against uavisac)
stay small differences of the design.

Policies (:mod:`uavisac.design.plane_policies`): ``proposed`` (:func:`solve_p1_plane`),
``fixed-angle`` (the feasible point nearest to x* along the bearing of r̂_{n−1}; of η if
r̂_{n−1} = 0, +x if both are 0), ``right-above`` (the feasible point nearest to ρ = 0) and
``receding-horizon`` (:mod:`uavisac.design.receding_plane`); the paper's SCA is a 1-D method
of the line and is not defined here.

The closed-form policies hold the altitude (H̆ = H_{n−1}) when climbing is allowed, unless
the feasible set is empty at H_{n−1}: then they take the altitude nearest to H_{n−1} (i.e.
the highest lower one) at which it is not, and if there is none, the empty-set fallback.

All functions are kernels (``uavisac._jit.jitable``); the module imports no numba beyond
that.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.plane import (
    plane_fisher_information,
    plane_pcrb_blocks,
    plane_pcrb_from_information,
    plane_prior_blocks,
    plane_schur_terms,
)
from uavisac.model.communication import qos_radius_from_gain
from uavisac.sym4 import Sym4, sym4_matvec

#: Directions of the star grid of :func:`solve_p1_plane` (per ring).
DEFAULT_N_DIR = 8
#: Rings of the star grid (fractions 1/n, 2/n, …, 1 of the distance to the boundary).
DEFAULT_N_RING = 2
#: Evaluation limit of the Newton refinement per start (:func:`plane_fast_jet` calls; with the
#: earlier finite-difference derivatives a narrow valley radial from ρ = 0, when the speed
#: disc holds the origin, took 60 in the random cases of the tests).
DEFAULT_MAX_ITER = 100
#: Step tolerance of the Newton refinement (in m). A Newton step this short is the last one,
#: taken without a further evaluation (quadratic convergence: the error left is ~1e-8 m).
DEFAULT_TOL_M = 1e-4
#: Altitudes of the outer grid over H̆ when climbing (end points included; H_{n−1} is added):
#: 3 and 5 both gave 100 % within 0.1 % on 1000 random climbing cases, 7.5 vs 10.3 µs.
DEFAULT_N_ALT = 3


class PlaneDesign(NamedTuple):
    """Designed state of one slot in the plane.

    Attributes
    ----------
    x_m, y_m : float
        Predicted relative position r̆ = (x̆, y̆), m.
    altitude_m : float
        Altitude H̆ of the slot, m.
    iterations : int
        Derivative evaluations of the refinement (0 for closed-form policies / empty sets).
    qos_ok : bool
        False when the QoS region was out of reach (the empty-set fallback).
    """

    x_m: float
    y_m: float
    altitude_m: float
    iterations: int
    qos_ok: bool


class PlaneP1Solution(NamedTuple):
    """Result of :func:`solve_p1_plane`: :class:`PlaneDesign` plus the objective value."""

    x_m: float
    y_m: float
    altitude_m: float
    iterations: int
    qos_ok: bool
    value: float


# ------------------------------------------------------------------------------ objective
@jitable
def plane_p1_value(x, y, h, xhat, yhat, h_prev, prior_info, alpha, k):
    """Objective f(r̆, H̆) of (P1) in the plane (module docstring), a mix of m² and m²/s²:
    the reference form (J by :func:`uavisac.bounds.plane.plane_fisher_information`, M̆ by
    the 4 × 4 Cholesky factorisation of
    :func:`uavisac.bounds.plane.plane_pcrb_from_information`).

    Parameters
    ----------
    x, y : float
        Designed relative position r̆, m.
    h : float
        Designed altitude H̆, m.
    xhat, yhat : float
        Previous position estimate r̂_{n−1}, m (v̆ = (r̆ − r̂_{n−1})/ΔT).
    h_prev : float
        Previous altitude H_{n−1}, m (v̆_z = (H̆ − H_{n−1})/ΔT).
    prior_info : Sym4
        Prior information M_p⁻¹ (positive definite).
    alpha : float
        Weight α in [0, 1].
    k : ModelConstants
    """
    idt = 1.0 / k.slot_s
    pos, vel = plane_pcrb_from_information(
        prior_info, plane_fisher_information(x, y, (x - xhat) * idt, (y - yhat) * idt, h,
                                             (h - h_prev) * idt, k))
    return alpha * pos + (1.0 - alpha) * vel


@jitable
def plane_value_consts(h, xhat, yhat, h_prev, prior_info, alpha, k):
    """Slot constants of :func:`plane_fast_value` and :func:`plane_fast_jet` at altitude h
    (hoisted out of the grid and the refinement): the prior blocks
    (:func:`uavisac.bounds.plane.plane_prior_blocks`), H v̆_z, r̂_{n−1}, 1/ΔT and α."""
    idt = 1.0 / k.slot_s
    return (plane_prior_blocks(h, prior_info, k), h * (h - h_prev) * idt, xhat, yhat, idt,
            alpha)


@jitable(inline="always")
def plane_fast_value(x, y, c):
    """f(r̆) of (P1) in the plane with the slot constants ``c`` of :func:`plane_value_consts`:
    α PCRB_r + (1 − α) PCRB_v by the block algebra of
    :func:`uavisac.bounds.plane.plane_pcrb_blocks` at v̆ = (r̆ − r̂_{n−1})/ΔT (equal to the
    reference :func:`plane_p1_value` to rounding; tested)."""
    b, hvz, xh, yh, idt, alpha = c
    pos, vel = plane_pcrb_blocks(x, y, (x - xh) * idt, (y - yh) * idt, hvz, b)
    return alpha * pos + (1.0 - alpha) * vel


@jitable
def plane_fast_values(xs, ys, out, lo, n, c):
    """out[i] = :func:`plane_fast_value` (xs[i], ys[i], c) for i in [lo, lo + n): one loop
    over the points, which LLVM vectorises (SIMD across points; callers pad n to a multiple
    of :data:`BATCH`, a batch of 7 points costs about twice a batch of 8)."""
    for i in range(lo, lo + n):
        out[i] = plane_fast_value(xs[i], ys[i], c)


class PlaneObjectiveJet(NamedTuple):
    """Value, gradient and Hessian of f(r̆) of (P1) in the plane at fixed altitude
    (:func:`plane_fast_jet`); f in the units of :func:`plane_p1_value`, derivatives per m and
    m².

    Attributes
    ----------
    value : float
    grad_x, grad_y : float
    hess_xx, hess_xy, hess_yy : float
    """

    value: float
    grad_x: float
    grad_y: float
    hess_xx: float
    hess_xy: float
    hess_yy: float


#: Below ρ² = NADIR_REL · H² the position block of J is taken as locally constant by
#: :func:`plane_fast_jet` (its derivatives grow as 1/ρ and 1/ρ²; f itself jumps at ρ = 0,
#: where the azimuth carries no information).
NADIR_REL = 1e-20


class _ScalarJets(NamedTuple):
    """The functions of s = ρ² in J and their s-derivatives (:func:`_scalar_jets`)."""

    p: float
    at: float
    at1: float
    at2: float
    psi: float
    psi1: float
    psi2: float
    beta: float
    beta1: float
    beta2: float


@jitable
def _scalar_jets(s, h2, k1, k2, k3, k4):
    """Functions of s = ρ² in J (p = 1/(s + H²)): the isotropic azimuth weight
    a_t = K4 p³, the radial excess ψ = (a_u − a_t)/s = (K1 p⁵ − K4 p³)/s + K2 p³ and the
    Doppler weight β = K3 p³, each with its first and second derivative in s (module
    docstring of :func:`plane_fast_value` for a_u, a_t, β). ψ and its derivatives are 0 when
    s <= NADIR_REL · H² (the caller then uses the nadir form A = a_u e₁e₁ᵀ)."""
    p = 1.0 / (s + h2)
    p2 = p * p
    p3 = p2 * p
    p4 = p3 * p
    p5 = p4 * p
    psi = 0.0
    psi1 = 0.0
    psi2 = 0.0
    if s > NADIR_REL * h2:
        p6 = p5 * p
        chi = k1 * p5 - k4 * p3
        chi1 = -5.0 * k1 * p6 + 3.0 * k4 * p4
        chi2 = 30.0 * k1 * p6 * p - 12.0 * k4 * p5
        i_s = 1.0 / s
        psi = chi * i_s + k2 * p3
        psi1 = (chi1 - chi * i_s) * i_s - 3.0 * k2 * p4
        psi2 = (chi2 - 2.0 * (chi1 - chi * i_s) * i_s) * i_s + 12.0 * k2 * p5
    return _ScalarJets(p, k4 * p3, -3.0 * k4 * p4, 12.0 * k4 * p5, psi, psi1, psi2,
                       k3 * p3, -3.0 * k3 * p4, 12.0 * k3 * p5)


@jitable(inline="always")
def _dot4(u, w):
    """u·w for 4-tuples."""
    return u[0] * w[0] + u[1] * w[1] + u[2] * w[2] + u[3] * w[3]


@jitable(inline="always")
def _bil2(u0, u1, e00, e01, e11, w0, w1):
    """uᵀ E w for the symmetric 2 × 2 E = [[e00, e01], [e01, e11]]."""
    return u0 * (e00 * w0 + e01 * w1) + u1 * (e01 * w0 + e11 * w1)


@jitable(inline="always")
def _tr2(m00, m01, m11, e00, e01, e11, n00, n01, n11, g00, g01, g11):
    """tr(M E N G) for symmetric 2 × 2 matrices given by their upper triangles."""
    a00 = m00 * e00 + m01 * e01
    a01 = m00 * e01 + m01 * e11
    a10 = m01 * e00 + m11 * e01
    a11 = m01 * e01 + m11 * e11
    b00 = n00 * g00 + n01 * g01
    b01 = n00 * g01 + n01 * g11
    b10 = n01 * g00 + n11 * g01
    b11 = n01 * g01 + n11 * g11
    return a00 * b00 + a01 * b10 + a10 * b01 + a11 * b11


@jitable
def plane_fast_jet(x, y, c):
    """f(r̆), ∇f and ∇²f of (P1) in the plane (fixed altitude) at r̆ = (x, y), exactly (to
    rounding), with the slot constants ``c`` of :func:`plane_value_consts`.

    With M̆ = (M_p⁻¹ + J)⁻¹, W = diag(α, α, 1 − α, 1 − α), N = M̆ W M̆ and J_a, J_ab the
    derivatives of J(r̆, v̆(r̆)) along the design map (v̆ = (r̆ − r̂)/ΔT, so ∂v̆/∂r̆ = I/ΔT):

        f = tr(W M̆),   f_a = −tr(N J_a),   f_ab = 2 tr(M̆ J_a N J_b) − tr(N J_ab).

    J = [[A, 0], [0, 0]] + β q qᵀ with A = a_t I + ψ r rᵀ (elevation, azimuth, delay;
    :func:`_scalar_jets`) and the Doppler vector q = (n, r), n = v̆ − m r, m = g p,
    g = r·v̆ + H v̆_z (the form of :func:`uavisac.bounds.plane.plane_pcrb_blocks`: the weights of
    :func:`uavisac.model.plane.plane_information_weights` times the outer products of the
    Jacobian rows of :func:`uavisac.model.plane.plane_jacobian_terms`); its derivatives by
    the product rule: J_a = [[A_a, 0], [0, 0]] + q γ_aᵀ + γ_a qᵀ with γ_a = β q_a + β_a q/2,
    J_ab = [[A_ab, 0], [0, 0]] + β_ab q qᵀ + β_a (q_b qᵀ + q q_bᵀ) + β_b (q_a qᵀ + q q_aᵀ)
    + β (q_ab qᵀ + q q_abᵀ + q_a q_bᵀ + q_b q_aᵀ), q_a = (n_a, e_a), q_ab = (n_ab, 0); the
    traces are taken term by term (2 × 2 blocks and rank-one pieces; no 4 × 4 products).
    M̆ by the 2 × 2 block algebra of :func:`uavisac.bounds.plane.plane_pcrb_blocks`. At the nadir
    (ρ² <= :data:`NADIR_REL` H²) A is taken as constant.

    Returns
    -------
    PlaneObjectiveJet
    """
    bl, hvz, xh, yh, idt, alpha = c
    h2, k1, k2, k3, k4, s00, s01, s11 = bl.h2, bl.k1, bl.k2, bl.k3, bl.k4, bl.s00, bl.s01, bl.s11
    s = x * x + y * y
    p, at, at1, at2, psi, psi1, psi2, beta, beta1, beta2 = _scalar_jets(s, h2, k1, k2, k3, k4)
    # position block A and the Doppler vector q = (n, r)
    if not s > NADIR_REL * h2:  # nadir form (plane_fast_value's convention)
        a00 = k1 * p * p * p * p * p
        a01 = 0.0
        a11 = 0.0
        at1 = 0.0
        at2 = 0.0
    else:
        a00 = at + psi * x * x
        a01 = psi * x * y
        a11 = at + psi * y * y
    vx = (x - xh) * idt
    vy = (y - yh) * idt
    g = x * vx + y * vy + hvz
    m = g * p
    nx = vx - m * x
    ny = vy - m * y
    # M̆ by 2 × 2 blocks (the bounds' plane_schur_terms): V⁻¹ = S − β' s sᵀ, T = T0 + β' e sᵀ,
    # Z = Z0 + A + β' e eᵀ, M̆_pp = Z⁻¹, M̆_pv = −Z⁻¹ T, M̆_vv = V⁻¹ − Tᵀ M̆_pv
    sx, sy, bp, w00, w01, w11, u00, u01, u10, u11 = plane_schur_terms(x, y, nx, ny, a00, a01,
                                                                       a11, beta, bl)
    idet = 1.0 / (w00 * w11 - w01 * w01)
    m00 = w11 * idet
    m01 = -w01 * idet
    m11 = w00 * idet
    m02 = -(m00 * u00 + m01 * u10)
    m03 = -(m00 * u01 + m01 * u11)
    m12 = -(m01 * u00 + m11 * u10)
    m13 = -(m01 * u01 + m11 * u11)
    m22 = s00 - bp * sx * sx - (u00 * m02 + u10 * m12)
    m23 = s01 - bp * sx * sy - (u00 * m03 + u10 * m13)
    m33 = s11 - bp * sy * sy - (u01 * m03 + u11 * m13)
    mm = Sym4(m00, m01, m02, m03, m11, m12, m13, m22, m23, m33)
    bv = 1.0 - alpha
    f = alpha * (m00 + m11) + bv * (m22 + m33)
    # N = M̆ W M̆
    nn = Sym4(alpha * (m00 * m00 + m01 * m01) + bv * (m02 * m02 + m03 * m03),
              alpha * (m00 * m01 + m01 * m11) + bv * (m02 * m12 + m03 * m13),
              alpha * (m00 * m02 + m01 * m12) + bv * (m02 * m22 + m03 * m23),
              alpha * (m00 * m03 + m01 * m13) + bv * (m02 * m23 + m03 * m33),
              alpha * (m01 * m01 + m11 * m11) + bv * (m12 * m12 + m13 * m13),
              alpha * (m01 * m02 + m11 * m12) + bv * (m12 * m22 + m13 * m23),
              alpha * (m01 * m03 + m11 * m13) + bv * (m12 * m23 + m13 * m33),
              alpha * (m02 * m02 + m12 * m12) + bv * (m22 * m22 + m23 * m23),
              alpha * (m02 * m03 + m12 * m13) + bv * (m22 * m23 + m23 * m33),
              alpha * (m03 * m03 + m13 * m13) + bv * (m23 * m23 + m33 * m33))
    # first derivatives: g_a = v_a + r_a/ΔT, p_a = −2 r_a p², m_a = g_a p + g p_a,
    # n_a = e_a/ΔT − m_a r − m e_a; β_a = 2 r_a β', A_a = 2 r_a (a_t' I + ψ' r rᵀ)
    # + ψ (e_a rᵀ + r e_aᵀ) (primes: d/ds)
    pp = p * p
    gx = vx + x * idt
    gy = vy + y * idt
    mx = gx * p - 2.0 * x * pp * g
    my = gy * p - 2.0 * y * pp * g
    q = (nx, ny, x, y)
    qx = (idt - mx * x - m, -mx * y, 1.0, 0.0)
    qy = (-my * x, idt - my * y - m, 0.0, 1.0)
    bx = 2.0 * x * beta1
    by = 2.0 * y * beta1
    ax00 = 2.0 * x * (at1 + psi1 * x * x) + 2.0 * psi * x
    ax01 = 2.0 * x * psi1 * x * y + psi * y
    ax11 = 2.0 * x * (at1 + psi1 * y * y)
    ay00 = 2.0 * y * (at1 + psi1 * x * x)
    ay01 = 2.0 * y * psi1 * x * y + psi * x
    ay11 = 2.0 * y * (at1 + psi1 * y * y) + 2.0 * psi * y
    nq = sym4_matvec(nn, q[0], q[1], q[2], q[3])
    nqx = sym4_matvec(nn, qx[0], qx[1], qx[2], qx[3])
    nqy = sym4_matvec(nn, qy[0], qy[1], qy[2], qy[3])
    mq = sym4_matvec(mm, q[0], q[1], q[2], q[3])
    mqx = sym4_matvec(mm, qx[0], qx[1], qx[2], qx[3])
    mqy = sym4_matvec(mm, qy[0], qy[1], qy[2], qy[3])
    qnq = _dot4(q, nq)
    qxnq = _dot4(qx, nq)
    qynq = _dot4(qy, nq)
    qxnqx = _dot4(qx, nqx)
    qxnqy = _dot4(qx, nqy)
    qynqy = _dot4(qy, nqy)
    n00 = nn.m00
    n01 = nn.m01
    n11 = nn.m11
    # γ_a = β q_a + β_a q / 2 and its products with M̆ and N
    hx = 0.5 * bx
    hy = 0.5 * by
    mgx = (beta * mqx[0] + hx * mq[0], beta * mqx[1] + hx * mq[1],
           beta * mqx[2] + hx * mq[2], beta * mqx[3] + hx * mq[3])
    mgy = (beta * mqy[0] + hy * mq[0], beta * mqy[1] + hy * mq[1],
           beta * mqy[2] + hy * mq[2], beta * mqy[3] + hy * mq[3])
    ngx = (beta * nqx[0] + hx * nq[0], beta * nqx[1] + hx * nq[1],
           beta * nqx[2] + hx * nq[2], beta * nqx[3] + hx * nq[3])
    ngy = (beta * nqy[0] + hy * nq[0], beta * nqy[1] + hy * nq[1],
           beta * nqy[2] + hy * nq[2], beta * nqy[3] + hy * nq[3])
    gxnq = beta * qxnq + hx * qnq
    gynq = beta * qynq + hy * qnq
    fx = -(n00 * ax00 + 2.0 * n01 * ax01 + n11 * ax11 + 2.0 * gxnq)
    fy = -(n00 * ay00 + 2.0 * n01 * ay01 + n11 * ay11 + 2.0 * gynq)
    # tr(M̆ J_a N J_b), J_a = E_a + q γ_aᵀ + γ_a qᵀ (E_a = A_a in the position block):
    # tr(M̆ E_a N E_b) + γ_bᵀM̆ E_a N q + qᵀM̆ E_a N γ_b + γ_aᵀN E_b M̆ q + qᵀN E_b M̆ γ_a
    # + (γ_aᵀN q)(γ_bᵀM̆ q) + (γ_aᵀN γ_b)(qᵀM̆ q) + (qᵀN q)(γ_bᵀM̆ γ_a) + (qᵀN γ_b)(qᵀM̆ γ_a)
    qmq = _dot4(q, mq)
    gxmq = _dot4(q, mgx)
    gymq = _dot4(q, mgy)
    gxmgx = _dot4(qx, mgx) * beta + hx * gxmq
    gxmgy = _dot4(qx, mgy) * beta + hx * gymq
    gymgy = _dot4(qy, mgy) * beta + hy * gymq
    gxngx = _dot4(qx, ngx) * beta + hx * gxnq
    gxngy = _dot4(qx, ngy) * beta + hx * gynq
    gyngy = _dot4(qy, ngy) * beta + hy * gynq
    txx = (_tr2(m00, m01, m11, ax00, ax01, ax11, n00, n01, n11, ax00, ax01, ax11)
           + 2.0 * (_bil2(mgx[0], mgx[1], ax00, ax01, ax11, nq[0], nq[1])
                    + _bil2(mq[0], mq[1], ax00, ax01, ax11, ngx[0], ngx[1]))
           + 2.0 * gxnq * gxmq + gxngx * qmq + qnq * gxmgx)
    txy = (_tr2(m00, m01, m11, ax00, ax01, ax11, n00, n01, n11, ay00, ay01, ay11)
           + _bil2(mgy[0], mgy[1], ax00, ax01, ax11, nq[0], nq[1])
           + _bil2(mq[0], mq[1], ax00, ax01, ax11, ngy[0], ngy[1])
           + _bil2(ngx[0], ngx[1], ay00, ay01, ay11, mq[0], mq[1])
           + _bil2(nq[0], nq[1], ay00, ay01, ay11, mgx[0], mgx[1])
           + gxnq * gymq + gxngy * qmq + qnq * gxmgy + gynq * gxmq)
    tyy = (_tr2(m00, m01, m11, ay00, ay01, ay11, n00, n01, n11, ay00, ay01, ay11)
           + 2.0 * (_bil2(mgy[0], mgy[1], ay00, ay01, ay11, nq[0], nq[1])
                    + _bil2(mq[0], mq[1], ay00, ay01, ay11, ngy[0], ngy[1]))
           + 2.0 * gynq * gymq + gyngy * qmq + qnq * gymgy)
    # second derivatives: g_ab = 2 δ_ab/ΔT, p_ab = −2 δ_ab p² + 8 r_a r_b p³,
    # m_ab = g_ab p + g_a p_b + g_b p_a + g p_ab, n_ab = −m_ab r − m_a e_b − m_b e_a,
    # β_ab = 4 r_a r_b β'' + 2 δ_ab β'
    ppp = pp * p
    pxp = -2.0 * x * pp
    pyp = -2.0 * y * pp
    mxx = 2.0 * idt * p + 2.0 * gx * pxp + g * (-2.0 * pp + 8.0 * x * x * ppp)
    mxy = gx * pyp + gy * pxp + g * 8.0 * x * y * ppp
    myy = 2.0 * idt * p + 2.0 * gy * pyp + g * (-2.0 * pp + 8.0 * y * y * ppp)
    qxxnq = (-mxx * x - 2.0 * mx) * nq[0] + (-mxx * y) * nq[1]
    qxynq = (-mxy * x - my) * nq[0] + (-mxy * y - mx) * nq[1]
    qyynq = (-myy * x) * nq[0] + (-myy * y - 2.0 * my) * nq[1]
    bxx = 4.0 * x * x * beta2 + 2.0 * beta1
    bxy = 4.0 * x * y * beta2
    byy = 4.0 * y * y * beta2 + 2.0 * beta1
    # A_ab = (4 r_a r_b a_t'' + 2 δ_ab a_t') I + (4 r_a r_b ψ'' + 2 δ_ab ψ') r rᵀ
    #        + 2 r_a ψ' (e_b rᵀ + r e_bᵀ) + 2 r_b ψ' (e_a rᵀ + r e_aᵀ) + ψ (e_a e_bᵀ + e_b e_aᵀ)
    cxx = 4.0 * x * x * psi2 + 2.0 * psi1
    cxy = 4.0 * x * y * psi2
    cyy = 4.0 * y * y * psi2 + 2.0 * psi1
    ixx = 4.0 * x * x * at2 + 2.0 * at1
    ixy = 4.0 * x * y * at2
    iyy = 4.0 * y * y * at2 + 2.0 * at1
    axx00 = ixx + cxx * x * x + 8.0 * x * psi1 * x + 2.0 * psi
    axx01 = cxx * x * y + 4.0 * x * psi1 * y
    axx11 = ixx + cxx * y * y
    axy00 = ixy + cxy * x * x + 4.0 * y * psi1 * x
    axy01 = cxy * x * y + 2.0 * x * psi1 * x + 2.0 * y * psi1 * y + psi
    axy11 = ixy + cxy * y * y + 4.0 * x * psi1 * y
    ayy00 = iyy + cyy * x * x
    ayy01 = cyy * x * y + 4.0 * y * psi1 * x
    ayy11 = iyy + cyy * y * y + 8.0 * y * psi1 * y + 2.0 * psi
    nxxt = (n00 * axx00 + 2.0 * n01 * axx01 + n11 * axx11 + bxx * qnq + 4.0 * bx * qxnq
            + 2.0 * beta * (qxxnq + qxnqx))
    nxyt = (n00 * axy00 + 2.0 * n01 * axy01 + n11 * axy11 + bxy * qnq
            + 2.0 * (bx * qynq + by * qxnq) + 2.0 * beta * (qxynq + qxnqy))
    nyyt = (n00 * ayy00 + 2.0 * n01 * ayy01 + n11 * ayy11 + byy * qnq + 4.0 * by * qynq
            + 2.0 * beta * (qyynq + qynqy))
    return PlaneObjectiveJet(f, fx, fy, 2.0 * txx - nxxt, 2.0 * txy - nxyt, 2.0 * tyy - nyyt)


#: Batch granularity of :func:`plane_fast_values` calls in the solver (SIMD width × unroll
#: of the compiled loop on AVX2/AVX-512 machines).
BATCH = 8


@jitable
def _pad_batch(xs, ys, n):
    """Round the batch size n up to a multiple of :data:`BATCH`, filling the new slots with
    copies of point n − 1. Returns the padded size."""
    m = ((n + BATCH - 1) // BATCH) * BATCH
    for i in range(n, m):
        xs[i] = xs[n - 1]
        ys[i] = ys[n - 1]
    return m


# ---------------------------------------------------------------------------- feasible set
@jitable
def plane_qos_radius(h, k):
    """QoS radius x_c(H) at altitude h, m: +inf when unconstrained (qos_gain = 0), NaN when
    the rate threshold cannot be met at that altitude (the QoS disc is empty)."""
    return qos_radius_from_gain(k.snr_const_m2, k.qos_gain, h)


@jitable
def altitude_range(h_prev, k):
    """Reachable altitudes [lo, hi] of one slot, m: [max(H_min, H_{n−1} − v_z,max ΔT),
    min(H_max, H_{n−1} + v_z,max ΔT)] when climbing is allowed, else [H_{n−1}, H_{n−1}]."""
    if not k.max_climb_mps > 0.0:
        return h_prev, h_prev
    dz = k.max_climb_mps * k.slot_s
    lo = h_prev - dz
    if lo < k.min_altitude_m:
        lo = k.min_altitude_m
    hi = h_prev + dz
    if hi > k.max_altitude_m:
        hi = k.max_altitude_m
    if hi < lo:  # H_{n−1} outside the limits: the nearest limit
        if h_prev < k.min_altitude_m:
            return k.min_altitude_m, k.min_altitude_m
        return k.max_altitude_m, k.max_altitude_m
    return lo, hi


@jitable
def feasible_altitudes(eta_x, eta_y, h_prev, k):
    """Altitudes of the slot at which the feasible set is not empty.

    The set at altitude H is non-empty iff x_c(H) >= |η| − v_max ΔT, i.e. H² <=
    snr_const_m2/qos_gain − max(|η| − v_max ΔT, 0)²: an interval [lo, top] of the reachable
    altitudes (:func:`altitude_range`).

    Returns
    -------
    lo, hi : float
        Feasible altitudes, m (hi = the lowest reachable altitude when there are none).
    feasible : bool
        Whether any reachable altitude has a non-empty feasible set.
    """
    lo, hi = altitude_range(h_prev, k)
    if not k.qos_gain > 0.0:
        return lo, hi, True
    gap = np.sqrt(eta_x * eta_x + eta_y * eta_y) - k.max_speed_mps * k.slot_s
    if gap < 0.0:
        gap = 0.0
    top2 = k.snr_const_m2 / k.qos_gain - gap * gap
    if top2 < lo * lo:
        # also the lowest altitude misses: compare through x_c itself (as the kernels do)
        if not plane_qos_radius(lo, k) >= gap:
            return lo, lo, False
        return lo, lo, True
    top = np.sqrt(top2)
    if top < hi:
        hi = top
        # rounding: keep hi where x_c(hi) >= gap as computed by plane_qos_radius
        if not plane_qos_radius(hi, k) >= gap:
            hi = hi * (1.0 - 1e-15)
        if hi < lo:
            hi = lo
    return lo, hi, True


@jitable
def _disc_project(px, py, cx, cy, r):
    """Nearest point of the disc |q − c| <= r to p."""
    dx = px - cx
    dy = py - cy
    d2 = dx * dx + dy * dy
    if d2 <= r * r:
        return px, py
    s = r / np.sqrt(d2)
    return cx + dx * s, cy + dy * s


@jitable
def project_feasible(px, py, eta_x, eta_y, w, rq):
    """Nearest point to p of the intersection of the speed disc |q − η| <= w and the QoS disc
    |q| <= rq (rq = inf: no QoS constraint). The intersection must not be empty.

    If p is in both discs it is returned; else if its projection onto one disc lies in the
    other, that projection is the answer; else the answer is the corner (intersection point
    of the two circles) nearest to p (both constraints active, KKT).
    """
    in1 = (px - eta_x) ** 2 + (py - eta_y) ** 2 <= w * w
    in2 = px * px + py * py <= rq * rq
    if in1 and in2:
        return px, py
    if not in1:
        qx, qy = _disc_project(px, py, eta_x, eta_y, w)
        if qx * qx + qy * qy <= rq * rq:
            return qx, qy
    if not in2:
        qx, qy = _disc_project(px, py, 0.0, 0.0, rq)
        if (qx - eta_x) ** 2 + (qy - eta_y) ** 2 <= w * w:
            return qx, qy
    # corners of the lens: along e = η/|η| at distance a, ± half chord b
    e2 = eta_x * eta_x + eta_y * eta_y
    en = np.sqrt(e2)
    ex = eta_x / en
    ey = eta_y / en
    a = (e2 + rq * rq - w * w) / (2.0 * en)
    b2 = rq * rq - a * a
    b = np.sqrt(b2) if b2 > 0.0 else 0.0
    # nearer corner: the side of p across the axis
    side = ex * py - ey * px
    if side < 0.0:
        b = -b
    return a * ex - b * ey, a * ey + b * ex


@jitable
def empty_set_fallback(eta_x, eta_y, k):
    """Point of the speed disc nearest to the QoS region: full speed towards ρ = 0."""
    e = np.sqrt(eta_x * eta_x + eta_y * eta_y)
    w = k.max_speed_mps * k.slot_s
    if not e > w:
        return 0.0, 0.0
    s = 1.0 - w / e
    return eta_x * s, eta_y * s


@jitable
def _bearing(ax, ay, bx, by):
    """Unit vector along a, else along b, else (1, 0)."""
    n = np.sqrt(ax * ax + ay * ay)
    if n > 0.0:
        return ax / n, ay / n
    n = np.sqrt(bx * bx + by * by)
    if n > 0.0:
        return bx / n, by / n
    return 1.0, 0.0


@jitable(inline="always")
def _exit_distance(cx, cy, dx, dy, qx, qy, r):
    """Distance t >= 0 at which the ray c + t d (|d| = 1, c inside) leaves |p − q| <= r."""
    ox = cx - qx
    oy = cy - qy
    b = dx * ox + dy * oy
    cc = ox * ox + oy * oy - r * r
    # branch-free (it is inlined into a vectorised loop)
    return max(-b + np.sqrt(max(b * b - cc, 0.0)), 0.0)


# -------------------------------------------------------------------------------- solver
#: Final Newton steps (below the step tolerance) shorter than this (in m) are not taken. The
#: rounding of ∇f on a constraint circle (a small tangential part of a large gradient) puts
#: the constrained minimum only to ~1e-9 m; a converged design then solves to itself.
POLISH_MIN_M = 1e-9
#: A Newton step whose model decrease is below this fraction of f is accepted if f rises by
#: no more than this fraction (f's own rounding decides the descent test there; the step is
#: already in the quadratic-convergence region).
NEWTON_NOISE_REL = 1e-13


@jitable
def _arc_step(x, y, qx, qy, r, gx, gy, hxx, hxy, hyy, radius):
    """Newton step along the circle |p − q| = r through (x, y) for the gradient g and Hessian
    of f. The circle is parametrised as p(t) = q + r (n + t τ)/√(1 + t²) (n the outward
    normal at (x, y), τ the tangent; t = tan of the angle turned), which has the derivatives
    of the angle parametrisation at t = 0, p' = r τ, p'' = −r n, so f_t = r g·τ and
    f_tt = r² τᵀ H τ − r g·n: the Newton step in t is that in the angle, and a square root
    replaces a sine and cosine. Limited to |t| <= ``radius``/r (the arc is at most
    ``radius`` long); steepest descent along the arc when f_tt <= 0. Returns (x', y',
    predicted decrease, whether the step is the untruncated Newton step)."""
    nx = (x - qx) / r
    ny = (y - qy) / r
    tx = -ny
    ty = nx
    d1 = r * (gx * tx + gy * ty)
    d2 = r * r * (tx * (hxx * tx + hxy * ty) + ty * (hxy * tx + hyy * ty)) - r * (gx * nx + gy * ny)
    lim = radius / r
    newton = d2 > 0.0
    if newton:
        th = -d1 / d2
        pred = 0.5 * d1 * d1 / d2
    else:
        th = -lim if d1 > 0.0 else lim
        pred = np.inf
    if th > lim:
        th = lim
        newton = False
    elif th < -lim:
        th = -lim
        newton = False
    c = 1.0 / np.sqrt(1.0 + th * th)
    return qx + r * (nx + tx * th) * c, qy + r * (ny + ty * th) * c, pred, newton


#: A point is on a constraint circle when its squared distance to the centre is within this
#: relative margin of the radius squared.
ON_BOUNDARY_REL = 1e-9


@jitable
def _refine(x, y, j, radius, c, eta_x, eta_y, w, rq, tol, max_iter, cut_f=np.inf,
            cut_x=0.0, cut_y=0.0, cut_r=-1.0):
    """:func:`refine_with` on the plane's objective (:func:`plane_fast_jet`)."""
    return refine_with(plane_fast_jet, x, y, j, radius, c, eta_x, eta_y, w, rq, tol,
                       max_iter, cut_f, cut_x, cut_y, cut_r)


@jitable
def refine_with(jet, x, y, j, radius, c, eta_x, eta_y, w, rq, tol, max_iter, cut_f, cut_x,
                cut_y, cut_r):
    """Safeguarded projected Newton from (x, y) (``j``: its jet) with trust radius
    ``radius``, on the exact derivatives of ``jet`` (a kernel ``jet(x, y, c)`` returning a
    :class:`PlaneObjectiveJet`: :func:`plane_fast_jet` for the plane; the objects geometry
    passes its sums over the objects, :mod:`uavisac.design.objects`).

    Interior (or the descent direction −∇f points inwards): the Newton step when the
    Hessian is positive definite, else steepest descent, limited to the trust radius and
    projected onto the feasible set. On a constraint circle with −∇f pointing outwards: the
    Newton step along that circle (:func:`_arc_step`), projected onto the other disc; at a
    corner with −∇f outside both discs' tangent directions the point is a KKT point and the
    search stops. A trial is accepted if f decreases, or if it is an untruncated Newton step
    whose predicted decrease is below :data:`NEWTON_NOISE_REL` · f and f rises by at most that
    fraction (where f's rounding decides); else the radius is halved. The search stops when
    a step is below ``tol`` (an
    untruncated Newton step that short, unchanged by the projection, is taken without a
    further evaluation, unless it is below :data:`POLISH_MIN_M`: quadratic convergence
    leaves an error ~ tol² there), when the radius falls below ``tol`` or after
    ``max_iter`` evaluations. A second start is abandoned early (the ``cut_*`` arguments):
    when the minimum f − pred of the local quadratic model (positive definite, along the
    circle on a constraint; also when the step to it is truncated by the trust radius or the
    projection) is at least ``cut_f``, or an untruncated Newton step's target lies within
    ``cut_r`` of (cut_x, cut_y) (the basin of the first start's result). On the 2970
    closed-loop states of the module docstring the truncated-step cut spares 0.38 of the
    second start's 2.1 jets; on 120 000 random prior states (six settings of
    ``benchmarks/design_gaps_plane.py``) no design changed by more than 1e-9. Returns
    (x, y, f, iterations): iterations counts the evaluations, the one at the start included.
    """
    f = j.value
    gx, gy, hxx, hxy, hyy = j.grad_x, j.grad_y, j.hess_xx, j.hess_xy, j.hess_yy
    it = 1
    w2 = w * w
    rq2 = rq * rq
    while radius > tol and it < max_iter:
        d1x = x - eta_x
        d1y = y - eta_y
        out1 = d1x * d1x + d1y * d1y >= w2 * (1.0 - ON_BOUNDARY_REL) and d1x * gx + d1y * gy < 0.0
        out2 = x * x + y * y >= rq2 * (1.0 - ON_BOUNDARY_REL) and x * gx + y * gy < 0.0
        if out1 and out2:
            # corner: move along the circle whose descent direction stays in the other disc
            t1 = -d1y * gx + d1x * gy  # g·τ1 (unnormalised); descent along −sign(t1) τ1
            m1x = d1y * t1
            m1y = -d1x * t1
            if m1x * x + m1y * y < 0.0:
                out2 = False
            else:
                t2 = -y * gx + x * gy
                m2x = y * t2
                m2y = -x * t2
                if m2x * d1x + m2y * d1y < 0.0:
                    out1 = False
                else:
                    break
        if out1:
            tx, ty, pred, newton = _arc_step(x, y, eta_x, eta_y, w, gx, gy, hxx, hxy, hyy,
                                             radius)
        elif out2:
            tx, ty, pred, newton = _arc_step(x, y, 0.0, 0.0, rq, gx, gy, hxx, hxy, hyy, radius)
        else:
            det = hxx * hyy - hxy * hxy
            newton = hxx > 0.0 and det > 0.0
            if newton:
                sx = -(hyy * gx - hxy * gy) / det
                sy = -(hxx * gy - hxy * gx) / det
                pred = -0.5 * (gx * sx + gy * sy)
            else:
                gn = np.sqrt(gx * gx + gy * gy)
                if not gn > 0.0:
                    break
                sx = -gx / gn * radius
                sy = -gy / gn * radius
                pred = np.inf
            sn = np.sqrt(sx * sx + sy * sy)
            if sn > radius:
                sx *= radius / sn
                sy *= radius / sn
                newton = False
            tx = x + sx
            ty = y + sy
        px, py = project_feasible(tx, ty, eta_x, eta_y, w, rq)
        if (px - tx) ** 2 + (py - ty) ** 2 > (1e-3 * POLISH_MIN_M) ** 2:
            newton = False  # the projection changed the step (beyond rounding)
        tx = px
        ty = py
        if ((pred < np.inf and f - pred >= cut_f)
                or (newton and (tx - cut_x) ** 2 + (ty - cut_y) ** 2 <= cut_r * cut_r)):
            break
        dx = tx - x
        dy = ty - y
        dn = np.sqrt(dx * dx + dy * dy)
        if dn <= tol:
            if newton and dn > POLISH_MIN_M:
                x = tx
                y = ty
            break
        j = jet(tx, ty, c)
        it += 1
        if j.value < f or (newton and pred <= NEWTON_NOISE_REL * f
                           and j.value <= f * (1.0 + NEWTON_NOISE_REL)):
            x = tx
            y = ty
            f = j.value
            gx, gy, hxx, hxy, hyy = j.grad_x, j.grad_y, j.hess_xx, j.hess_xy, j.hess_yy
            if dn > 0.5 * radius:
                radius = 2.0 * radius
        else:
            radius = 0.5 * dn
    return x, y, f, it


#: The second start is considered only if its grid value is below (1 + SECOND_MARGIN) times
#: the refined best.
SECOND_MARGIN = 0.5
#: ... and its refinement stops once the minimum of its local quadratic model is at least
#: (1 + SECOND_CONTINUE) times the refined best (:func:`_refine`'s ``cut_f``) ...
SECOND_CONTINUE = 0.01


#: ... or once it or a Newton target lies within SECOND_BASIN initial trust radii of the first
#: start's result (the same basin).
SECOND_BASIN = 1.0


@jitable
def _keep_two(px, py, fv, bx, by, bf, b2x, b2y, b2f):
    """Insert candidate p (value fv) into the best two (b, b2)."""
    if fv < bf:
        return px, py, fv, bx, by, bf
    if fv < b2f:
        return bx, by, bf, px, py, fv
    return bx, by, bf, b2x, b2y, b2f


@jitable
def _solve_at_altitude(h, eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star,
                       prev_x, prev_y, n_dir, n_ring, tol, max_iter, k, xs, ys, fs):
    """Global minimisation of f(·, H̆ = h) over the (non-empty) feasible set at altitude h.

    xs, ys, fs: scratch arrays of length >= n_dir · n_ring + 5 and >= 8, rounded up to a
    multiple of :data:`BATCH`. Returns
    (x, y, f, iterations).
    """
    w = k.max_speed_mps * k.slot_s
    rq = plane_qos_radius(h, k)
    c = plane_value_consts(h, xhat, yhat, h_prev, prior_info, alpha, k)
    cx, cy, ex, ey, spacing = star_grid(eta_x, eta_y, w, rq, n_dir, n_ring, xs, ys, fs)
    # the special points: r̆ = r̂ (v̆ = 0), nearest to ρ = 0, x* along the bearing of η,
    # the warm start (if given)
    ng = n_ring * n_dir
    xs[ng + 1], ys[ng + 1] = project_feasible(xhat, yhat, eta_x, eta_y, w, rq)
    xs[ng + 2], ys[ng + 2] = project_feasible(0.0, 0.0, eta_x, eta_y, w, rq)
    xs[ng + 3], ys[ng + 3] = project_feasible(x_star * ex, x_star * ey, eta_x, eta_y, w, rq)
    n = ng + 4
    if prev_x == prev_x and prev_y == prev_y:
        xs[ng + 4], ys[ng + 4] = project_feasible(prev_x, prev_y, eta_x, eta_y, w, rq)
        n = ng + 5
    return grid_refine(plane_fast_values, plane_fast_jet, c, n, n_dir, n_ring, cx, cy,
                       spacing, eta_x, eta_y, w, rq, tol, max_iter, xs, ys, fs)


@jitable
def star_grid(eta_x, eta_y, w, rq, n_dir, n_ring, xs, ys, fs):
    """The star grid of :func:`solve_p1_plane` over the (non-empty) lens |r̆ − η| <= w,
    |r̆| <= rq: ring j (fraction (j + 1)/n_ring of the distance to the boundary) on n_dir
    rays from the centre (the midpoint of the feasible segment of the line through 0 along
    e = η/|η|), the rays of ring j turned by j π/n_dir (staggered), the first ray along e,
    into xs, ys[0 : n_ring n_dir]; the centre at index n_ring n_dir (``fs``: scratch).
    Returns (cx, cy, ex, ey, spacing): the centre, e, and the largest ray length / n_ring,
    m."""
    en = np.sqrt(eta_x * eta_x + eta_y * eta_y)
    ex, ey = _bearing(eta_x, eta_y, 0.0, 0.0)
    # centre: midpoint of the feasible segment of the line through 0 along e
    t0 = en - w
    if -rq > t0:
        t0 = -rq
    t1 = en + w
    if rq < t1:
        t1 = rq
    tc = 0.5 * (t0 + t1)
    cx = tc * ex
    cy = tc * ey
    nd = n_dir
    ng = n_ring * nd
    ch = np.cos(np.pi / nd)  # the stagger; rotations by recurrence (two trig calls)
    sh = np.sin(np.pi / nd)
    ca = ch * ch - sh * sh
    sa = 2.0 * ch * sh
    c0 = 1.0
    s0 = 0.0
    spacing = 0.0
    for j in range(n_ring):
        if j > 0:
            c0, s0 = c0 * ch - s0 * sh, s0 * ch + c0 * sh
        dx = c0 * ex - s0 * ey
        dy = s0 * ex + c0 * ey
        for i in range(nd):
            xs[j * nd + i] = dx
            ys[j * nd + i] = dy
            nx = ca * dx - sa * dy
            dy = sa * dx + ca * dy
            dx = nx
    # the distances to the boundary along the rays: one loop without a recurrence, which
    # LLVM vectorises (with rq = inf the QoS exit distance is inf, so no branch is needed)
    for q in range(ng):
        tm = _exit_distance(cx, cy, xs[q], ys[q], eta_x, eta_y, w)
        t2 = _exit_distance(cx, cy, xs[q], ys[q], 0.0, 0.0, rq)
        fs[q] = t2 if t2 < tm else tm
    for j in range(n_ring):
        fr = (j + 1) / n_ring
        for i in range(nd):
            q = j * nd + i
            tm = fs[q]
            if tm > spacing:
                spacing = tm
            xs[q] = cx + fr * tm * xs[q]
            ys[q] = cy + fr * tm * ys[q]
    spacing = spacing / n_ring
    xs[ng] = cx
    ys[ng] = cy
    return cx, cy, ex, ey, spacing


@jitable
def grid_refine(values, jet, c, n, n_dir, n_ring, cx, cy, spacing, eta_x, eta_y, w, rq, tol,
                max_iter, xs, ys, fs):
    """The grid search and refinement of :func:`solve_p1_plane` at one altitude for any
    smooth objective given by its batch values ``values(xs, ys, out, lo, n, c)`` (as
    :func:`plane_fast_values`) and its jet ``jet(x, y, c)`` (as :func:`plane_fast_jet`):
    the points xs, ys[0 : n] (the :func:`star_grid`, its centre, then special points, all
    feasible) evaluated in one vectorised batch; candidates are the discrete local minima of
    the grid (neighbours: the same ring's adjacent rays, the inner ring's rays i, i + 1 or
    the centre, the outer ring's rays i − 1, i), the centre if no first-ring point is lower,
    and the special points; the best two refined by :func:`refine_with` (the second one
    abandoned early, :data:`SECOND_MARGIN` …). Returns (x, y, f, iterations)."""
    nd = n_dir
    ng = n_ring * nd
    values(xs, ys, fs, 0, _pad_batch(xs, ys, n), c)
    f_c = fs[ng]
    bx = cx
    by = cy
    bf = np.inf
    b2x = cx
    b2y = cy
    b2f = np.inf
    centre_min = True
    for i in range(nd):
        if fs[i] < f_c:
            centre_min = False
    if centre_min:
        bf = f_c
    for j in range(n_ring):
        for i in range(nd):
            q = j * nd + i
            v = fs[q]
            ip = j * nd + (i + 1 if i + 1 < nd else 0)
            im = j * nd + (i - 1 if i > 0 else nd - 1)
            if v > fs[ip] or v > fs[im]:
                continue
            if j == 0:
                if v > f_c:
                    continue
            elif v > fs[q - nd] or v > fs[ip - nd]:
                continue
            if j + 1 < n_ring and (v > fs[q + nd] or v > fs[im + nd]):
                continue
            bx, by, bf, b2x, b2y, b2f = _keep_two(xs[q], ys[q], v, bx, by, bf, b2x, b2y, b2f)
    for q in range(ng + 1, n):
        bx, by, bf, b2x, b2y, b2f = _keep_two(xs[q], ys[q], fs[q], bx, by, bf, b2x, b2y, b2f)
    radius = 0.5 * spacing
    if not radius > tol:
        radius = tol * 2.0
    xa, ya, fa, ita = refine_with(jet, bx, by, jet(bx, by, c), radius, c, eta_x, eta_y, w,
                                  rq, tol, max_iter, np.inf, 0.0, 0.0, -1.0)
    itb = 0
    near = SECOND_BASIN * radius
    if b2f < fa * (1.0 + SECOND_MARGIN) and (b2x - xa) ** 2 + (b2y - ya) ** 2 > near * near:
        # the second start, abandoned once its local quadratic model cannot come within
        # SECOND_CONTINUE of the first start's value or leads into its basin
        xb, yb, fb, itb = refine_with(jet, b2x, b2y, jet(b2x, b2y, c), radius, c, eta_x,
                                      eta_y, w, rq, tol, max_iter, fa * (1.0 + SECOND_CONTINUE),
                                      xa, ya, near)
        if fb < fa:
            xa, ya, fa = xb, yb, fb
    return xa, ya, fa, ita + itb


@jitable
def _refine_at_altitude(h, x0, y0, eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha,
                        radius, tol, max_iter, k):
    """Local refinement at altitude h from (x0, y0) projected onto the feasible set there
    (the golden-section steps of the altitude search). Returns (x, y, f, iterations)."""
    w = k.max_speed_mps * k.slot_s
    rq = plane_qos_radius(h, k)
    c = plane_value_consts(h, xhat, yhat, h_prev, prior_info, alpha, k)
    x, y = project_feasible(x0, y0, eta_x, eta_y, w, rq)
    return _refine(x, y, plane_fast_jet(x, y, c), radius, c, eta_x, eta_y, w, rq, tol,
                   max_iter)


@jitable
def grid_scratch_length(n_dir, n_ring):
    """Length of the work arrays of :func:`solve_p1_plane` for an n_dir × n_ring star grid:
    the grid, the centre and up to four special points, rounded up to a multiple of
    :data:`BATCH`."""
    return ((n_dir * n_ring + 5 + BATCH - 1) // BATCH) * BATCH


@jitable
def plane_design_scratch(n_dir=DEFAULT_N_DIR, n_ring=DEFAULT_N_RING):
    """Work arrays (xs, ys, fs) of :func:`solve_p1_plane`: three separate arrays (slices of
    one buffer may alias, which stops LLVM vectorising the grid's values)."""
    m = grid_scratch_length(n_dir, n_ring)
    return np.empty(m), np.empty(m), np.empty(m)


@jitable
def solve_p1_plane(eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, prev_x, prev_y,
                   n_dir, n_ring, tol, max_iter, k, scratch=None):
    """Global solver of (P1) in the plane (module docstring).

    At a fixed altitude: f on a star grid over the feasible set (``n_dir`` rays from an
    interior centre, ``n_ring`` points on each up to the boundary), the centre and the
    special points (r̆ = r̂_{n−1}, where v̆ = 0; the point nearest to ρ = 0; x* along the
    bearing of η; the warm start (prev_x, prev_y) unless NaN), each projected onto the
    feasible set; the best two points are refined by safeguarded projected Newton
    (:func:`_refine`). With climbing, the same on :data:`DEFAULT_N_ALT` altitudes of the
    feasible altitude range plus H̆ = H_{n−1} (v̆_z = 0), then a golden-section search over H̆
    around the best.

    Parameters
    ----------
    eta_x, eta_y : float
        η_{n−1}, m.
    xhat, yhat : float
        r̂_{n−1}, m.
    h_prev : float
        H_{n−1}, m.
    prior_info : Sym4
        M_p⁻¹.
    alpha : float
        Weight α.
    x_star : float
        The line geometry's x* (SP1), m (a special point; 0 is harmless).
    prev_x, prev_y : float
        Warm start, m (NaN: none).
    n_dir, n_ring : int
        Star grid size (:data:`DEFAULT_N_DIR`, :data:`DEFAULT_N_RING`).
    tol : float
        Step tolerance, m.
    max_iter : int
        Derivative evaluations per refinement.
    k : ModelConstants
    scratch : tuple of three ndarray, optional
        Work arrays of the grid (:func:`plane_design_scratch`, each of length >=
        :func:`grid_scratch_length` (n_dir, n_ring)); allocated here when omitted (the
        engine passes one per thread to spare the allocations of every slot).

    Returns
    -------
    PlaneP1Solution
    """
    hl, hu, ok = feasible_altitudes(eta_x, eta_y, h_prev, k)
    if not ok:
        px, py = empty_set_fallback(eta_x, eta_y, k)
        return PlaneP1Solution(px, py, hl, 0, False,
                               plane_p1_value(px, py, hl, xhat, yhat, h_prev, prior_info,
                                              alpha, k))
    if scratch is None:
        xs, ys, fs = plane_design_scratch(n_dir, n_ring)
    else:
        xs, ys, fs = scratch
    if not hu > hl:
        x, y, f, it = _solve_at_altitude(hl, eta_x, eta_y, xhat, yhat, h_prev, prior_info,
                                         alpha, x_star, prev_x, prev_y, n_dir, n_ring, tol,
                                         max_iter, k, xs, ys, fs)
        return PlaneP1Solution(x, y, hl, it, True, f)
    # outer search over the altitude
    data = (eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, prev_x, prev_y,
            n_dir, n_ring, tol, max_iter, k, xs, ys, fs)
    best_x, best_y, best_h, best_f, its = altitude_search(_plane_at, _plane_refine_at, data,
                                                          hl, hu, h_prev, n_ring, k)
    return PlaneP1Solution(best_x, best_y, best_h, its, True, best_f)


@jitable
def _plane_at(h, d):
    """:func:`_solve_at_altitude` on the data tuple of :func:`solve_p1_plane`."""
    return _solve_at_altitude(h, d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8], d[9],
                              d[10], d[11], d[12], d[13], d[14], d[15], d[16], d[17])


@jitable
def _plane_refine_at(h, x0, y0, radius, d):
    """:func:`_refine_at_altitude` on the data tuple of :func:`solve_p1_plane`."""
    return _refine_at_altitude(h, x0, y0, d[0], d[1], d[2], d[3], d[4], d[5], d[6], radius,
                               d[12], d[13], d[14])


@jitable
def altitude_search(solve_at, refine_at, data, hl, hu, h_prev, n_ring, k):
    """The outer search over the altitude of :func:`solve_p1_plane` (climbing) for any
    design problem: ``solve_at(h, data)`` (the global solve at altitude h) on
    :data:`DEFAULT_N_ALT` altitudes of [hl, hu] (end points included) plus H_{n−1} if it is
    inside, then a golden-section search over H̆ in the cell around the best altitude, each
    step ``refine_at(h, x0, y0, radius, data)`` (a local refinement at altitude h from the
    best design so far, projected onto the feasible set there); both return
    (x, y, f, iterations). Returns (x, y, h, f, iterations)."""
    its = 0
    best_h = hl
    best_x = 0.0
    best_y = 0.0
    best_f = np.inf
    n_alt = DEFAULT_N_ALT
    step = (hu - hl) / (n_alt - 1)
    for i in range(n_alt + 1):
        if i < n_alt:
            h = hl + i * step if i < n_alt - 1 else hu
        else:
            h = h_prev
            if not (h > hl and h < hu):
                continue
        x, y, f, it = solve_at(h, data)
        its += it
        if f < best_f:
            best_h, best_x, best_y, best_f = h, x, y, f
    # golden-section search in the cell around the best altitude
    a = best_h - step
    if a < hl:
        a = hl
    b = best_h + step
    if b > hu:
        b = hu
    g = 0.3819660112501051
    radius = 0.25 * k.max_speed_mps * k.slot_s / n_ring
    for _ in range(12):
        if b - a <= 1e-3 * step:
            break
        if best_h - a > b - best_h:
            h = best_h - g * (best_h - a)
        else:
            h = best_h + g * (b - best_h)
        x, y, f, it = refine_at(h, best_x, best_y, radius, data)
        its += it
        if f < best_f:
            if h < best_h:
                b = best_h
            else:
                a = best_h
            best_h, best_x, best_y, best_f = h, x, y, f
        elif h < best_h:
            a = h
        else:
            b = h
    return best_x, best_y, best_h, best_f, its


# ------------------------------------------------------------------------------- policies
@jitable
def _closed_form_altitude(eta_x, eta_y, h_prev, k):
    """Altitude of the closed-form policies: H_{n−1} held if the set is non-empty there,
    else the nearest (lower) feasible one. Returns (h, feasible)."""
    hl, hu, ok = feasible_altitudes(eta_x, eta_y, h_prev, k)
    if not ok:
        return hl, False
    h = h_prev
    if h > hu:
        h = hu
    if h < hl:
        h = hl
    return h, True


__all__ = ["DEFAULT_MAX_ITER", "DEFAULT_N_ALT", "DEFAULT_N_DIR", "DEFAULT_N_RING",
           "DEFAULT_TOL_M", "PlaneDesign", "PlaneP1Solution", "altitude_range", "altitude_search",
           "empty_set_fallback", "feasible_altitudes", "grid_refine", "grid_scratch_length",
           "plane_design_scratch", "plane_p1_value", "plane_qos_radius", "project_feasible",
           "refine_with", "solve_p1_plane", "star_grid"]
