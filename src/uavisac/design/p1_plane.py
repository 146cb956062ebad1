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

Interface for the closed loop (one kernel call per slot)::

    plane_design_step(policy, eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, k,
                      prev_x=nan, prev_y=nan) -> PlaneDesign(x_m, y_m, altitude_m,
                                                             iterations, qos_ok)

with ``policy`` a code of :data:`uavisac.design.policies.POLICIES` (``paper-sca`` is not
defined in the plane: :func:`plane_policy_code` refuses it, the kernel returns NaN), η, r̂
in m, ``h_prev`` = H_{n−1} in m, ``prior_info`` = M_p⁻¹ as a :class:`uavisac.sym4.Sym4`, α in
[0, 1], ``x_star`` the line geometry's x* of (SP1) in m
(``uavisac.design.sp1.optimal_state(params, alpha).x_star_m``; the target of ``fixed-angle``, a
special point of ``proposed``), ``k`` the :class:`uavisac.params.ModelConstants`, and
(optional, NaN = none) the previous design (m) as a warm start of ``proposed``. The result's
fields are in m; ``iterations`` counts the refinement's evaluation batches (0 for the closed
forms and the empty-set fallback).

Measured (``benchmarks/design_gaps_plane.py``, 4000 random prior states in each of 7
settings: H = 30, 50, 80 m, γ_C = 0, 11, 12 bps/Hz, a4 = 3, climbing at 5 m/s; brute force: a
dense grid and a compass search): ``proposed`` within 0.1 % of the brute-force optimum in
100 % of the cases, worst gap ~1e-11. CPU time per call on this project's 2-core VM (under
heavy load from other jobs): ~1.9 µs at a fixed altitude (the line geometry's ``proposed``:
~0.23 µs in the same run, ~0.14 µs on a quiet machine), ~7 µs with climbing.

The objective is evaluated in the solver by :func:`plane_fast_value` (2 × 2 block algebra,
no square roots; tested equal to the reference :func:`plane_p1_value` on
:mod:`uavisac.bounds.plane`), in vectorised batches of 8 points (:func:`plane_fast_values`):
the grid, and each Newton trial together with its finite-difference stencil.

Policies (codes as in the line geometry):

=============  ====  ========================================================================
proposed       0     :func:`solve_p1_plane`: star grid over the feasible set + special points
                     + safeguarded projected Newton (global to 0.1 %; see
                     ``benchmarks/design_gaps_plane.py``); with climbing an outer search over H̆
paper-sca      1     not defined in the plane (refused by :func:`plane_policy_code`)
fixed-angle    2     the feasible point nearest to x* along the bearing of r̂_{n−1} (bearing of
                     η if r̂_{n−1} = 0, +x if both are 0)
right-above    3     the feasible point nearest to ρ = 0
=============  ====  ========================================================================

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
from uavisac.bounds.plane import plane_predicted_pcrb
from uavisac.model.communication import qos_radius_from_gain
from uavisac.params import ParameterError

#: Directions of the star grid of :func:`solve_p1_plane` (per ring).
DEFAULT_N_DIR = 8
#: Rings of the star grid (fractions 1/n, 2/n, …, 1 of the distance to the boundary).
DEFAULT_N_RING = 2
#: Batch limit of the Newton refinement per start (a narrow valley radial from ρ = 0, when
#: the speed disc holds the origin, took 60 in the random cases of the tests; the median is 4).
DEFAULT_MAX_ITER = 100
#: Step tolerance of the Newton refinement, m.
DEFAULT_TOL_M = 1e-6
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
    """Objective f(r̆, H̆) of (P1) in the plane (module docstring), a mix of m² and m²/s².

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
    pos, vel = plane_predicted_pcrb(x, y, (x - xhat) * idt, (y - yhat) * idt, h,
                                    (h - h_prev) * idt, prior_info, k)
    return alpha * pos + (1.0 - alpha) * vel


@jitable
def plane_value_consts(h, xhat, yhat, h_prev, prior_info, alpha, k):
    """Slot constants of :func:`plane_fast_value` at altitude h (hoisted out of the grid and
    the refinement).

    From the prior blocks P_pp, P_pv = Y, P_vv of M_p⁻¹: S = P_vv⁻¹, T0 = Y S and the Schur
    complement Z0 = P_pp − T0 Yᵀ; with the measurement constants K1 = H⁴/c1,
    K2 = 4/(c² c2), K3 = 4 f_c²/(c² c3), K4 = 1/c4 (c_i = ``var_scale_i``).
    """
    cc = k.c_mps * k.c_mps
    h2 = h * h
    idt = 1.0 / k.slot_s
    k1 = h2 * h2 / k.var_scale_1
    k2 = 4.0 / (cc * k.var_scale_2)
    k3 = 4.0 * k.carrier_hz * k.carrier_hz / (cc * k.var_scale_3)
    k4 = 1.0 / k.var_scale_4
    p = prior_info
    idet = 1.0 / (p.m22 * p.m33 - p.m23 * p.m23)
    s00 = p.m33 * idet
    s01 = -p.m23 * idet
    s11 = p.m22 * idet
    t00 = p.m02 * s00 + p.m03 * s01
    t01 = p.m02 * s01 + p.m03 * s11
    t10 = p.m12 * s00 + p.m13 * s01
    t11 = p.m12 * s01 + p.m13 * s11
    z00 = p.m00 - (t00 * p.m02 + t01 * p.m03)
    z01 = p.m01 - (t00 * p.m12 + t01 * p.m13)
    z11 = p.m11 - (t10 * p.m12 + t11 * p.m13)
    return (h2, h * (h - h_prev) * idt, xhat, yhat, idt, k1, k2, k3, k4, s00, s01, s11,
            t00, t01, t10, t11, z00, z01, z11, alpha)


@jitable(inline="always")
def plane_fast_value(x, y, c):
    """f(r̆) of (P1) in the plane with the slot constants ``c`` of :func:`plane_value_consts`:
    the value of :func:`plane_p1_value` (to rounding; tested) by 2 × 2 block algebra in
    place of the 4 × 4 Cholesky inverse, without square roots.

    With p = 1/d², the information of :func:`uavisac.bounds.plane.plane_fisher_information`
    is J = [[A + β n nᵀ, β n rᵀ], [β r nᵀ, β r rᵀ]]: Doppler β = K3 p³, n = v̆ − g p r,
    g = r·v̆ + H v̆_z; elevation, delay and azimuth A = a_u u uᵀ + a_t t tᵀ (u = r/ρ,
    t ⟂ u), a_u = K1 p⁵ + K2 ρ² p³, a_t = K4 p³ (at ρ = 0: u = (1, 0), a_t = 0). With the
    constants S, T0, Z0 of :func:`plane_value_consts`, s = S r, γ = rᵀ s,
    β' = β/(1 + β γ) and e = n − T0 r, the velocity block V = P_vv + β r rᵀ has
    V⁻¹ = S − β' s sᵀ (Sherman–Morrison), T = (P_pv + β n rᵀ) V⁻¹ = T0 + β' e sᵀ and the
    Schur complement of V is Z = Z0 + A + β' e eᵀ (the rank-1 Doppler terms combine
    without cancellation). Then M̆_pp = Z⁻¹, M̆_vv = V⁻¹ + Tᵀ Z⁻¹ T and

        f = [α tr Z + (1 − α) ⟨adj Z, T Tᵀ⟩] / det Z + (1 − α) (tr S − β' sᵀ s).
    """
    (h2, hvz, xh, yh, idt, k1, k2, k3, k4, s00, s01, s11, t00, t01, t10, t11, z00, z01,
     z11, alpha) = c
    rho2 = x * x + y * y
    p = 1.0 / (rho2 + h2)
    p3 = p * p * p
    au = k1 * p3 * p * p + k2 * rho2 * p3
    if rho2 > 0.0:
        at = k4 * p3
        ir = 1.0 / rho2
        xx = x * x * ir
        yy = y * y * ir
        a00 = au * xx + at * yy
        a11 = au * yy + at * xx
        a01 = (au - at) * x * y * ir
    else:
        a00 = au
        a11 = 0.0
        a01 = 0.0
    vx = (x - xh) * idt
    vy = (y - yh) * idt
    g = (x * vx + y * vy + hvz) * p
    beta = k3 * p3
    sx = s00 * x + s01 * y
    sy = s01 * x + s11 * y
    bp = beta / (1.0 + beta * (x * sx + y * sy))
    ex = vx - g * x - (t00 * x + t01 * y)
    ey = vy - g * y - (t10 * x + t11 * y)
    w00 = z00 + a00 + bp * ex * ex
    w01 = z01 + a01 + bp * ex * ey
    w11 = z11 + a11 + bp * ey * ey
    bex = bp * ex
    bey = bp * ey
    u00 = t00 + bex * sx
    u01 = t01 + bex * sy
    u10 = t10 + bey * sx
    u11 = t11 + bey * sy
    q00 = u00 * u00 + u01 * u01
    q01 = u00 * u10 + u01 * u11
    q11 = u10 * u10 + u11 * u11
    beta_v = 1.0 - alpha
    num = alpha * (w00 + w11) + beta_v * (w11 * q00 - 2.0 * w01 * q01 + w00 * q11)
    return num / (w00 * w11 - w01 * w01) + beta_v * (s00 + s11 - bp * (sx * sx + sy * sy))


@jitable
def plane_fast_values(xs, ys, out, lo, n, c):
    """out[i] = :func:`plane_fast_value` (xs[i], ys[i], c) for i in [lo, lo + n): one loop
    over the points, which LLVM vectorises (SIMD across points; callers pad n to a multiple
    of :data:`BATCH`, a batch of 7 points costs about twice a batch of 8)."""
    for i in range(lo, lo + n):
        out[i] = plane_fast_value(xs[i], ys[i], c)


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


@jitable
def _exit_distance(cx, cy, dx, dy, qx, qy, r):
    """Distance t >= 0 at which the ray c + t d (|d| = 1, c inside) leaves |p − q| <= r."""
    ox = cx - qx
    oy = cy - qy
    b = dx * ox + dy * oy
    cc = ox * ox + oy * oy - r * r
    disc = b * b - cc
    if disc < 0.0:
        disc = 0.0
    t = -b + np.sqrt(disc)
    if t < 0.0:
        t = 0.0
    return t


# -------------------------------------------------------------------------------- solver
@jitable
def _put_stencil(xs, ys, i, x, y, step):
    """Write the 6 finite-difference points around (x, y) to xs, ys at i, …, i + 5:
    (±step, 0), (0, ±step), ±(step, step)."""
    xs[i] = x + step
    ys[i] = y
    xs[i + 1] = x - step
    ys[i + 1] = y
    xs[i + 2] = x
    ys[i + 2] = y + step
    xs[i + 3] = x
    ys[i + 3] = y - step
    xs[i + 4] = x + step
    ys[i + 4] = y + step
    xs[i + 5] = x - step
    ys[i + 5] = y - step


@jitable
def _fd_terms(f, fs, i, step):
    """Gradient and Hessian of f in (x̆, y̆) by central differences from the values of
    :func:`_put_stencil` at fs[i], …, fs[i + 5] (f: the value at the centre)."""
    fxp = fs[i]
    fxm = fs[i + 1]
    fyp = fs[i + 2]
    fym = fs[i + 3]
    fpp = fs[i + 4]
    fmm = fs[i + 5]
    i2 = 0.5 / step
    is2 = 1.0 / (step * step)
    return ((fxp - fxm) * i2, (fyp - fym) * i2, (fxp - 2.0 * f + fxm) * is2,
            0.5 * (fpp + fmm - fxp - fxm - fyp - fym + 2.0 * f) * is2,
            (fyp - 2.0 * f + fym) * is2)


#: Finite-difference spacing of the Newton refinement, m.
FD_STEP_M = 1e-4
#: The refinement stops once the model predicts a decrease below this fraction of f.
NEWTON_REL_DECREASE = 1e-8


@jitable
def _arc_step(x, y, qx, qy, r, gx, gy, hxx, hxy, hyy, radius):
    """Newton step along the circle |p − q| = r through (x, y) for the gradient g and Hessian
    of f: with p(θ) = q + r (cos θ, sin θ), f_θ = r g·τ and f_θθ = r² τᵀ H τ − r g·n (n the
    outward normal, τ the tangent). Limited to arc length ``radius``; steepest descent along
    the arc when f_θθ <= 0. Returns (x', y', predicted decrease)."""
    nx = (x - qx) / r
    ny = (y - qy) / r
    tx = -ny
    ty = nx
    d1 = r * (gx * tx + gy * ty)
    d2 = r * r * (tx * (hxx * tx + hxy * ty) + ty * (hxy * tx + hyy * ty)) - r * (gx * nx + gy * ny)
    lim = radius / r
    if d2 > 0.0:
        th = -d1 / d2
        pred = 0.5 * d1 * d1 / d2
    else:
        th = -lim if d1 > 0.0 else lim
        pred = np.inf
    if th > lim:
        th = lim
    elif th < -lim:
        th = -lim
    c = np.cos(th)
    s = np.sin(th)
    return qx + r * (nx * c + tx * s), qy + r * (ny * c + ty * s), pred


#: A point is on a constraint circle when its squared distance to the centre is within this
#: relative margin of the radius squared.
ON_BOUNDARY_REL = 1e-9


@jitable
def _refine(x, y, f, radius, c, eta_x, eta_y, w, rq, tol, max_iter, xs, ys, fs):
    """Safeguarded projected Newton from (x, y) (f its value) with trust radius ``radius``.

    Interior (or the descent direction −∇f points inwards): the Newton step when the
    Hessian is positive definite, else steepest descent, limited to the trust radius and
    projected onto the feasible set. On a constraint circle with −∇f pointing outwards: the
    Newton step along that circle (:func:`_arc_step`), projected onto the other disc; at a
    corner with −∇f outside both discs' tangent directions the point is a KKT point and the
    search stops. A trial is accepted only if f decreases, else the radius is halved; the
    search stops when the accepted step predicts a decrease below
    :data:`NEWTON_REL_DECREASE` · f, the step is below ``tol`` or after ``max_iter``
    evaluations. Each trial is evaluated together with its finite-difference stencil in one
    vectorised batch of 7 points (padded to 8; scratch arrays xs, ys, fs of length >= 8), so that an
    accepted trial has its derivatives at once. Returns (x, y, f, iterations): iterations
    counts the batches, the first (the stencil at the start) included.
    """
    st = FD_STEP_M
    _put_stencil(xs, ys, 0, x, y, st)
    plane_fast_values(xs, ys, fs, 0, _pad_batch(xs, ys, 6), c)
    gx, gy, hxx, hxy, hyy = _fd_terms(f, fs, 0, st)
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
            tx, ty, pred = _arc_step(x, y, eta_x, eta_y, w, gx, gy, hxx, hxy, hyy, radius)
        elif out2:
            tx, ty, pred = _arc_step(x, y, 0.0, 0.0, rq, gx, gy, hxx, hxy, hyy, radius)
        else:
            det = hxx * hyy - hxy * hxy
            if hxx > 0.0 and det > 0.0:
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
            tx = x + sx
            ty = y + sy
        tx, ty = project_feasible(tx, ty, eta_x, eta_y, w, rq)
        dx = tx - x
        dy = ty - y
        dn = np.sqrt(dx * dx + dy * dy)
        if dn <= tol:
            break
        xs[0] = tx
        ys[0] = ty
        _put_stencil(xs, ys, 1, tx, ty, st)
        plane_fast_values(xs, ys, fs, 0, _pad_batch(xs, ys, 7), c)
        it += 1
        ft = fs[0]
        if ft < f:
            x = tx
            y = ty
            f = ft
            if pred <= NEWTON_REL_DECREASE * f:
                break
            gx, gy, hxx, hxy, hyy = _fd_terms(f, fs, 1, st)
            if dn > 0.5 * radius:
                radius = 2.0 * radius
        else:
            radius = 0.5 * dn
    return x, y, f, it


#: The second start is refined only if its grid value is below (1 + SECOND_MARGIN) times the
#: refined best.
SECOND_MARGIN = 0.5
#: Batches of the first, short refinement of the second start (:func:`_refine`).
SECOND_PROBE_ITER = 3
#: The second start's refinement continues after the probe only if its value is below
#: (1 + SECOND_CONTINUE) times the refined best.
SECOND_CONTINUE = 0.01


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
    # star grid: ring j (fraction (j + 1)/n_ring of the distance to the boundary) on n_dir
    # rays, the rays of ring j turned by j π/n_dir (staggered), the first ray along e; then
    # the centre and the special points: r̆ = r̂ (v̆ = 0), nearest to ρ = 0, x* along the
    # bearing of η, the warm start (if given); all evaluated in one vectorised batch
    nd = n_dir
    ng = n_ring * nd
    ca = np.cos(2.0 * np.pi / nd)
    sa = np.sin(2.0 * np.pi / nd)
    spacing = 0.0
    for j in range(n_ring):
        a0 = j * np.pi / nd
        c0 = np.cos(a0)
        s0 = np.sin(a0)
        dx = c0 * ex - s0 * ey
        dy = s0 * ex + c0 * ey
        fr = (j + 1) / n_ring
        for i in range(nd):
            tm = _exit_distance(cx, cy, dx, dy, eta_x, eta_y, w)
            if rq < np.inf:
                t2 = _exit_distance(cx, cy, dx, dy, 0.0, 0.0, rq)
                if t2 < tm:
                    tm = t2
            if tm > spacing:
                spacing = tm
            xs[j * nd + i] = cx + fr * tm * dx
            ys[j * nd + i] = cy + fr * tm * dy
            nx = ca * dx - sa * dy
            dy = sa * dx + ca * dy
            dx = nx
    spacing = spacing / n_ring
    xs[ng] = cx
    ys[ng] = cy
    xs[ng + 1], ys[ng + 1] = project_feasible(xhat, yhat, eta_x, eta_y, w, rq)
    xs[ng + 2], ys[ng + 2] = project_feasible(0.0, 0.0, eta_x, eta_y, w, rq)
    xs[ng + 3], ys[ng + 3] = project_feasible(x_star * ex, x_star * ey, eta_x, eta_y, w, rq)
    n = ng + 4
    if prev_x == prev_x and prev_y == prev_y:
        xs[ng + 4], ys[ng + 4] = project_feasible(prev_x, prev_y, eta_x, eta_y, w, rq)
        n = ng + 5
    plane_fast_values(xs, ys, fs, 0, _pad_batch(xs, ys, n), c)
    # candidates: the discrete local minima of the grid (neighbours: the same ring's adjacent
    # rays, the inner ring's rays i, i + 1 or the centre, the outer ring's rays i − 1, i),
    # the centre if no first-ring point is lower, and the special points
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
    xa, ya, fa, ita = _refine(bx, by, bf, radius, c, eta_x, eta_y, w, rq, tol, max_iter, xs,
                              ys, fs)
    itb = 0
    if b2f < fa * (1.0 + SECOND_MARGIN):
        # the second start: a short refinement first, continued only if it comes close
        xb, yb, fb, itb = _refine(b2x, b2y, b2f, radius, c, eta_x, eta_y, w, rq, tol,
                                  SECOND_PROBE_ITER, xs, ys, fs)
        if itb >= SECOND_PROBE_ITER and fb < fa * (1.0 + SECOND_CONTINUE):
            xb, yb, fb, itc = _refine(xb, yb, fb, radius, c, eta_x, eta_y, w, rq, tol,
                                      max_iter, xs, ys, fs)
            itb += itc
        if fb < fa:
            xa, ya, fa = xb, yb, fb
    return xa, ya, fa, ita + itb


@jitable
def _refine_at_altitude(h, x0, y0, eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha,
                        radius, tol, max_iter, k, xs, ys, fs):
    """Local refinement at altitude h from (x0, y0) projected onto the feasible set there
    (the golden-section steps of the altitude search). Returns (x, y, f, iterations)."""
    w = k.max_speed_mps * k.slot_s
    rq = plane_qos_radius(h, k)
    c = plane_value_consts(h, xhat, yhat, h_prev, prior_info, alpha, k)
    x, y = project_feasible(x0, y0, eta_x, eta_y, w, rq)
    return _refine(x, y, plane_fast_value(x, y, c), radius, c, eta_x, eta_y, w, rq, tol,
                   max_iter, xs, ys, fs)


@jitable
def solve_p1_plane(eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, prev_x, prev_y,
                   n_dir, n_ring, tol, max_iter, k):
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
    m = ((n_dir * n_ring + 5 + BATCH - 1) // BATCH) * BATCH
    if m < BATCH:
        m = BATCH
    # three separate arrays: slices of one buffer may alias, which stops LLVM vectorising
    xs = np.empty(m)
    ys = np.empty(m)
    fs = np.empty(m)
    if not hu > hl:
        x, y, f, it = _solve_at_altitude(hl, eta_x, eta_y, xhat, yhat, h_prev, prior_info,
                                         alpha, x_star, prev_x, prev_y, n_dir, n_ring, tol,
                                         max_iter, k, xs, ys, fs)
        return PlaneP1Solution(x, y, hl, it, True, f)
    # outer search over the altitude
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
        x, y, f, it = _solve_at_altitude(h, eta_x, eta_y, xhat, yhat, h_prev, prior_info,
                                         alpha, x_star, prev_x, prev_y, n_dir, n_ring, tol,
                                         max_iter, k, xs, ys, fs)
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
        x, y, f, it = _refine_at_altitude(h, best_x, best_y, eta_x, eta_y, xhat, yhat, h_prev,
                                          prior_info, alpha, radius, tol, max_iter, k, xs,
                                          ys, fs)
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
    return PlaneP1Solution(best_x, best_y, best_h, its, True, best_f)


# ------------------------------------------------------------------------------- policies
def plane_policy_code(name: str) -> int:
    """Integer code of a policy of the plane geometry (the codes of
    :data:`uavisac.design.policies.POLICIES`).

    Raises
    ------
    ParameterError
        For an unknown name, and for ``paper-sca`` (the paper's SCA is a 1-D method of the
        line geometry; it is not defined in the plane).
    """
    from uavisac.design.policies import policy_code

    code = policy_code(name)
    if name == "paper-sca":
        raise ParameterError(
            "policy 'paper-sca' is not defined in the plane geometry (the paper's SCA is a "
            "1-D method of the line geometry); allowed in the plane: proposed, fixed-angle, "
            "right-above, receding-horizon"
        )
    return code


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


@jitable
def plane_design_step(policy, eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, k,
                      prev_x=np.nan, prev_y=np.nan):
    """Designed state of one slot in the plane (see the module docstring for the policies).

    Parameters
    ----------
    policy : int
        Policy code (:func:`plane_policy_code`).
    eta_x, eta_y : float
        η_{n−1} = r̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT, m.
    xhat, yhat : float
        Position estimate r̂_{n−1}, m.
    h_prev : float
        Altitude H_{n−1}, m.
    prior_info : Sym4
        Prior information M_p⁻¹ (positive definite).
    alpha : float
        Weight α of (P1).
    x_star : float
        x* >= 0 of (SP1), m (``fixed-angle``; a special point of ``proposed``).
    k : ModelConstants
    prev_x, prev_y : float, optional
        Previous design (warm start of ``proposed``), m; NaN (default) for none.

    Returns
    -------
    PlaneDesign
        NaN position and ``qos_ok = False`` for an unknown code or ``paper-sca``.
    """
    if policy == 0:
        s = solve_p1_plane(eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star,
                           prev_x, prev_y, DEFAULT_N_DIR, DEFAULT_N_RING, DEFAULT_TOL_M,
                           DEFAULT_MAX_ITER, k)
        return PlaneDesign(s.x_m, s.y_m, s.altitude_m, s.iterations, s.qos_ok)
    if policy == 2 or policy == 3:
        h, ok = _closed_form_altitude(eta_x, eta_y, h_prev, k)
        if not ok:
            px, py = empty_set_fallback(eta_x, eta_y, k)
            return PlaneDesign(px, py, h, 0, False)
        tx = 0.0
        ty = 0.0
        if policy == 2:
            bx, by = _bearing(xhat, yhat, eta_x, eta_y)
            tx = x_star * bx
            ty = x_star * by
        px, py = project_feasible(tx, ty, eta_x, eta_y, k.max_speed_mps * k.slot_s,
                                  plane_qos_radius(h, k))
        return PlaneDesign(px, py, h, 0, True)
    return PlaneDesign(np.nan, np.nan, h_prev, 0, False)


__all__ = ["DEFAULT_MAX_ITER", "DEFAULT_N_ALT", "DEFAULT_N_DIR", "DEFAULT_N_RING",
           "DEFAULT_TOL_M", "PlaneDesign", "PlaneP1Solution", "altitude_range",
           "empty_set_fallback", "feasible_altitudes", "plane_design_step", "plane_p1_value",
           "plane_policy_code", "plane_qos_radius", "project_feasible", "solve_p1_plane"]
