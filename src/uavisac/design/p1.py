"""Trajectory design problem (P1) of paper Sec. II-C and its solvers (Sec. III-A).

With the coupling constraint ``opt-cstrt-c`` substituted, v̆ = (x̆ − x̂_{n−1}) / ΔT, the
objective of (P1) (eq. ``opt-obj``) is a function of the predicted relative position alone,

    f(x̆) = α PCRB_x(x̆) + (1 − α) PCRB_v(x̆),

with the predicted PCRBs of eq. ``formu::PCRB`` (expanded in ``ABdef``, ``Ldef``): the
diagonal of M̆ = (J(x̆, v̆) + Mp⁻¹)⁻¹, J the Fisher information with the predicted noise
variances of eq. ``predMeaNoiVar`` and Mp⁻¹ = [[r11, r12], [r12, r22]]. Writing
s = x̆² + H², the Fisher entries are (``uavisac.bounds.pcrb.fisher_information``)

    ι²/σ̆1² = K1 s⁻⁵,  κ²/σ̆2² = K2 x̆² s⁻³,  ζ²/σ̆3² = K3 H⁴ v̆² s⁻⁵,
    ζν/σ̆3² = K3 H² v̆ x̆ s⁻⁴,  ν²/σ̆3² = K3 x̆² s⁻³,

K1 = H⁴/c1, K2 = 4/(c² c2), K3 = 4 f_c²/(c² c3) (c_i = ``var_scale_i``;
``uavisac.model.radar.fisher_constants``, shared with the plane bounds), so that exact first
and second derivatives follow from the product rule with dv̆/dx̆ = 1/ΔT. The determinant is
formed without cancellation of the measurement part: J11 J22 − J12² = (K1 s⁻⁵ + K2 x̆² s⁻³)
K3 x̆² s⁻³ (the ζ terms cancel analytically).

The feasible set of (P1.k) (constraints ``opt-1k-cstrt-a``, ``opt-1k-cstrt-b``) is the
interval [max(−x_c, η − v_max ΔT), min(x_c, η + v_max ΔT)]. Three solvers:

- :func:`solve_p1_sca`: the paper's SCA, iterating (P1.k) with the surrogate
  ``|f''(x̃)|`` (x − x̃)²/2 + f'(x̃)(x − x̃) (eq. ``opt-obj-1k``). The surrogate is not a
  majoriser of f, so the iteration need not descend, may cycle and may stop at poor points
  (erratum E10).
- :func:`solve_p1_safeguarded`: the same surrogate step with backtracking (halving) until f
  decreases: monotone descent to a stationary (KKT) point.
- :func:`solve_p1_global`: a cheap global search (a fixed grid of
  :data:`DEFAULT_N_GRID` = 8 points plus the special points x̆ = x̂_{n−1} (v̆ = 0) and
  x̆ = 0 (ν = 0), then safeguarded Newton from the parabola vertex of the best discrete
  local minimum, and of the second best if it is within :data:`SECOND_MARGIN`). This is
  the default of the ``proposed`` policy; its optimality gaps (``benchmarks/design_gaps.py``)
  and timings: ``docs/benchmarks.md``, entry 2026-12-12.

The global solver's inner evaluations (:func:`_fast_value`, :func:`_fast_parts`) use the
same algebra as :func:`p1_value` / :func:`p1_objective` with the common factor s⁻³
pulled out and the slot constants hoisted (:func:`_value_consts`); they agree with them
to rounding (``tests/test_p1.py``).

All functions are kernels (``uavisac._jit.jitable``): floats in, tuples out, compiled into
numba code (``error_model="numpy"``) unchanged.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.model.radar import fisher_constants

#: Default step tolerance of the iterative solvers, m (stop when ``|x_k − x_{k−1}|`` <= tol).
DEFAULT_TOL_M = 1e-6
#: Default iteration limit of the iterative solvers.
DEFAULT_MAX_ITER = 50
#: Default number of uniform grid points of :func:`solve_p1_global` (with the two special
#: points, 8 is within 0.1 % of the optimum in 100 % of the cases of
#: ``benchmarks/design_gaps.py``; 5 and 6 measured the same, with more Newton iterations).
DEFAULT_N_GRID = 8


# ------------------------------------------------------------------------------ objective
@jitable(inline="always")
def _quotient_rule(num, numd, numdd, det, detd, detdd):
    """f = num / det with f' and f'' from the derivatives of numerator and denominator."""
    r = 1.0 / det
    f = num * r
    f1 = (numd - f * detd) * r
    f2 = (numdd - 2.0 * f1 * detd - f * detdd) * r
    return f, f1, f2


class FisherTerms(NamedTuple):
    """Fisher-information building blocks of the line at x̆ (:func:`_terms`): t1 = s⁻⁵,
    t2 = x² s⁻³, t3 = v² s⁻⁵, t4 = v x s⁻⁴ and their x̆-derivatives (``d``, ``dd``), the
    constants K1, K2, K3 (module docstring) and H²."""

    t1: float
    t1d: float
    t1dd: float
    t2: float
    t2d: float
    t2dd: float
    t3: float
    t3d: float
    t3dd: float
    t4: float
    t4d: float
    t4dd: float
    k1: float
    k2: float
    k3: float
    h2: float


@jitable
def _terms(x, xhat_prev, k):
    """Fisher-information building blocks at x̆ = x and their first/second x̆-derivatives.

    Returns a :class:`FisherTerms`: t1 = s⁻⁵, t2 = x² s⁻³, t3 = v² s⁻⁵, t4 = v x s⁻⁴ with
    their first (``d``) and second (``dd``) x̆-derivatives, v = (x − x̂_{n−1})/ΔT,
    s = x² + H², and the constants K1, K2, K3, H².
    """
    dt = k.slot_s
    h2, k1, k2, k3 = fisher_constants(k.altitude_m, k)
    v = (x - xhat_prev) / dt
    x2 = x * x
    p = 1.0 / (x2 + h2)
    p3 = p * p * p
    p4 = p3 * p
    p5 = p4 * p
    p6 = p5 * p
    p7 = p6 * p
    # s^-5 and its derivatives (d/dx s^-m = -2 m x s^-(m+1))
    t1 = p5
    t1d = -10.0 * x * p6
    t1dd = -10.0 * p6 + 120.0 * x2 * p7
    # s^-3, s^-4
    w3d = -6.0 * x * p4
    w3dd = -6.0 * p4 + 48.0 * x2 * p5
    w4d = -8.0 * x * p5
    w4dd = -8.0 * p5 + 80.0 * x2 * p6
    # t2 = x^2 s^-3
    t2 = x2 * p3
    t2d = 2.0 * x * p3 + x2 * w3d
    t2dd = 2.0 * p3 + 4.0 * x * w3d + x2 * w3dd
    # t3 = v^2 s^-5
    u = v * v
    ud = 2.0 * v / dt
    udd = 2.0 / (dt * dt)
    t3 = u * t1
    t3d = ud * t1 + u * t1d
    t3dd = udd * t1 + 2.0 * ud * t1d + u * t1dd
    # t4 = v x s^-4
    u = v * x
    ud = v + x / dt
    udd = 2.0 / dt
    t4 = u * p4
    t4d = ud * p4 + u * w4d
    t4dd = udd * p4 + 2.0 * ud * w4d + u * w4dd
    return FisherTerms(t1, t1d, t1dd, t2, t2d, t2dd, t3, t3d, t3dd, t4, t4d, t4dd, k1, k2, k3,
                       h2)


@jitable
def p1_value(xb, xhat_prev, r11, r12, r22, alpha, k):
    """Objective f(x̆) of (P1) only (no derivatives); see :func:`p1_objective`."""
    dt = k.slot_s
    h2, k1, k2, k3 = fisher_constants(k.altitude_m, k)
    v = (xb - xhat_prev) / dt
    x2 = xb * xb
    p = 1.0 / (x2 + h2)
    p3 = p * p * p
    p4 = p3 * p
    p5 = p4 * p
    t2 = x2 * p3
    jx = k1 * p5 + k2 * t2  # ι²/σ1² + κ²/σ2²
    j22 = k3 * t2
    j11 = jx + k3 * h2 * h2 * v * v * p5
    j12 = k3 * h2 * v * xb * p4
    a = r11 + j11
    d = r22 + j22
    det = (r11 * r22 - r12 * r12) + r11 * j22 + r22 * j11 - 2.0 * r12 * j12 + jx * j22
    return (alpha * d + (1.0 - alpha) * a) / det


@jitable
def p1_objective(xb, xhat_prev, r11, r12, r22, alpha, k):
    """Objective of (P1) with exact first and second derivatives.

    f(x̆) = α PCRB_x + (1 − α) PCRB_v (eq. ``opt-obj``) with v̆ = (x̆ − x̂_{n−1})/ΔT
    (``opt-cstrt-c``) and the PCRBs of eq. ``formu::PCRB`` (the same values as
    :func:`uavisac.bounds.pcrb.predicted_pcrb`).

    Parameters
    ----------
    xb : float
        Predicted relative position x̆_n, m.
    xhat_prev : float
        Previous position estimate x̂_{n−1}, m.
    r11, r12, r22 : float
        Prior information Mp⁻¹ entries (m⁻², m⁻¹(m/s)⁻¹, (m/s)⁻²); must be positive definite.
    alpha : float
        Weight α in [0, 1].
    k : ModelConstants

    Returns
    -------
    f, f1, f2 : float
        f (a mix of m² and m²/s²), df/dx̆ (per m) and d²f/dx̆² (per m²).
    """
    t = _terms(xb, xhat_prev, k)
    k1, k2, k3, h2 = t.k1, t.k2, t.k3, t.h2
    t1, t1d, t1dd, t2, t2d, t2dd = t.t1, t.t1d, t.t1dd, t.t2, t.t2d, t.t2dd
    t3, t3d, t3dd, t4, t4d, t4dd = t.t3, t.t3d, t.t3dd, t.t4, t.t4d, t.t4dd
    h4 = h2 * h2
    # Fisher entries and derivatives
    jx = k1 * t1 + k2 * t2
    jxd = k1 * t1d + k2 * t2d
    jxdd = k1 * t1dd + k2 * t2dd
    j11 = jx + k3 * h4 * t3
    j11d = jxd + k3 * h4 * t3d
    j11dd = jxdd + k3 * h4 * t3dd
    j12 = k3 * h2 * t4
    j12d = k3 * h2 * t4d
    j12dd = k3 * h2 * t4dd
    j22 = k3 * t2
    j22d = k3 * t2d
    j22dd = k3 * t2dd
    # det(J + Mp^-1) = det(Mp^-1) + r11 J22 + r22 J11 - 2 r12 J12 + Jx J22
    det = (r11 * r22 - r12 * r12) + r11 * j22 + r22 * j11 - 2.0 * r12 * j12 + jx * j22
    detd = r11 * j22d + r22 * j11d - 2.0 * r12 * j12d + jxd * j22 + jx * j22d
    detdd = (r11 * j22dd + r22 * j11dd - 2.0 * r12 * j12dd
             + jxdd * j22 + 2.0 * jxd * j22d + jx * j22dd)
    # numerator alpha [M^-1]_22 + (1 - alpha) [M^-1]_11
    beta = 1.0 - alpha
    num = alpha * (r22 + j22) + beta * (r11 + j11)
    numd = alpha * j22d + beta * j11d
    numdd = alpha * j22dd + beta * j11dd
    return _quotient_rule(num, numd, numdd, det, detd, detdd)


# ---------------------------------------------------------------------------- constraints
@jitable
def feasible_interval(eta, k):
    """Feasible set of (P1.k): [max(−x_c, η − v_max ΔT), min(x_c, η + v_max ΔT)].

    Constraints ``opt-1k-cstrt-a`` ``|x̆|`` <= x_c (x_c = ``k.qos_radius_m``, possibly inf) and
    ``opt-1k-cstrt-b`` ``|x̆ − η_{n−1}|`` <= v_max ΔT.

    Parameters
    ----------
    eta : float
        η_{n−1} = x̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT, m (the relative position reached
        when the UAV hovers, v_{A,n} = 0).
    k : ModelConstants

    Returns
    -------
    lo, hi : float
        Interval end points, m. When the intersection is empty (the QoS region is out of
        reach within one slot), lo = hi = the point of the speed interval nearest to the
        QoS region.
    feasible : bool
        Whether the intersection is non-empty.
    """
    w = k.max_speed_mps * k.slot_s
    xc = k.qos_radius_m
    lo = eta - w
    if -xc > lo:
        lo = -xc
    hi = eta + w
    if xc < hi:
        hi = xc
    if lo <= hi:
        return lo, hi, True
    if eta - w > xc:
        p = eta - w
    else:
        p = eta + w
    return p, p, False


@jitable
def nearest_point(target, lo, hi):
    """Point of [lo, hi] nearest to ``target``."""
    if target < lo:
        return lo
    if target > hi:
        return hi
    return target


@jitable
def _project(x, lo, hi, fallback):
    """Clip x to [lo, hi]; a NaN x gives the clipped ``fallback``."""
    if x != x:
        x = fallback
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@jitable
def _sca_candidate(x, f1, f2, lo, hi):
    """Minimiser of the (P1.k) surrogate |f''| (y − x)²/2 + f' (y − x) on [lo, hi]."""
    a = abs(f2)
    if a > 0.0:
        y = x - f1 / a
    elif f1 > 0.0:
        y = lo
    elif f1 < 0.0:
        y = hi
    else:
        y = x
    return _project(y, lo, hi, x)


# -------------------------------------------------------------------------------- solvers
@jitable
def solve_p1_sca(eta, xhat_prev, r11, r12, r22, alpha, x0, tol, max_iter, k):
    """The paper's SCA for (P1): iterate (P1.k) (eq. ``opt-obj-1k``) from x0.

    Each iteration minimises the convex quadratic surrogate
    ``|f''(x̃)|`` (x − x̃)²/2 + f'(x̃)(x − x̃) over the feasible interval exactly: the projection
    of the unconstrained minimiser x̃ − f'/``|f''|`` (f'' = 0: the linear program's end point,
    or stop if also f' = 0).

    Parameters
    ----------
    eta, xhat_prev : float
        η_{n−1} and x̂_{n−1}, m.
    r11, r12, r22 : float
        Prior information Mp⁻¹.
    alpha : float
        Weight α.
    x0 : float
        Initial point x̃_0, m; projected onto the feasible interval. NaN selects the default:
        the projection of η_{n−1} (the UAV hovering, v_{A,n} = 0, is always speed-feasible).
        The policy layer passes the previous design.
    tol : float
        Stop when ``|x̃_k − x̃_{k−1}|`` <= tol, m (:data:`DEFAULT_TOL_M` = 1e-6 m is sensible).
    max_iter : int
        Iteration limit (:data:`DEFAULT_MAX_ITER` = 50).
    k : ModelConstants

    Returns
    -------
    x : float
        Last iterate, m. Infeasible interval: the nearest reachable point (0 iterations).
    iterations : int
        Number of (P1.k) solved.
    converged : bool
        Whether the step tolerance was met within ``max_iter``.
    """
    lo, hi, feasible = feasible_interval(eta, k)
    x = _project(x0, lo, hi, eta)
    if not feasible or lo == hi:
        return x, 0, True
    for it in range(1, max_iter + 1):
        _, f1, f2 = p1_objective(x, xhat_prev, r11, r12, r22, alpha, k)
        y = _sca_candidate(x, f1, f2, lo, hi)
        step = abs(y - x)
        x = y
        if step <= tol:
            return x, it, True
    return x, max_iter, False


@jitable
def solve_p1_safeguarded(eta, xhat_prev, r11, r12, r22, alpha, x0, tol, max_iter, k):
    """SCA with the (P1.k) surrogate step and backtracking: monotone descent of f.

    The surrogate minimiser y of (P1.k) gives the step d = y − x; d is halved until
    f(x + d) < f(x) (x + d stays feasible: the interval is convex). If no halving below
    ``tol`` decreases f, x is stationary to tolerance and the solver stops.

    Parameters and returns as :func:`solve_p1_sca`; ``iterations`` counts accepted and final
    surrogate steps (each needs one f, f', f'' and the backtracking f evaluations).
    """
    lo, hi, feasible = feasible_interval(eta, k)
    x = _project(x0, lo, hi, eta)
    if not feasible or lo == hi:
        return x, 0, True
    for it in range(1, max_iter + 1):
        f, f1, f2 = p1_objective(x, xhat_prev, r11, r12, r22, alpha, k)
        d = _sca_candidate(x, f1, f2, lo, hi) - x
        if abs(d) <= tol:
            return x, it, True
        accepted = False
        while abs(d) > tol:
            y = x + d
            if p1_value(y, xhat_prev, r11, r12, r22, alpha, k) < f:
                accepted = True
                break
            d = 0.5 * d
        if not accepted:
            return x, it, True
        x = y
    return x, max_iter, False


@jitable
def _value_consts(xhat_prev, r11, r12, r22, alpha, k):
    """Slot constants of :func:`_fast_value` and :func:`_fast_parts` (hoisted out of the
    grid loop and the Newton iteration)."""
    idt = 1.0 / k.slot_s
    h2, k1, k2, k3 = fisher_constants(k.altitude_m, k)
    beta = 1.0 - alpha
    k4 = k3 * h2 * h2 * idt * idt
    return (xhat_prev, h2, k1, k2, k3, k4, r11 * r22 - r12 * r12, r11 * k3 + r22 * k2,
            2.0 * r12 * k3 * h2 * idt, r22, alpha * r22 + beta * r11, alpha * k3 + beta * k2,
            beta)


@jitable
def _fast_value(x, c):
    """f(x̆) of (P1) with the constants ``c`` of :func:`_value_consts`: the algebra of
    :func:`p1_value` with the common factor s⁻³ pulled out and the constants combined (the
    same value to rounding).

    With p = 1/s, w = x̆ − x̂_{n−1} (= v̆ ΔT), A = p² (K1 + k4 w²), u = K1 p² + K2 x̆² and
    k4 = K3 H⁴/ΔT²: s³ Jx = u, s³ J11 = A + K2 x̆², s³ J22 = K3 x̆², s³ J12 = K3 H² w x̆ p/ΔT,
    so that f = N/D with

        N = c0 + p³ (b1 x̆² + β A),
        D = det(Mp⁻¹) + p³ (a1 x̆² + r22 A − a2 w x̆ p + K3 p³ x̆² u),

    c0 = α r22 + β r11, a1 = r11 K3 + r22 K2, a2 = 2 r12 K3 H²/ΔT, b1 = α K3 + β K2
    (β = 1 − α).
    """
    (xh, h2, k1, k2, k3, k4, det0, a1, a2, r22, c0, b1, beta) = c
    q = x * x
    p = 1.0 / (q + h2)
    p2 = p * p
    p3 = p2 * p
    w = x - xh
    a = p2 * (k1 + k4 * w * w)
    u = k1 * p2 + k2 * q
    det = det0 + p3 * (a1 * q + r22 * a - a2 * (w * x * p) + p3 * (k3 * q) * u)
    return (c0 + p3 * (b1 * q + beta * a)) / det


@jitable
def _fast_parts(x, c):
    """N, N', N'', D, D', D'' of f = N/D (:func:`_fast_value`) by the product rule."""
    (xh, h2, k1, k2, k3, k4, det0, a1, a2, r22, c0, b1, beta) = c
    q = x * x
    x2 = 2.0 * x
    p = 1.0 / (q + h2)
    p2 = p * p
    pd = -x2 * p2
    pdd = p2 * (8.0 * q * p - 2.0)
    # P2 = p², P3 = p³
    q2d = 2.0 * p * pd
    q2dd = 2.0 * (pd * pd + p * pdd)
    p3 = p2 * p
    p3d = 3.0 * p2 * pd
    p3dd = 6.0 * p * pd * pd + 3.0 * p2 * pdd
    # A = P2 V, V = k1 + k4 w²
    w = x - xh
    vv = k1 + k4 * w * w
    vd = 2.0 * k4 * w
    vdd = 2.0 * k4
    a = p2 * vv
    ad = q2d * vv + p2 * vd
    add = q2dd * vv + 2.0 * q2d * vd + p2 * vdd
    # u = k1 P2 + k2 q
    u = k1 * p2 + k2 * q
    ud = k1 * q2d + k2 * x2
    udd = k1 * q2dd + 2.0 * k2
    # B = m p, m = w x
    m = w * x
    md = w + x
    bb = m * p
    bd = md * p + m * pd
    bdd = 2.0 * p + 2.0 * md * pd + m * pdd
    # R = P3 q u
    g = q * u
    gd = x2 * u + q * ud
    gdd = 2.0 * u + 2.0 * x2 * ud + q * udd
    r = p3 * g
    rd = p3d * g + p3 * gd
    rdd = p3dd * g + 2.0 * p3d * gd + p3 * gdd
    # D = det0 + P3 S, S = a1 q + r22 A − a2 B + k3 R
    sv = a1 * q + r22 * a - a2 * bb + k3 * r
    sd = a1 * x2 + r22 * ad - a2 * bd + k3 * rd
    sdd = 2.0 * a1 + r22 * add - a2 * bdd + k3 * rdd
    det = det0 + p3 * sv
    detd = p3d * sv + p3 * sd
    detdd = p3dd * sv + 2.0 * p3d * sd + p3 * sdd
    # N = c0 + P3 M, M = b1 q + β A
    mm = b1 * q + beta * a
    mmd = b1 * x2 + beta * ad
    mmdd = 2.0 * b1 + beta * add
    num = c0 + p3 * mm
    numd = p3d * mm + p3 * mmd
    numdd = p3dd * mm + 2.0 * p3d * mmd + p3 * mmdd
    return num, numd, numdd, det, detd, detdd


@jitable
def _fast_objective(x, c):
    """f, f', f'' of (P1) from :func:`_fast_parts` (the values of :func:`p1_objective` to
    rounding)."""
    return _quotient_rule(*_fast_parts(x, c))


@jitable
def _newton_terms(x, c):
    """(f, A, B) at x with A = f' D² and B = f'' D³ (D > 0: the signs of f', f''), so
    that the Newton step is −A D / B without the division by D on its critical path."""
    num, numd, numdd, det, detd, detdd = _fast_parts(x, c)
    a = numd * det - num * detd
    b = (numdd * det - num * detdd) * det - 2.0 * detd * a
    return num / det, a, b, det


#: :func:`solve_p1_global` refines the second best discrete local minimum only if its grid
#: value is below (1 + SECOND_MARGIN) times the refined best (measured on
#: ``benchmarks/design_gaps.py``, grid 8: margins 0 and 0.01 miss a few cases by 1-11 %,
#: 0.2 misses none; 0.5 costs ~0.02 extra evaluations per call).
SECOND_MARGIN = 0.5


#: Newton in :func:`_newton_bracket` stops (taking the step unevaluated) once the step
#: predicts a decrease f'²/(2 f'') below this fraction of f: in the quadratic regime the
#: step leaves a gap of order (that fraction)², at worst (no quadratic regime) about this
#: fraction. Measured worst gaps (``benchmarks/design_gaps.py``): 1e-6 → 1e-10,
#: 1e-7 → 3e-12, 1e-8 → 2e-14.
NEWTON_REL_DECREASE = 1e-7


@jitable
def _newton_bracket(a, b, c, fc, fa, fb, cst, tol, max_iter):
    """Refine a discrete local minimum c (f(c) = fc <= f(a) = fa, f(b) = fb) inside [a, b].

    Start: the vertex of the parabola through (a, fa), (c, fc), (b, fb) when c is interior
    (a < c < b), else c. Monotone safeguarded Newton: the trial point is the Newton step
    x − f'/f'' when f'' > 0 and it stays inside the bracket, else the midpoint of the side
    where f descends ([a, x] if f' > 0, [x, b] if f' < 0). A trial is accepted only if f
    decreases; a rejected trial becomes the new bracket end (it has f >= f(x), so a local
    minimum stays enclosed). A Newton step that is below ``tol`` or predicts a decrease
    f'²/(2 f'') <= :data:`NEWTON_REL_DECREASE` · f is taken without a further evaluation
    and ends the search. Also stops at f' = 0, at a bracket end with f' pointing outwards (a
    constrained minimum) or when the bracket is below ``tol``. Returns (x, f(x),
    iterations); iterations counts the f, f', f'' evaluations.
    """
    x = c
    f = fc
    it = 1
    if a < c and c < b:
        # parabola through the three points: its vertex lies in (a, b)
        da = c - a
        db = c - b
        ga = (fc - fb) * da
        gb = (fc - fa) * db
        den = ga - gb
        y = c
        if den != 0.0:
            y = c - 0.5 * (da * ga - db * gb) / den
        if y > a and y < b and y != c:
            fy, d1, d2, dd = _newton_terms(y, cst)
            if fy < f:
                if y < c:
                    b = c
                else:
                    a = c
                x = y
                f = fy
            else:
                if y < c:
                    a = y
                else:
                    b = y
                it += 1
                _, d1, d2, dd = _newton_terms(x, cst)
        else:
            _, d1, d2, dd = _newton_terms(x, cst)
    else:
        _, d1, d2, dd = _newton_terms(x, cst)
    # d1, d2: f' and f'' times positive factors (D², D³); dd = D
    while it < max_iter:
        if d1 > 0.0:
            if not x > a:
                break
            y = 0.5 * (a + x)
        elif d1 < 0.0:
            if not x < b:
                break
            y = 0.5 * (x + b)
        else:
            break
        if d2 > 0.0:
            yn = x - d1 * dd / d2
            if yn > a and yn < b:
                # predicted decrease f'²/(2 f'') = d1²/(2 d2 D) <= rel · f = rel · N/D
                if abs(yn - x) <= tol or d1 * d1 <= 2.0 * NEWTON_REL_DECREASE * f * dd * d2:
                    x = yn
                    break
                y = yn
        if abs(y - x) <= tol or b - a <= tol:
            break
        it += 1
        fy, e1, e2, ed = _newton_terms(y, cst)
        if fy < f:
            if y < x:
                b = x
            else:
                a = x
            x = y
            f = fy
            d1 = e1
            d2 = e2
            dd = ed
        elif y < x:
            a = y
        else:
            b = y
    return x, f, it


@jitable
def solve_p1_global(eta, xhat_prev, r11, r12, r22, alpha, n_grid, tol, max_iter, k):
    """Global 1-D minimisation of f on the feasible interval of (P1.k).

    f is evaluated on ``n_grid`` uniform points of [lo, hi] (end points included) merged
    with two special points where f has its narrow structure: x̆ = x̂_{n−1} (v̆ = 0, where
    the ζ² information term vanishes; width ~ΔT·3 m/s at the default a_1, a_3, f_c) and
    x̆ = 0 (ν = 0, the velocity-information hole), each if feasible. The best discrete local
    minimum is refined by safeguarded Newton (:func:`_newton_bracket`) within its
    neighbouring points, the second best too if its value is within :data:`SECOND_MARGIN`
    of the refined best; the best point found is returned.

    Parameters
    ----------
    eta, xhat_prev, r11, r12, r22, alpha, k
        As :func:`solve_p1_sca`.
    n_grid : int
        Uniform grid points (>= 3; :data:`DEFAULT_N_GRID`).
    tol : float
        Newton step tolerance, m.
    max_iter : int
        Limit of f, f', f'' evaluations per refined bracket.

    Returns
    -------
    x : float
        Best point found, m (the nearest reachable point if the interval is empty).
    iterations : int
        Total f, f', f'' evaluations of the refinement.
    converged : bool
        Always True (the grid search always returns its best point).
    """
    lo, hi, feasible = feasible_interval(eta, k)
    if not feasible or not hi > lo:
        return lo, 0, True
    n = n_grid
    if n < 3:
        n = 3
    h = (hi - lo) / (n - 1)
    inf = np.inf
    cst = _value_consts(xhat_prev, r11, r12, r22, alpha, k)
    # special points (sorted), +inf when absent
    s1 = inf
    s2 = inf
    if xhat_prev > lo and xhat_prev < hi:
        s1 = xhat_prev
    if 0.0 > lo and 0.0 < hi and 0.0 != s1:
        if 0.0 < s1:
            s2 = s1
            s1 = 0.0
        else:
            s2 = 0.0
    # sliding window (xm, x0, xp) over the merged sorted points; x0 = lo first
    xm = lo
    fm = inf
    x0 = lo
    f0 = _fast_value(lo, cst)
    # best two discrete local minima: (x, f, left, f(left), right, f(right))
    b1x = lo
    b1f = inf
    b1l = lo
    b1lf = inf
    b1r = lo
    b1rf = inf
    b2x = lo
    b2f = inf
    b2l = lo
    b2lf = inf
    b2r = lo
    b2rf = inf
    i = 1
    while True:
        if i < n:
            g = lo + i * h if i < n - 1 else hi
        else:
            g = inf
        if g <= s1:
            if g == inf:
                break
            xp = g
            i += 1
            if g == s1:
                s1 = s2
                s2 = inf
        else:
            xp = s1
            s1 = s2
            s2 = inf
        fp = _fast_value(xp, cst)
        if f0 <= fm and f0 <= fp:
            if f0 < b1f:
                b2x, b2f, b2l, b2lf, b2r, b2rf = b1x, b1f, b1l, b1lf, b1r, b1rf
                b1x, b1f, b1l, b1lf, b1r, b1rf = x0, f0, xm, fm, xp, fp
            elif f0 < b2f:
                b2x, b2f, b2l, b2lf, b2r, b2rf = x0, f0, xm, fm, xp, fp
        xm = x0
        fm = f0
        x0 = xp
        f0 = fp
    # right end point
    if f0 < fm:
        if f0 < b1f:
            b2x, b2f, b2l, b2lf, b2r, b2rf = b1x, b1f, b1l, b1lf, b1r, b1rf
            b1x, b1f, b1l, b1lf, b1r, b1rf = x0, f0, xm, fm, x0, f0
        elif f0 < b2f:
            b2x, b2f, b2l, b2lf, b2r, b2rf = x0, f0, xm, fm, x0, f0
    xa, fa, ita = _newton_bracket(b1l, b1r, b1x, b1f, b1lf, b1rf, cst, tol, max_iter)
    itb = 0
    if b2f < fa * (1.0 + SECOND_MARGIN):
        xb, fb, itb = _newton_bracket(b2l, b2r, b2x, b2f, b2lf, b2rf, cst, tol, max_iter)
        if fb < fa:
            xa = xb
    return xa, ita + itb, True
