"""Several objects (issue 18): power allocation over M beams and the joint design.

One UAV tracks M objects in the plane geometry (:mod:`uavisac.model.plane`) and splits its
transmit power over M ideal, mutually orthogonal beams: P_k = β_k P_A with β on the simplex
(Σ β_k = 1, β_k >= 0). Object k's measurement noise variances are the plane's divided by
β_k, so its Fisher information is β_k J_k (J_k: the plane's information at full power) and
its (P1) objective at the designed relative state is

    f_k(β_k) = α tr_r (M_p,k⁻¹ + β_k J_k)⁻¹ + (1 − α) tr_v (M_p,k⁻¹ + β_k J_k)⁻¹

(tr_r, tr_v: traces of the position and velocity blocks; m² and m²/s²). With the Cholesky
factor M_p,k⁻¹ = L Lᵀ and the eigen-decomposition L⁻¹ J_k L⁻ᵀ = U Λ Uᵀ,

    f_k(β) = Σ_i c_i / (1 + β λ_i),  c = diag(Uᵀ L⁻¹ W L⁻ᵀ U) >= 0,  λ_i >= 0,

W = diag(α, α, 1 − α, 1 − α): f_k is a positive sum of convex decreasing rational terms
(:func:`object_terms`). β_k = 0 is no measurement (f_k(0) = the prior's weighted trace).

The served device rides on object ``served`` and gets its beam's power: its SNR is
β_s P_A N_t G_c / (σ_C² d_s²) = β_s snr_const_m2 / d_s², so the QoS constraint is the lower
bound β_s >= qos_gain d_s² / snr_const_m2 (:func:`qos_share`; > 1: infeasible).

At a fixed UAV position the allocation is convex and is solved exactly:

- ``sum`` (:func:`allocate_sum`): min Σ w_k f_k(β_k). KKT: β_k(λ) = the β >= l_k where
  −w_k f_k'(β) = λ (each a 1-D monotone solve, Newton from the left on a convex decreasing
  function, never overshooting), l_k if −w_k f_k'(l_k) <= λ; λ by safeguarded Newton /
  bisection on Σ β_k(λ) = 1 (decreasing in λ).
- ``max`` (:func:`allocate_max`): min max_k w_k f_k(β_k): bisection (safeguarded Newton) on
  the level t, β_k(t) = the least β >= l_k with w_k f_k(β) <= t, Σ β_k(t) = 1; power left
  over at the optimal level (objects that need less than their share at t*) goes by the
  ``sum`` allocation with the lower bounds β_k(t*), so the max-min solution is also
  Pareto-optimal for the sum.

The joint design (:func:`solve_objects`) chooses the UAV's horizontal displacement D in the
slot (every designed relative position shifts with it: r̆_k = η_k − D, η_k the relative
position of object k if the UAV hovers; |D| <= v_max ΔT) and β. Its feasible set in the served
object's coordinates r̆_s is the plane's (:mod:`uavisac.design.p1_plane`): the speed disc
|r̆_s − η_s| <= v_max ΔT and the QoS disc |r̆_s| <= x_c(H) (β_s <= 1). It is solved like the
plane's (P1), with the plane's grid and Newton code (``p1_plane.star_grid``,
``grid_refine``, ``refine_with``, ``altitude_search``) on the objects' objective:

- At fixed shares β the objective F_β(r̆_s) = Σ_k w_k f_k(r̆_s + η_k − η_s; β_k) is a sum of
  plane objectives, object k's with its Fisher information times β_k (the measurement
  constants K1..K4 of ``bounds.plane.PlanePriorBlocks`` times β_k): its cheap value
  (:func:`objects_fast_values`, the plane's block algebra per object, vectorised over the
  grid's points) and its exact jet (:func:`objects_fast_jet`, Σ_k w_k
  ``p1_plane.plane_fast_jet``).
- The joint objective F(r̆_s) = min_β (allocation at D) has, by the envelope theorem, the
  gradient Σ_k μ_k w_k ∇f_k(·; β*_k) + ν ∇q (μ_k = 1 for ``sum``; for ``max`` the KKT
  multipliers of the level constraints, μ_k ∝ 1/(w_k g_k) over the objects at the level;
  ν the multiplier of the served object's QoS share q when that bound is active;
  :func:`joint_multipliers`); :func:`joint_jet` returns F (one exact allocation, by
  :func:`fast_allocate` from the previous iterate's shares: Newton's method on the KKT
  conditions with :func:`share_jet`'s 4 × 4 algebra, the rational forms and the solvers above
  where it declines), this gradient and a Hessian: for ``sum`` F's own (the fixed-share one
  plus the shares' response through the KKT conditions and the QoS bound,
  :func:`_sum_coupling`), for ``max`` the multiplier-weighted objective's at fixed β*.
  :func:`joint_jet_max`, the jet of the ``max`` design, adds the shares' response
  (:func:`_max_coupling`) and steps across F's kinks (where two active sets of the
  allocation meet): from the last jets of two pieces, the minimax point of their quadratic
  models (:func:`two_piece_minimax`).
- ``proposed`` (joint): the star grid (8 directions × 2 rings) and special points (D = 0,
  the warm start, each object right below the UAV, each object's v̆ = 0) by the fast values
  at the start shares (``sl.beta`` on entry if they are shares, else 1/M; the ``proposed``
  policy passes 1/M), then the plane's safeguarded
  projected Newton on :func:`joint_jet` (``max``: :func:`joint_jet_max`) from the best two
  points (each trial one
  allocation; step tolerance 1 mm): it alternates an exact allocation and a Newton step at
  fixed β* until the step is below the tolerance.
- ``uniform`` (``fixed``): ``sum`` — the grid and Newton on F_β (smooth); ``max`` —
  max_k w_k f_k at fixed shares is not differentiable where the objects' levels cross
  (where its minimum usually is), so the grid and a projected pattern search (8 directions,
  step halving to 1 mm) on the cheap fast values (no allocations).
- With climbing, the plane's outer treatment (``p1_plane.altitude_search``): the grid and
  refinement on three altitudes of the feasible range plus H_{n−1}, then a golden-section
  search over H̆ around the best, each step a refinement from the best design.

All functions are kernels (``uavisac._jit.jitable``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.plane import (
    PlanePriorBlocks,
    plane_fisher_information,
    plane_pcrb_blocks,
    plane_prior_blocks,
)
from uavisac.design.p1_plane import (
    PlaneObjectiveJet,
    altitude_search,
    empty_set_fallback,
    feasible_altitudes,
    grid_refine,
    plane_fast_jet,
    plane_fast_value,
    plane_fast_values,
    plane_qos_radius,
    project_feasible,
    refine_with,
    star_grid,
)
from uavisac.params import ModelConstants
from uavisac.sym4 import Sym4, sym4_inverse, sym4_inverse_factor

#: Objects at most (issue 18).
MAX_OBJECTS = 16
#: Objectives of the allocation (``objective`` of the scenario).
OBJECTIVES = ("sum", "max")
OBJ_SUM = 0
OBJ_MAX = 1
#: Iteration limits of the 1-D and outer solves.
_MAX_NEWTON = 100
_MAX_OUTER = 200
#: Star grid of :func:`solve_objects` (directions per ring, rings).
OBJ_N_DIR = 8
OBJ_N_RING = 2
#: Step tolerance of the refinement and of the pattern search, m, the pattern search's
#: evaluation limit and the refinement's jet limit per start.
OBJ_TOL_M = 1e-3
OBJ_MAX_EVAL = 400
OBJ_MAX_JETS = 60
#: Length of the grid's work arrays: the star grid, its centre, D = 0, the warm start and
#: two special points per object, rounded up to a multiple of 8 (the batch of the values).
OBJ_GRID_LEN = ((OBJ_N_DIR * OBJ_N_RING + 3 + 2 * MAX_OBJECTS + 7) // 8) * 8


class ObjectsDesign(NamedTuple):
    """Result of :func:`solve_objects`.

    Attributes
    ----------
    dx_m, dy_m : float
        The UAV's displacement D in the slot, m (r̆_k = η_k − D).
    altitude_m : float
        Designed altitude H̆, m.
    value : float
        Objective Σ_k w_k f_k or max_k w_k f_k at the design (mix of m², m²/s²).
    evaluations : int
        Allocations solved.
    qos_ok : bool
        False when the served object's QoS region was out of reach (the plane's fallback).
    """

    dx_m: float
    dy_m: float
    altitude_m: float
    value: float
    evaluations: int
    qos_ok: bool


# ------------------------------------------------------------------------- one object
@jitable
def object_terms(prior_info, j, alpha, c, lam, row):
    """Write the rational form of f_k (module docstring) of one object into row ``row`` of
    ``c`` and ``lam`` (shape (M, 4)).

    L⁻¹ by ``sym4.sym4_inverse_factor``, G = L⁻¹ J L⁻ᵀ and its eigen-decomposition by cyclic
    Jacobi rotations (to rounding: off-diagonal below 1e-15 of the norm; no LAPACK call).

    Parameters
    ----------
    prior_info : Sym4
        M_p,k⁻¹ (positive definite).
    j : Sym4
        Fisher information J_k at full power (positive semidefinite).
    alpha : float
        Weight α in [0, 1].
    c, lam : ndarray, shape (M, 4)
        Coefficients c_i (mix of m², m²/s²) and eigenvalues λ_i (>= 0, dimensionless).
    row : int
    """
    object_terms_from(prior_info, j, alpha, c, lam, row, np.eye(4), False,
                      np.empty((4, 4, 4)))


@jitable
def object_terms_from(prior_info, j, alpha, c, lam, row, u, warm, work):
    """:func:`object_terms` with the Jacobi rotations started in the orthogonal basis ``u``
    (4 × 4; ``warm`` False: the identity, written) and the eigenvectors left in ``u``: at a
    nearby point (the joint design's Newton iterates) G is nearly diagonal in the previous
    point's eigenvectors and fewer sweeps finish it. ``work`` (4, 4, 4): scratch (no
    allocation here)."""
    li = sym4_inverse_factor(prior_info)
    el = work[0]
    for a in range(4):
        for b in range(4):
            el[a, b] = 0.0
    el[0, 0] = li.l00
    el[1, 0] = li.l10
    el[1, 1] = li.l11
    el[2, 0] = li.l20
    el[2, 1] = li.l21
    el[2, 2] = li.l22
    el[3, 0] = li.l30
    el[3, 1] = li.l31
    el[3, 2] = li.l32
    el[3, 3] = li.l33
    q = work[1]
    _fill(q, j)
    t = work[2]  # L⁻¹ J
    for a in range(4):
        for b in range(4):
            acc = 0.0
            for r in range(a + 1):
                acc += el[a, r] * q[r, b]
            t[a, b] = acc
    g = work[3]  # L⁻¹ J L⁻ᵀ
    for a in range(4):
        for b in range(a, 4):
            acc = 0.0
            for r in range(b + 1):
                acc += t[a, r] * el[b, r]
            g[a, b] = acc
            g[b, a] = acc
    if warm:  # g <- uᵀ g u
        _mul4(g, u, t)
        for a in range(4):
            for b in range(a, 4):
                acc = 0.0
                for r in range(4):
                    acc += u[r, a] * t[r, b]
                g[a, b] = acc
                g[b, a] = acc
    else:
        for a in range(4):
            for b in range(4):
                u[a, b] = 1.0 if a == b else 0.0
    _jacobi4(g, u)
    # c_i = u_iᵀ L⁻¹ W L⁻ᵀ u_i = Σ_r W_rr ((L⁻ᵀ u_i)_r)²
    for i in range(4):
        s = 0.0
        for r in range(4):
            v = 0.0
            for a in range(r, 4):
                v += el[a, r] * u[a, i]
            wr = alpha if r < 2 else 1.0 - alpha
            s += wr * v * v
        c[row, i] = s
    # eigenvalues below rounding of the largest are 0 (J has rank 3 at most off the nadir:
    # four measurements, one of them the Doppler's only velocity information)
    top = max(g[0, 0], g[1, 1], g[2, 2], g[3, 3])
    for i in range(4):
        e = g[i, i]
        lam[row, i] = e if e > 1e-13 * top else 0.0


@jitable
def _jacobi4(g, u):
    """Diagonalise the symmetric 4 × 4 ``g`` in place by cyclic Jacobi rotations,
    accumulating them in ``u`` (g_in = u diag(g_out) uᵀ)."""
    for _ in range(30):
        off = 0.0
        tot = 0.0
        for a in range(4):
            tot += g[a, a] * g[a, a]
            for b in range(a + 1, 4):
                off += g[a, b] * g[a, b]
        if not off > 1e-30 * tot:
            break
        for p in range(3):
            for q in range(p + 1, 4):
                apq = g[p, q]
                if apq == 0.0:
                    continue
                theta = (g[q, q] - g[p, p]) / (2.0 * apq)
                tt = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    tt = -tt
                cs = 1.0 / np.sqrt(tt * tt + 1.0)
                sn = tt * cs
                for r in range(4):
                    grp = g[r, p]
                    grq = g[r, q]
                    g[r, p] = cs * grp - sn * grq
                    g[r, q] = sn * grp + cs * grq
                for r in range(4):
                    gpr = g[p, r]
                    gqr = g[q, r]
                    g[p, r] = cs * gpr - sn * gqr
                    g[q, r] = sn * gpr + cs * gqr
                for r in range(4):
                    urp = u[r, p]
                    urq = u[r, q]
                    u[r, p] = cs * urp - sn * urq
                    u[r, q] = sn * urp + cs * urq


@jitable(inline="always")
def _mul4(a, b, out):
    """out = a b for 4 × 4 arrays (``out`` distinct from both)."""
    for r in range(4):
        for c_ in range(4):
            acc = 0.0
            for t in range(4):
                acc += a[r, t] * b[t, c_]
            out[r, c_] = acc


@jitable(inline="always")
def _fill(a, m):
    a[0, 0] = m.m00
    a[0, 1] = a[1, 0] = m.m01
    a[0, 2] = a[2, 0] = m.m02
    a[0, 3] = a[3, 0] = m.m03
    a[1, 1] = m.m11
    a[1, 2] = a[2, 1] = m.m12
    a[1, 3] = a[3, 1] = m.m13
    a[2, 2] = m.m22
    a[2, 3] = a[3, 2] = m.m23
    a[3, 3] = m.m33


@jitable
def share_value(c, lam, row, beta):
    """f_k(β) of object ``row`` (its rational form), mix of m² and m²/s²."""
    s = 0.0
    for i in range(4):
        s += c[row, i] / (1.0 + beta * lam[row, i])
    return s


@jitable
def _slope(c, lam, row, beta):
    """(−f'(β), −f''(β)): the decreasing convex slope g = −f' and its derivative."""
    g = 0.0
    dg = 0.0
    for i in range(4):
        q = 1.0 / (1.0 + beta * lam[row, i])
        t = c[row, i] * lam[row, i] * q * q
        g += t
        dg -= 2.0 * t * lam[row, i] * q
    return g, dg


@jitable
def _transformed(c, lam, row, w, mode, beta):
    """p(β) and p'(β), increasing in β and close to linear: mode 0 p = (w g)^(−1/2) (the
    slope g = −f'), mode 1 p = 1/(w (f − f_∞)) (f_∞ = Σ_{λ_i = 0} c_i, the information-less
    directions); for a single rational term both are exactly linear in β."""
    if mode == 0:
        g, dg = _slope(c, lam, row, beta)
        wg = w * g
        if not wg > 0.0:
            return np.inf, 0.0
        p = 1.0 / np.sqrt(wg)
        return p, -0.5 * p * dg / g
    f = 0.0
    for i in range(4):
        if lam[row, i] > 0.0:
            f += c[row, i] / (1.0 + beta * lam[row, i])
    g, _ = _slope(c, lam, row, beta)
    if not f > 0.0:
        return np.inf, 0.0
    return 1.0 / (w * f), g / (w * f * f)


@jitable
def _inverse(c, lam, row, w, mode, target, lo, pa, pb, x0):
    """The β in [lo, 1] with p(β) = target (:func:`_transformed`; ``pa`` = p(lo), ``pb`` =
    p(1): lo if pa >= target, 1 if pb <= target) by Newton's method safeguarded by bisection,
    started at ``x0`` when it lies in (lo, 1) (the previous solve's β), else at the secant
    point; with dβ/dtarget (1/p'(β); 0 at a clipped end)."""
    if pa >= target:
        return lo, 0.0
    if pb <= target:
        return 1.0, 0.0
    a = lo
    b = 1.0
    if x0 > lo and x0 < 1.0:
        x = x0
    else:
        x = lo + (target - pa) / (pb - pa) * (1.0 - lo)
    dp = 0.0
    for _ in range(_MAX_NEWTON):
        px, dp = _transformed(c, lam, row, w, mode, x)
        h = px - target
        if h == 0.0:
            break
        if h < 0.0:
            a = x
        else:
            b = x
        nx = x - h / dp if dp > 0.0 else -1.0
        if not (nx > a and nx < b):
            nx = 0.5 * (a + b)
        if abs(nx - x) <= 1e-15 * (1.0 + x) or b - a <= 1e-15 * (1.0 + b):
            x = nx
            break
        x = nx
    return x, (1.0 / dp if dp > 0.0 else 0.0)


@jitable
def _at_level(c, lam, row, w, t, lo, aux, x0):
    """The least β in [lo, 1] with w f(β) <= t and dβ/dt (<= 0; 0 when clipped); ``aux``
    (:func:`_level_ends`'s row: w f(lo), f_∞, p(lo), p(1) of mode 1), ``x0``: start."""
    if aux[0] <= t:
        return lo, 0.0
    gap = t - w * aux[1]
    if not gap > 0.0:
        return 1.0, 0.0
    q = 1.0 / gap
    b, db = _inverse(c, lam, row, w, 1, q, lo, aux[2], aux[3], x0)
    return b, -db * q * q


@jitable
def _level_ends(c, lam, row, w, lo, aux):
    """The constants of :func:`_at_level` for object ``row`` into ``aux`` (4,): w f(lo), f_∞
    (Σ of c_i over λ_i = 0), p(lo) and p(1) of :func:`_transformed`'s mode 1."""
    aux[0] = w * share_value(c, lam, row, lo)
    f_inf = 0.0
    for i in range(4):
        if not lam[row, i] > 0.0:
            f_inf += c[row, i]
    aux[1] = f_inf
    aux[2], _ = _transformed(c, lam, row, w, 1, lo)
    aux[3], _ = _transformed(c, lam, row, w, 1, 1.0)


@jitable
def _outer(c, lam, w, lo, m, mode, beta, s_lo, s_hi, aux, x0):
    """The s in [s_lo, s_hi] with Σ_k β_k(s) = 1 (β_k(s) = :func:`_inverse` (…, s, lo_k),
    increasing in s; Σ <= 1 at s_lo, >= 1 at s_hi) by safeguarded Newton from ``x0`` if it
    lies inside, else from s_lo; ``aux[k, 0:2]``: p_k(lo_k), p_k(1); ``beta`` on entry: the
    inner solves' starts; the shares are left in ``beta``. Returns s."""
    a = s_lo
    b = s_hi
    x = x0 if (x0 > s_lo and x0 < s_hi) else s_lo
    for _ in range(_MAX_OUTER):
        tot = 0.0
        ds = 0.0
        for i in range(m):
            bi, di = _inverse(c, lam, i, w[i], mode, x, lo[i], aux[i, 0], aux[i, 1], beta[i])
            beta[i] = bi
            tot += bi
            ds += di
        phi = tot - 1.0
        if abs(phi) <= 1e-14:
            break
        if phi < 0.0:
            a = x
        else:
            b = x
        nx = x - phi / ds if ds > 0.0 else -1.0
        if not (nx > a and nx < b):
            nx = 0.5 * (a + b)
        if b - a <= 1e-15 * abs(b):
            x = b
            for i in range(m):
                beta[i], _ = _inverse(c, lam, i, w[i], mode, x, lo[i], aux[i, 0], aux[i, 1],
                                      beta[i])
            break
        x = nx
    return x


@jitable
def _fix_sum(beta, lo, m):
    """Put the rounding residual 1 − Σβ on the largest share above its lower bound."""
    s = 0.0
    big = 0
    for i in range(m):
        s += beta[i]
        if beta[i] - lo[i] > beta[big] - lo[big]:
            big = i
    beta[big] += 1.0 - s
    if beta[big] < lo[big]:
        beta[big] = lo[big]


@jitable
def power_constants(k, share):
    """The model constants of a beam with the power share β = ``share`` (> 0): the
    measurement variance scales c_1..c_4 divided by β, the SNR constant times β (β = 1:
    the same numbers)."""
    return ModelConstants(k.altitude_m, k.carrier_hz, k.c_mps, k.var_scale_1 / share,
                          k.var_scale_2 / share, k.var_scale_3 / share,
                          k.snr_const_m2 * share, k.qos_radius_m, k.slot_s, k.process_noise,
                          k.max_speed_mps, k.alpha, k.var_scale_4 / share, k.qos_gain,
                          k.min_altitude_m, k.max_altitude_m, k.max_climb_mps)


# --------------------------------------------------------------------------- allocation
@jitable
def allocate_sum(c, lam, w, lo, m, beta):
    """Exact minimiser of Σ_k w_k f_k(β_k) over {Σ β = 1, β_k >= lo_k} (module docstring).

    Parameters
    ----------
    c, lam : ndarray, shape (>= m, 4)
        Rational forms (:func:`object_terms`).
    w : ndarray, shape (>= m,)
        Weights w_k >= 0.
    lo : ndarray, shape (>= m,)
        Lower bounds (Σ lo <= 1).
    m : int
        Objects M.
    beta : ndarray, shape (>= m,)
        The shares, written.

    Returns
    -------
    float
        The objective Σ_k w_k f_k(β_k).
    """
    for i in range(m):
        beta[i] = np.nan
    v, _ = allocate_sum_from(c, lam, w, lo, m, beta, np.empty((m, 4)), np.nan)
    return v


@jitable
def allocate_sum_from(c, lam, w, lo, m, beta, aux, s0):
    """:func:`allocate_sum` warm-started (the joint design's iterates): the outer solve from
    s0 = λ^(−1/2) (the previous allocation's; NaN: none), each object's from ``beta``'s entry
    (the previous shares; outside (lo_k, 1): none); ``aux`` (>= m, 2): scratch. The same
    minimiser to rounding. Returns (objective, s) (s NaN when no outer solve ran)."""
    slo = 0.0
    s_lo = np.inf  # λ^(−1/2) at which every share is at its lower bound
    s_hi = 0.0  # ... at which every share is 1
    for i in range(m):
        slo += lo[i]
        p0, _ = _transformed(c, lam, i, w[i], 0, lo[i])
        p1, _ = _transformed(c, lam, i, w[i], 0, 1.0)
        aux[i, 0] = p0
        aux[i, 1] = p1
        if p0 < s_lo:
            s_lo = p0
        if p1 > s_hi and p1 < np.inf:
            s_hi = p1
    if not s_lo < np.inf or slo >= 1.0 or m == 1:
        # no object gains from power, the bounds take all of it, or one object: uniform
        # beyond the bounds
        rest = (1.0 - slo) / m if slo < 1.0 else 0.0
        for i in range(m):
            beta[i] = lo[i] + rest
        _fix_sum(beta, lo, m)
        return _sum_value(c, lam, w, beta, m), np.nan
    s = _outer(c, lam, w, lo, m, 0, beta, s_lo, s_hi, aux, s0)
    _fix_sum(beta, lo, m)
    return _sum_value(c, lam, w, beta, m), s


@jitable
def _sum_value(c, lam, w, beta, m):
    s = 0.0
    for i in range(m):
        s += w[i] * share_value(c, lam, i, beta[i])
    return s


@jitable
def _max_value(c, lam, w, beta, m):
    s = 0.0
    for i in range(m):
        v = w[i] * share_value(c, lam, i, beta[i])
        if v > s:
            s = v
    return s


@jitable
def allocate_max(c, lam, w, lo, m, beta, tmp):
    """Exact minimiser of max_k w_k f_k(β_k) over {Σ β = 1, β_k >= lo_k} (module
    docstring); ``tmp`` (shape (>= m,)): scratch. Returns the objective max_k w_k f_k(β_k).
    """
    for i in range(m):
        beta[i] = np.nan
    v, _, _ = allocate_max_from(c, lam, w, lo, m, beta, tmp, np.empty((m, 4)), np.nan, np.nan)
    return v


@jitable
def allocate_max_from(c, lam, w, lo, m, beta, tmp, aux, t0, s0):
    """:func:`allocate_max` warm-started: the level's solve from ``t0`` (NaN: none), each
    object's from ``beta``'s entry, the sum allocation of the power left over from ``s0``
    (:func:`allocate_sum_from`); ``aux`` (>= m, 4): scratch. Returns (objective, level t,
    s of the left-over allocation or NaN)."""
    t_lo = 0.0  # the least level every object reaches (at β = 1)
    t_hi = 0.0  # the level with every share at its lower bound
    for i in range(m):
        _level_ends(c, lam, i, w[i], lo[i], aux[i])
        v1 = w[i] * share_value(c, lam, i, 1.0)
        v0 = aux[i, 0]
        if v1 > t_lo:
            t_lo = v1
        if v0 > t_hi:
            t_hi = v0
        tmp[i] = beta[i]
    # ψ(t) = Σ β_k(t) − 1, decreasing and convex in t, ψ(t_hi) <= 0: Newton from t_lo
    # (monotone from the left) or from t0, safeguarded by the bracket; a step below t_lo
    # tries t_lo itself once (the solution when every object reaches t_lo with power left)
    a = t_lo
    b = t_hi
    x = t0 if (t0 > t_lo and t0 < t_hi) else t_lo
    tried_lo = x == t_lo
    for _ in range(_MAX_OUTER):
        tot = 0.0
        ds = 0.0
        for i in range(m):
            bi, di = _at_level(c, lam, i, w[i], x, lo[i], aux[i], tmp[i])
            tmp[i] = bi
            tot += bi
            ds += di
        phi = tot - 1.0
        if abs(phi) <= 1e-14 or (phi <= 0.0 and x == t_lo):
            break
        if phi < 0.0:
            b = x
        else:
            a = x
        nx = x - phi / ds if ds < 0.0 else -1.0
        if not (nx > a and nx < b):
            if not tried_lo and a == t_lo:
                nx = t_lo
                tried_lo = True
            else:
                nx = 0.5 * (a + b)
        if b - a <= 1e-15 * b:
            nx = b
            for i in range(m):
                tmp[i], _ = _at_level(c, lam, i, w[i], nx, lo[i], aux[i], tmp[i])
            x = nx
            break
        x = nx
    # the power left over at the optimal level: the sum allocation above these bounds
    s = 0.0
    for i in range(m):
        if tmp[i] > 1.0:
            tmp[i] = 1.0
        s += tmp[i]
    ss = np.nan
    if s < 1.0:
        _, ss = allocate_sum_from(c, lam, w, tmp, m, beta, aux, s0)
    else:
        for i in range(m):
            beta[i] = tmp[i]
        # Σ over 1 by rounding only: scale the free shares down
        _fix_sum(beta, lo, m)
    return _max_value(c, lam, w, beta, m), x, ss


@jitable
def allocate(objective, c, lam, w, lo, m, beta, tmp):
    """:func:`allocate_sum` (objective 0) or :func:`allocate_max` (1); the objective value."""
    if objective == OBJ_MAX:
        return allocate_max(c, lam, w, lo, m, beta, tmp)
    return allocate_sum(c, lam, w, lo, m, beta)


@jitable
def objective_value(objective, c, lam, w, beta, m):
    """Σ_k w_k f_k(β_k) (objective 0) or max_k w_k f_k(β_k) (1) at given shares."""
    if objective == OBJ_MAX:
        return _max_value(c, lam, w, beta, m)
    return _sum_value(c, lam, w, beta, m)


@jitable
def qos_share(x, y, h, k):
    """Least share β_s of the served object at relative position (x, y), altitude h:
    qos_gain (x² + y² + h²) / snr_const_m2 (0 without a QoS constraint)."""
    if not k.qos_gain > 0.0:
        return 0.0
    return k.qos_gain * (x * x + y * y + h * h) / k.snr_const_m2


# ------------------------------------------------------------------------- joint design
class ObjectsSlot(NamedTuple):
    """The slot's data of the joint design, per object (arrays of shape (>= M,)):
    η_k (eta_x, eta_y, m), r̂_{k,n−1} (xhat, yhat, m), the prior informations (info: a
    tuple of M Sym4), weights w, and the scratch arrays c, lam (M, 4), lo, beta, tmp (M,)."""

    eta_x: np.ndarray
    eta_y: np.ndarray
    xhat: np.ndarray
    yhat: np.ndarray
    w: np.ndarray
    c: np.ndarray
    lam: np.ndarray
    lo: np.ndarray
    beta: np.ndarray
    tmp: np.ndarray


@jitable
def objects_value(dx, dy, h, h_prev, infos, alpha, served, objective, m, sl, k, fixed):
    """F(D) at the UAV displacement D = (dx, dy) and altitude h: the exact allocation's
    objective with r̆_k = η_k − D (shares left in ``sl.beta``); +inf when the served
    object's QoS cannot be met (β_s > 1). With ``fixed`` the shares are not optimised: every
    β_k = 1 under the constants ``k`` (pass ``power_constants(k, 1/M)`` for uniform
    power)."""
    if fixed:
        return _objects_value_fixed(dx, dy, h, h_prev, infos, alpha, served, objective, m, sl,
                                    k)
    return _objects_value_joint(dx, dy, h, h_prev, infos, alpha, served, objective, m, sl, k)


@jitable
def _qos_share_in_disc(x, y, h, k):
    """:func:`qos_share` at the served object's relative position (x, y): 1 where it exceeds
    1 by rounding only (the design projects onto the QoS disc), +inf beyond."""
    q = qos_share(x, y, h, k)
    if q > 1.0:
        if q > 1.0 + 1e-9:
            return np.inf
        q = 1.0
    return q


@jitable
def _objects_value_fixed(dx, dy, h, h_prev, infos, alpha, served, objective, m, sl, k):
    """:func:`objects_value` with ``fixed``: the plane's block algebra per object, no
    eigen-decomposition (also the fixed-share design's value on the empty feasible set:
    +inf where the QoS is missed)."""
    if not _qos_share_in_disc(sl.eta_x[served] - dx, sl.eta_y[served] - dy, h, k) < np.inf:
        return np.inf
    idt = 1.0 / k.slot_s
    vz = (h - h_prev) * idt
    total = 0.0
    for i in range(m):
        x = sl.eta_x[i] - dx
        y = sl.eta_y[i] - dy
        pos, vel = plane_pcrb_blocks(x, y, (x - sl.xhat[i]) * idt, (y - sl.yhat[i]) * idt,
                                     h * vz, plane_prior_blocks(h, row_sym4(infos, i), k))
        v = sl.w[i] * (alpha * pos + (1.0 - alpha) * vel)
        sl.beta[i] = 1.0
        if objective == OBJ_MAX:
            if not v <= total:
                total = v
        else:
            total += v
    return total


@jitable
def _objects_value_joint(dx, dy, h, h_prev, infos, alpha, served, objective, m, sl, k):
    """:func:`objects_value` with the shares optimised (the exact allocation)."""
    q = _qos_share_in_disc(sl.eta_x[served] - dx, sl.eta_y[served] - dy, h, k)
    if not q < np.inf:
        return np.inf
    idt = 1.0 / k.slot_s
    vz = (h - h_prev) * idt
    for i in range(m):
        x = sl.eta_x[i] - dx
        y = sl.eta_y[i] - dy
        j = plane_fisher_information(x, y, (x - sl.xhat[i]) * idt, (y - sl.yhat[i]) * idt, h,
                                     vz, k)
        object_terms(row_sym4(infos, i), j, alpha, sl.c, sl.lam, i)
        sl.lo[i] = 0.0
    sl.lo[served] = q
    return allocate(objective, sl.c, sl.lam, sl.w, sl.lo, m, sl.beta, sl.tmp)


@jitable(inline="always")
def row_sym4(a, i):
    """Row i of an (M, 10) array of upper triangles (Sym4 order) as a Sym4."""
    return Sym4(a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], a[i, 6], a[i, 7],
                a[i, 8], a[i, 9])


# ------------------------------------------------------- fixed shares: cheap value and jet
#: Floats of one object's row of prior blocks (``bounds.plane.PlanePriorBlocks``).
NB = 15


class ObjectsDesignData(NamedTuple):
    """The slot's data of the fast joint design at one altitude (:func:`design_data`).

    Coordinates are the served object's r̆_s = (x, y); object k sits at
    (x + ox_k, y + oy_k) (ox_k = η_k − η_s). ``blocks`` (M, :data:`NB`): the plane's prior
    blocks of every object at full power (``bounds.plane.plane_prior_blocks``); ``sblocks``:
    the same with the measurement constants K1..K4 times the object's share in ``shares``
    (the Fisher information is linear in the beam's power: K_i ∝ 1/c_i ∝ β). ``sl``: the
    slot's arrays and the allocation's scratch; ``k``: the constants (full power for the
    joint design, the uniform share's for ``uniform``)."""

    blocks: np.ndarray
    sblocks: np.ndarray
    shares: np.ndarray
    ox: np.ndarray
    oy: np.ndarray
    hvz: float
    idt: float
    alpha: float
    h: float
    h_prev: float
    m: int
    served: int
    objective: int
    infos: np.ndarray
    sl: ObjectsSlot
    k: ModelConstants
    basis: np.ndarray
    aux: np.ndarray
    warm: np.ndarray
    work: np.ndarray
    grid: np.ndarray
    fish: np.ndarray
    fg: np.ndarray


@jitable(inline="always")
def _row_blocks(a, i):
    """Row i of an (M, :data:`NB`) array as a ``PlanePriorBlocks``."""
    return PlanePriorBlocks(a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], a[i, 6],
                            a[i, 7], a[i, 8], a[i, 9], a[i, 10], a[i, 11], a[i, 12], a[i, 13],
                            a[i, 14])


@jitable
def scale_blocks(blocks, shares, out, m):
    """``out`` = ``blocks`` with K1..K4 (columns 1..4) times each object's share."""
    for i in range(m):
        b = shares[i]
        for q in range(NB):
            out[i, q] = blocks[i, q]
        for q in range(1, 5):
            out[i, q] = blocks[i, q] * b


@jitable
def design_data(h, h_prev, infos, alpha, served, objective, m, sl, shares, k, blocks, sblocks):
    """The :class:`ObjectsDesignData` at altitude h (``blocks``, ``sblocks``: (>= M,
    :data:`NB`) arrays, written; ``shares``: the fixed shares of the values and jets; no
    warm starts yet)."""
    return design_data_in(h, h_prev, infos, alpha, served, objective, m, sl, shares, k,
                          blocks, sblocks, np.empty((m, 4, 4)), np.empty((m, 4)),
                          _warm_array(), np.empty((4, 4, 4)),
                          np.empty((3, OBJ_GRID_LEN)), np.empty((m, 10)), np.empty((3, m)))


@jitable
def design_data_in(h, h_prev, infos, alpha, served, objective, m, sl, shares, k, blocks,
                   sblocks, basis, aux, warm, work, grid, fish, fg):
    """:func:`design_data` with the warm-start arrays ``basis``, ``aux``, ``warm`` of
    :class:`ObjectsDesignData` and the scratch ``work``, ``grid``, ``fish``, ``fg`` given
    (kept across altitudes and the final allocation)."""
    for i in range(m):
        b = plane_prior_blocks(h, row_sym4(infos, i), k)
        for q in range(NB):
            blocks[i, q] = b[q]
    scale_blocks(blocks, shares, sblocks, m)
    es_x = sl.eta_x[served]
    es_y = sl.eta_y[served]
    ox = np.empty(m)
    oy = np.empty(m)
    for i in range(m):
        ox[i] = sl.eta_x[i] - es_x
        oy[i] = sl.eta_y[i] - es_y
    idt = 1.0 / k.slot_s
    return ObjectsDesignData(blocks, sblocks, shares, ox, oy, h * (h - h_prev) * idt, idt,
                             alpha, h, h_prev, m, served, objective, infos, sl, k, basis, aux,
                             warm, work, grid, fish, fg)


@jitable(inline="always")
def _consts(d, blocks, i):
    """Object i's slot constants of ``p1_plane.plane_fast_value`` / ``plane_fast_jet``."""
    return (_row_blocks(blocks, i), d.hvz, d.sl.xhat[i], d.sl.yhat[i], d.idt, d.alpha)


@jitable
def objects_fast_value(x, y, d):
    """F_β(r̆_s) at the fixed shares of ``d``: Σ_k w_k f_k (objective sum) or max_k w_k f_k,
    f_k the plane's (P1) objective of object k at (x + ox_k, y + oy_k) with its beam's
    constants (``p1_plane.plane_fast_value``)."""
    tot = 0.0
    for i in range(d.m):
        v = d.sl.w[i] * plane_fast_value(x + d.ox[i], y + d.oy[i], _consts(d, d.sblocks, i))
        if d.objective == OBJ_MAX:
            if not v <= tot:
                tot = v
        else:
            tot += v
    return tot


@jitable
def objects_fast_values(xs, ys, out, lo, n, d):
    """out[i] = :func:`objects_fast_value` (xs[i], ys[i], d) for i in [lo, lo + n): per
    object the points shifted into its coordinates and ``p1_plane.plane_fast_values`` on
    them (one loop LLVM vectorises), then the weighted sum or maximum; the same arithmetic
    as :func:`objects_fast_value`, point by point. ``d.grid`` (3, >= lo + n): scratch."""
    mx = d.objective == OBJ_MAX
    sx = d.grid[0]
    sy = d.grid[1]
    tmp = d.grid[2]
    for o in range(d.m):
        c = _consts(d, d.sblocks, o)
        w = d.sl.w[o]
        ox = d.ox[o]
        oy = d.oy[o]
        for i in range(lo, lo + n):
            sx[i] = xs[i] + ox
            sy[i] = ys[i] + oy
        plane_fast_values(sx, sy, tmp, lo, n, c)
        if o == 0:
            for i in range(lo, lo + n):
                out[i] = w * tmp[i]
        elif mx:
            for i in range(lo, lo + n):
                v = w * tmp[i]
                out[i] = v if v > out[i] else out[i]
        else:
            for i in range(lo, lo + n):
                out[i] += w * tmp[i]


@jitable
def objects_fast_jet(x, y, d):
    """Σ_k w_k f_k at the fixed shares of ``d`` with its exact gradient and Hessian in r̆_s
    (the sum of the objects' ``p1_plane.plane_fast_jet``; the objective ``sum``)."""
    f = 0.0
    gx = 0.0
    gy = 0.0
    hxx = 0.0
    hxy = 0.0
    hyy = 0.0
    for i in range(d.m):
        w = d.sl.w[i]
        if not w > 0.0:
            continue
        j = plane_fast_jet(x + d.ox[i], y + d.oy[i], _consts(d, d.sblocks, i))
        f += w * j.value
        gx += w * j.grad_x
        gy += w * j.grad_y
        hxx += w * j.hess_xx
        hxy += w * j.hess_xy
        hyy += w * j.hess_yy
    return PlaneObjectiveJet(f, gx, gy, hxx, hxy, hyy)


# ------------------------------------------------------------ the joint objective's jet
@jitable
def joint_value(x, y, d):
    """F(r̆_s): :func:`objects_value` (joint) at D = η_s − r̆_s, warm-started from the
    previous call on ``d``: the allocation by :func:`fast_allocate` (Newton on the KKT
    conditions from the previous shares, each object's f_k and its β-derivatives by
    :func:`share_jet`), or, where that does not converge, by the rational forms
    (:func:`object_terms_from`, the Jacobi rotations from the last eigenvectors) and
    :func:`allocate_sum_from` / :func:`allocate_max_from` from the last s and level. The same
    value to rounding (tested). Shares left in ``d.sl.beta``; f_k(β_k) and g_k(β_k) =
    −f_k'(β_k) and g_k'(β_k) in ``d.fg[0]``, ``d.fg[1]``, ``d.fg[2]``."""
    sl = d.sl
    k = d.k
    m = d.m
    served = d.served
    q = _qos_share_in_disc(x, y, d.h, k)
    if not q < np.inf:
        return np.inf
    dx = sl.eta_x[served] - x
    dy = sl.eta_y[served] - y
    idt = d.idt
    vz = (d.h - d.h_prev) * idt
    for i in range(m):
        xi = sl.eta_x[i] - dx
        yi = sl.eta_y[i] - dy
        j = plane_fisher_information(xi, yi, (xi - sl.xhat[i]) * idt, (yi - sl.yhat[i]) * idt,
                                     d.h, vz, k)
        _store10(d.fish, i, j)
        sl.lo[i] = 0.0
    sl.lo[served] = q
    v = fast_allocate(d.objective, d.infos, d.fish, d.alpha, sl.w, sl.lo, m, sl.beta, d.fg,
                      d.aux, d.work)
    if v == v:
        return v
    warm = d.warm[2] > 0.0
    for i in range(m):
        object_terms_from(row_sym4(d.infos, i), row_sym4(d.fish, i), d.alpha, sl.c, sl.lam, i,
                          d.basis[i], warm, d.work)
    d.warm[2] = 1.0
    for i in range(m):
        sl.beta[i] = np.nan
    if d.objective == OBJ_MAX:
        v, t, s = allocate_max_from(sl.c, sl.lam, sl.w, sl.lo, m, sl.beta, sl.tmp, d.aux,
                                    d.warm[1], d.warm[0])
        d.warm[1] = t
    else:
        v, s = allocate_sum_from(sl.c, sl.lam, sl.w, sl.lo, m, sl.beta, d.aux, d.warm[0])
    if s == s:
        d.warm[0] = s
    for i in range(m):
        d.fg[0, i] = share_value(sl.c, sl.lam, i, sl.beta[i])
        d.fg[1, i], d.fg[2, i] = _slope(sl.c, sl.lam, i, sl.beta[i])
    return v


@jitable(inline="always")
def _store10(a, i, m):
    """Row i of an (M, 10) array := the upper triangle of the Sym4 ``m``."""
    a[i, 0] = m.m00
    a[i, 1] = m.m01
    a[i, 2] = m.m02
    a[i, 3] = m.m03
    a[i, 4] = m.m11
    a[i, 5] = m.m12
    a[i, 6] = m.m13
    a[i, 7] = m.m22
    a[i, 8] = m.m23
    a[i, 9] = m.m33


@jitable
def share_jet(info, j, alpha, beta, work):
    """f(β) = tr W (M_p⁻¹ + β J)⁻¹ of one object (module docstring) with g = −f'(β) and
    g' = −f''(β), by 4 × 4 algebra at β (no eigen-decomposition): with M = (M_p⁻¹ + β J)⁻¹,
    B = M J and C = B M = M J M,

        f = tr W M,   g = tr W M J M = tr W C,   g' = −2 tr W M J M J M = −2 Σ_ab W_a C_ab B_ab

    (W = diag(α, α, 1 − α, 1 − α)). ``info``, ``j``: Sym4; ``work`` (4, 4, 4): scratch.
    Returns (f, g, g')."""
    a = Sym4(info.m00 + beta * j.m00, info.m01 + beta * j.m01, info.m02 + beta * j.m02,
             info.m03 + beta * j.m03, info.m11 + beta * j.m11, info.m12 + beta * j.m12,
             info.m13 + beta * j.m13, info.m22 + beta * j.m22, info.m23 + beta * j.m23,
             info.m33 + beta * j.m33)
    mm = work[0]
    jj = work[1]
    bb = work[2]
    _fill(mm, sym4_inverse(a))
    _fill(jj, j)
    _mul4(mm, jj, bb)
    f = 0.0
    g = 0.0
    h = 0.0
    for r in range(4):
        wr = alpha if r < 2 else 1.0 - alpha
        f += wr * mm[r, r]
        hr = 0.0
        for c_ in range(4):
            acc = 0.0  # C_rc = Σ_t B_rt M_tc
            for t in range(4):
                acc += bb[r, t] * mm[t, c_]
            if c_ == r:
                g += wr * acc
            hr += acc * bb[r, c_]
        h += wr * hr
    return f, g, -2.0 * h


#: Newton iterations of :func:`fast_allocate` before it gives up (the exact solvers take
#: over) and its step tolerance on the shares (the last step is taken, its error ~ step²).
FAST_ITERS = 16
FAST_TOL = 1e-12
#: ... or, below this step, once the steps stop shrinking fourfold (the rounding floor of g,
#: set by the conditioning of M_p⁻¹ + β J, ~1e-11 in the shares).
FAST_FLOOR = 1e-8


@jitable
def fast_allocate(objective, infos, fish, alpha, w, lo, m, beta, fg, aux, work):
    """The exact allocation (:func:`allocate_sum` or :func:`allocate_max`) by Newton's
    method on its KKT conditions, from the shares in ``beta`` (when they are on the
    simplex above the bounds ``lo``; else uniform above the bounds), each object's f_k, g_k
    = −f_k' and g_k' by :func:`share_jet` (no eigen-decomposition).

    The objects above their bound satisfy p_k(β_k) = s with p_k increasing and close to
    linear in β_k (exactly linear for a single rational term): ``sum`` p_k = (w_k g_k)^(−1/2)
    and s = λ^(−1/2) (λ the multiplier of Σ β = 1); ``max`` p_k = 1/(w_k f_k) and s = 1/t
    (t the level); the others sit at their bound with p_k(lo_k) >= s. Each iteration
    linearises p_k at β_k, solves Σ β = 1 for s with the objects whose step would end below
    their bound held at it (repeated until none is), and steps (shortened to half the
    distance to 1 of a share it would take above 1); when no share moves by more
    than :data:`FAST_TOL` the step is taken (its error is of the order of its square) and
    f_k, g_k follow it to second order; the same when the steps, below :data:`FAST_FLOOR`,
    stop shrinking (rounding). Returns NaN (the caller then solves by the rational forms)
    when a share at 1 would grow, an object gains nothing from power (g_k = 0), or
    after :data:`FAST_ITERS` iterations: the bottleneck cases of :func:`allocate_max`, the
    degenerate ones of :func:`allocate_sum`, slow cold starts.

    ``infos``, ``fish`` (>= m, 10): the prior informations and the Fisher informations at
    full power (Sym4 order); ``fg`` (3, >= m): f_k, g_k and g_k' at the result; ``aux``
    (>= m, 4), ``work`` (4, 4, 4): scratch. Returns the objective."""
    slo = 0.0
    tot = 0.0
    good = True
    for i in range(m):
        slo += lo[i]
        b = beta[i]
        if not (b >= lo[i] and b <= 1.0):
            good = False
        tot += b
    if not slo < 1.0:
        return np.nan
    if not (good and abs(tot - 1.0) <= 1e-9):
        rest = (1.0 - slo) / m
        for i in range(m):
            beta[i] = lo[i] + rest
    mx = objective == OBJ_MAX
    prev = np.inf
    for _ in range(FAST_ITERS):
        for i in range(m):
            f, g, dg = share_jet(row_sym4(infos, i), row_sym4(fish, i), alpha, beta[i], work)
            fg[0, i] = f
            fg[1, i] = g
            fg[2, i] = dg
            if not (g > 0.0 and w[i] > 0.0):
                return np.nan
            if mx:  # p = 1/(w f), dp = g/(w f²)
                pk = 1.0 / (w[i] * f)
                aux[i, 0] = pk
                aux[i, 1] = pk * g / f
            else:  # p = (w g)^(−1/2), dp = −p g'/(2 g)
                pk = 1.0 / np.sqrt(w[i] * g)
                aux[i, 0] = pk
                aux[i, 1] = -0.5 * pk * dg / g
            if not aux[i, 1] > 0.0:
                return np.nan
            aux[i, 2] = 1.0  # free
        lev = 0.0
        for _pass in range(m + 1):
            num = 1.0
            den = 0.0
            for i in range(m):
                if aux[i, 2] > 0.0:
                    num -= beta[i] - aux[i, 0] / aux[i, 1]
                    den += 1.0 / aux[i, 1]
                else:
                    num -= lo[i]
            if not den > 0.0:
                return np.nan
            lev = num / den
            changed = False
            for i in range(m):
                if aux[i, 2] > 0.0 and beta[i] + (lev - aux[i, 0]) / aux[i, 1] < lo[i]:
                    aux[i, 2] = 0.0
                    changed = True
            if not changed:
                break
        step = 0.0
        tau = 1.0  # the step shortened to keep every share <= 1 (Σ β = 1 stays)
        for i in range(m):
            nb = beta[i] + (lev - aux[i, 0]) / aux[i, 1] if aux[i, 2] > 0.0 else lo[i]
            if not nb == nb:
                return np.nan
            if nb > 1.0:
                if not beta[i] < 1.0:
                    return np.nan
                t_i = 0.5 * (1.0 - beta[i]) / (nb - beta[i])
                if t_i < tau:
                    tau = t_i
            aux[i, 3] = nb
        for i in range(m):
            nb = beta[i] + tau * (aux[i, 3] - beta[i])
            aux[i, 3] = nb
            dlt = abs(nb - beta[i])
            if dlt > step:
                step = dlt
        if step <= FAST_TOL or (step <= FAST_FLOOR and step > 0.25 * prev):
            val = 0.0
            for i in range(m):
                dl = aux[i, 3] - beta[i]
                beta[i] = aux[i, 3]
                f = fg[0, i] - dl * (fg[1, i] + 0.5 * dl * fg[2, i])
                fg[0, i] = f
                fg[1, i] += dl * fg[2, i]
                v = w[i] * f
                if mx:
                    if v > val:
                        val = v
                else:
                    val += v
            _fix_sum(beta, lo, m)
            return val
        for i in range(m):
            beta[i] = aux[i, 3]
        prev = step
    return np.nan


@jitable
def joint_multipliers(sl, m, served, objective, value, mu):
    """The weights μ_k (into ``mu``) and ν of the envelope gradient of F(D) = min_β (…) at
    the allocation in ``sl`` (its rational forms, bounds and shares; ``value``: F):

    ∇F = Σ_k μ_k w_k ∇f_k(·; β*_k) + ν ∇q(r̆_s), q the served object's QoS share.

    ``sum``: μ_k = 1; ν = λ − w_s g_s(β_s) >= 0 when the QoS bound is active (λ = w_j g_j(β_j)
    of the free object j with the largest share above its bound, g = −f'; with none free,
    β_s = q = 1, the largest w_k g_k(β_k) of the others: the first to get power), else 0.
    ``max``: the objects at the level (β_k above its bound, w_k f_k = F) share
    μ_k ∝ 1/(w_k g_k(β_k)) with Σ μ_k = 1 (the KKT multipliers of the level constraints);
    ν = 1/Σ_active 1/(w_k g_k) (dF/dq) when the QoS bound is active; with none at the level
    above its bound, μ = 1 on the top object and, if the QoS bound starves it, ν =
    w_top g_top. Returns ν."""
    fv = np.empty(m)
    gv = np.empty(m)
    for i in range(m):
        fv[i] = share_value(sl.c, sl.lam, i, sl.beta[i])
        gv[i], _ = _slope(sl.c, sl.lam, i, sl.beta[i])
    return multipliers_from(sl, fv, gv, m, served, objective, value, mu)


@jitable
def multipliers_from(sl, fv, gv, m, served, objective, value, mu):
    """:func:`joint_multipliers` from each object's f_k(β*_k) (``fv``) and slope
    g_k(β*_k) = −f_k'(β*_k) (``gv``) at the shares, bounds and weights of ``sl``."""
    if objective != OBJ_MAX:
        for i in range(m):
            mu[i] = 1.0
        if not sl.lo[served] > 0.0 or sl.beta[served] > sl.lo[served] * (1.0 + 1e-12):
            return 0.0
        best = -1
        gap = 0.0
        for i in range(m):
            if i != served and sl.beta[i] - sl.lo[i] > gap:
                gap = sl.beta[i] - sl.lo[i]
                best = i
        if best >= 0:
            g_j = gv[best]
            lam_ = sl.w[best] * g_j
        else:  # no free object (β_s = q = 1): the first one to get power sets λ
            lam_ = 0.0
            for i in range(m):
                if i != served:
                    g_j = gv[i]
                    if sl.w[i] * g_j > lam_:
                        lam_ = sl.w[i] * g_j
        g_s = gv[served]
        nu = lam_ - sl.w[served] * g_s
        return nu if nu > 0.0 else 0.0
    tot = 0.0
    top = -1
    topv = -1.0
    flat = -1
    for i in range(m):
        mu[i] = 0.0
        v = sl.w[i] * fv[i]
        if v > topv:
            topv = v
            top = i
        if not (sl.beta[i] > sl.lo[i] and v >= value * (1.0 - 1e-9)):
            continue
        g = gv[i]
        wg = sl.w[i] * g
        if not wg > 0.0:
            flat = i  # at the level and not improved by power: the bottleneck
            break
        mu[i] = 1.0 / wg
        tot += mu[i]
    if flat >= 0 or not tot > 0.0:
        for i in range(m):
            mu[i] = 0.0
        mu[flat if flat >= 0 else top] = 1.0
        if flat < 0 and top != served and sl.lo[served] > 0.0 and (
                sl.beta[served] <= sl.lo[served] * (1.0 + 1e-12)):
            # the top object starved by the served object's QoS share (β_s = q): a lower q
            # gives it power, dF/dq = w_top g_top
            g = gv[top]
            return sl.w[top] * g
        return 0.0
    for i in range(m):
        mu[i] /= tot
    active_bound = (sl.lo[served] > 0.0 and sl.beta[served] <= sl.lo[served] * (1.0 + 1e-12)
                    and mu[served] == 0.0)
    return 1.0 / tot if active_bound else 0.0


@jitable
def joint_jet(x, y, d):
    """F(r̆_s) = min_β (the exact allocation at D = η_s − r̆_s) with the envelope gradient
    (:func:`joint_multipliers`) and a Hessian: for ``sum`` F's own where F is smooth (the
    multiplier-weighted one at the fixed optimal shares plus the shares' response,
    :func:`_sum_coupling`); for ``max`` the multiplier-weighted one at fixed shares
    (:func:`joint_jet_max` adds the shares' response). One allocation per call; the shares
    are left in ``d.sl.beta`` and ``d.shares``, the scaled blocks in ``d.sblocks``, each
    weighted object's ∇f_k at fixed shares in ``d.aux[:, 0:2]`` and μ in ``d.sl.tmp``."""
    sl = d.sl
    m = d.m
    f = joint_value(x, y, d)
    if not f < np.inf:
        return PlaneObjectiveJet(np.inf, 0.0, 0.0, 0.0, 0.0, 0.0)
    mu = sl.tmp
    nu = multipliers_from(sl, d.fg[0], d.fg[1], m, d.served, d.objective, f, mu)
    gx = 0.0
    gy = 0.0
    hxx = 0.0
    hxy = 0.0
    hyy = 0.0
    for i in range(m):
        d.shares[i] = sl.beta[i]
        for q in range(1, 5):
            d.sblocks[i, q] = d.blocks[i, q] * sl.beta[i]
        d.aux[i, 0] = 0.0  # object i's gradient at fixed β (for _sum_coupling)
        d.aux[i, 1] = 0.0
        wm = mu[i] * sl.w[i]
        if not (wm > 0.0 and sl.beta[i] > 0.0):
            continue
        j = plane_fast_jet(x + d.ox[i], y + d.oy[i], _consts(d, d.sblocks, i))
        d.aux[i, 0] = j.grad_x
        d.aux[i, 1] = j.grad_y
        gx += wm * j.grad_x
        gy += wm * j.grad_y
        hxx += wm * j.hess_xx
        hxy += wm * j.hess_xy
        hyy += wm * j.hess_yy
    if nu > 0.0:
        # q = qos_gain (x² + y² + H²) / snr_const_m2
        a = 2.0 * nu * d.k.qos_gain / d.k.snr_const_m2
        gx += a * x
        gy += a * y
        hxx += a
        hyy += a
    if d.objective != OBJ_MAX:
        hxx, hxy, hyy = _sum_coupling(x, y, d, nu, hxx, hxy, hyy)
    return PlaneObjectiveJet(f, gx, gy, hxx, hxy, hyy)


#: Relative change of a share for the finite difference of :func:`_sum_coupling`, and the
#: share below which an object counts as at its bound 0 there.
COUPLING_EPS = 1e-6
COUPLING_MIN_SHARE = 1e-9

#: Length of ``ObjectsDesignData.warm``, which holds the allocation's warm starts (s, t, a
#: flag) and the two remembered pieces of :func:`joint_jet_max` (9 numbers each).
WARM_LEN = 21
#: Distance (in units of the speed disc's radius v_max ΔT) within which
#: :func:`joint_jet_max` combines the jets of two pieces of F.
KINK_RADIUS_REL = 0.5


@jitable
def _warm_array():
    """A fresh ``warm`` array (:data:`WARM_LEN`): no warm start, no remembered piece."""
    a = np.full(WARM_LEN, np.nan)
    a[2] = 0.0
    a[3] = -1.0
    a[12] = -1.0
    return a


@jitable
def _forget_pieces(warm):
    """Clear :func:`joint_jet_max`'s remembered pieces (a new altitude)."""
    warm[3] = -1.0
    warm[12] = -1.0


@jitable
def _piece_signature(sl, m):
    """The active set of the allocation in ``sl``: Σ 2^k over the objects at their lower
    bound (β_k <= lo_k (1 + 1e-12)); F is smooth on each set's region."""
    sig = 0.0
    p2 = 1.0
    for i in range(m):
        if sl.beta[i] <= sl.lo[i] * (1.0 + 1e-12):
            sig += p2
        p2 *= 2.0
    return sig


@jitable
def _quad_at(a, o, x, y):
    """The quadratic model stored in ``a[o : o + 9]`` (signature, anchor x, y, f, g, H) at
    (x, y)."""
    dx = x - a[o + 1]
    dy = y - a[o + 2]
    return (a[o + 3] + a[o + 4] * dx + a[o + 5] * dy
            + 0.5 * (a[o + 6] * dx * dx + 2.0 * a[o + 7] * dx * dy + a[o + 8] * dy * dy))


@jitable
def _minimax_point(a, lam):
    """The minimiser of λ m₀ + (1 − λ) m₁ (the models in ``a[3:12]``, ``a[12:21]``) and its
    Hessian: (x, y, hxx, hxy, hyy); NaN where that Hessian is not positive definite."""
    hxx = lam * a[9] + (1.0 - lam) * a[18]
    hxy = lam * a[10] + (1.0 - lam) * a[19]
    hyy = lam * a[11] + (1.0 - lam) * a[20]
    # gradient of the combination at the origin: Σ λ_i (g_i − H_i a_i)
    bx = (lam * (a[7] - a[9] * a[4] - a[10] * a[5])
          + (1.0 - lam) * (a[16] - a[18] * a[13] - a[19] * a[14]))
    by = (lam * (a[8] - a[10] * a[4] - a[11] * a[5])
          + (1.0 - lam) * (a[17] - a[19] * a[13] - a[20] * a[14]))
    det = hxx * hyy - hxy * hxy
    if not (hxx > 0.0 and det > 0.0):
        return np.nan, np.nan, hxx, hxy, hyy
    return (-(hyy * bx - hxy * by) / det, -(hxx * by - hxy * bx) / det, hxx, hxy, hyy)


@jitable
def two_piece_minimax(a):
    """The minimiser z* of max(m₀, m₁) for the two quadratic models in ``a[3:12]`` and
    ``a[12:21]`` (each: signature, anchor, value, gradient, Hessian) where it lies on their
    crossing (λ* in (0, 1)): (z*_x, z*_y, H_λ*) with H_λ* = λ* H₀ + (1 − λ*) H₁; NaN where
    either model's own minimum lies in its own region (m₀(z₀) >= m₁(z₀) or m₁(z₁) >= m₀(z₁):
    no kink between) or a Hessian is not positive definite. The dual: D(λ) =
    min_z λ m₀ + (1 − λ) m₁ is concave with D'(λ) = m₀ − m₁ at its minimiser z(λ); λ* by
    bisection (50 halvings) on the sign of D'."""
    nan5 = (np.nan, np.nan, np.nan, np.nan, np.nan)
    # D'(λ) = m₀ − m₁ at z(λ) decreases in λ; λ = 1: m₀'s own minimum
    zx, zy, _, _, _ = _minimax_point(a, 1.0)
    if not zx == zx:
        return nan5
    if _quad_at(a, 3, zx, zy) >= _quad_at(a, 12, zx, zy):
        return nan5  # m₀'s minimum lies in its own region: its Newton step
    lo = 0.0
    hi = 1.0
    zx, zy, _, _, _ = _minimax_point(a, 0.0)
    if not zx == zx:
        return nan5
    if not _quad_at(a, 3, zx, zy) > _quad_at(a, 12, zx, zy):
        return nan5  # m₁'s minimum, in its own region: no kink between (F's own step)
    for _ in range(50):
        lam = 0.5 * (lo + hi)
        zx, zy, _, _, _ = _minimax_point(a, lam)
        if not zx == zx:
            return nan5
        if _quad_at(a, 3, zx, zy) > _quad_at(a, 12, zx, zy):
            lo = lam
        else:
            hi = lam
    return _minimax_point(a, 0.5 * (lo + hi))


@jitable
def joint_jet_max(x, y, d):
    """:func:`joint_jet` for ``max``, aware of F's kinks.

    F is smooth on the region of each active set of the allocation (which objects sit at
    their lower bounds, :func:`_piece_signature`), and has a kink where two regions meet:
    typically where the served object, held at its QoS share q(D), just reaches the others'
    level (F = max of the two pieces there). Newton's steps on one piece's jet cross the
    kink and zig-zag. So this jet remembers the last jet of each of two pieces (in
    ``d.warm``); when the two were taken within :data:`KINK_RADIUS_REL` · v_max ΔT of each
    other and both Hessians are positive definite, it solves min max(m₀, m₁) of their
    quadratic models (the dual: λ* ∈ [0, 1] by bisection on m₀ − m₁ at the minimiser of
    λ m₀ + (1 − λ) m₁) and returns F with the Hessian H_λ* and the gradient −H_λ* (z* − x),
    so that the Newton step of ``p1_plane.refine_with`` goes to the models' minimax point
    z* (accepted only if F decreases there, as every step). Elsewhere :func:`joint_jet` with
    F's own Hessian (:func:`_max_coupling`)."""
    j = joint_jet(x, y, d)
    if not j.value < np.inf:
        return j
    hxx, hxy, hyy = _max_coupling(x, y, d, j)
    a = d.warm
    sig = _piece_signature(d.sl, d.m)
    if a[3] != sig:
        for q in range(9):
            a[12 + q] = a[3 + q]
    a[3] = sig
    a[4] = x
    a[5] = y
    a[6] = j.value
    a[7] = j.grad_x
    a[8] = j.grad_y
    a[9] = hxx
    a[10] = hxy
    a[11] = hyy
    jet = PlaneObjectiveJet(j.value, j.grad_x, j.grad_y, hxx, hxy, hyy)
    if not a[12] >= 0.0:
        return jet
    r = KINK_RADIUS_REL * d.k.max_speed_mps * d.k.slot_s
    if (a[13] - x) ** 2 + (a[14] - y) ** 2 > r * r or _quad_at(a, 12, x, y) > j.value:
        return jet  # far, or the other piece's model above F here: not F = max of the two
    zx, zy, kxx, kxy, kyy = two_piece_minimax(a)
    if not zx == zx:
        return jet
    return PlaneObjectiveJet(j.value, -(kxx * (zx - x) + kxy * (zy - y)),
                             -(kxy * (zx - x) + kyy * (zy - y)), kxx, kxy, kyy)


@jitable
def _share_slope(x, y, c, b, w, gx, gy):
    """a = w ∂_β ∇f of one object at its share b > 0 (``c``: its constants there, as
    :func:`_consts`; ``gx, gy``: its ∇f at b, unweighted): a forward difference in β,
    relative step :data:`COUPLING_EPS` (one plane jet). Returns (a_x, a_y)."""
    eps = COUPLING_EPS * b
    blk = c[0]
    sc = (b + eps) / b
    blk = PlanePriorBlocks(blk.h2, blk.k1 * sc, blk.k2 * sc, blk.k3 * sc, blk.k4 * sc,
                           blk.s00, blk.s01, blk.s11, blk.t00, blk.t01, blk.t10,
                           blk.t11, blk.z00, blk.z01, blk.z11)
    j1 = plane_fast_jet(x, y, (blk, c[1], c[2], c[3], c[4], c[5]))
    return w * (j1.grad_x - gx) / eps, w * (j1.grad_y - gy) / eps


@jitable
def _max_coupling(x, y, d, j):
    """F's Hessian for ``max`` where F is smooth (the objects at the level are those above
    their bounds; the served object, if its QoS bound is active, below the level): the
    multiplier-weighted fixed-share one plus the shares' response,

        ∇²F = Σ_k μ_k (w_k ∇²f_k + a_k ∇β_kᵀ + ∇β_k a_kᵀ + e_k ∇β_k ∇β_kᵀ) + ν ∇²q,

    over the objects at the level (μ_k the KKT weights of :func:`multipliers_from`), with
    a_k = w_k ∂_β ∇f_k (:func:`_share_slope`), e_k = w_k f_k'' = −w_k g_k' > 0 and, from
    w_k f_k(x, β_k) = t, ∇β_k = (w_k ∇f_k − ∇F)/(w_k g_k) (these sum to −∇q when the QoS
    bound is active, to 0 else). Derivation: differentiate w_k f_k = t twice, weight by
    1/(w_k g_k) and sum (Σ ∇²β_k = −∇²q or 0); docs/objects.md. ``j``: :func:`joint_jet`'s
    jet (∇F and the fixed-share part with ν ∇²q), which left each ∇f_k (unweighted) in
    ``d.aux[:, 0:2]`` and μ in ``d.sl.tmp``. Returns (hxx, hxy, hyy); ``j``'s where an
    object with μ_k > 0 is at its bound (no level: the top object starved)."""
    sl = d.sl
    mu = sl.tmp
    aux = d.aux
    hxx = j.hess_xx
    hxy = j.hess_xy
    hyy = j.hess_yy
    gx = j.grad_x
    gy = j.grad_y
    n = 0
    for i in range(d.m):
        if mu[i] > 0.0:
            if not (sl.beta[i] > sl.lo[i] and sl.beta[i] > COUPLING_MIN_SHARE
                    and sl.w[i] > 0.0):
                return hxx, hxy, hyy
            n += 1
    if n == 0:
        return hxx, hxy, hyy
    h00 = hxx
    h01 = hxy
    h11 = hyy
    for i in range(d.m):
        b = sl.beta[i]
        w = sl.w[i]
        if not mu[i] > 0.0:
            continue
        wg = w * d.fg[1, i]
        e = -w * d.fg[2, i]
        if not (wg > 0.0 and e == e):
            return hxx, hxy, hyy
        bx = (w * aux[i, 0] - gx) / wg
        by = (w * aux[i, 1] - gy) / wg
        ax, ay = _share_slope(x + d.ox[i], y + d.oy[i], _consts(d, d.sblocks, i), b, w,
                              aux[i, 0], aux[i, 1])
        h00 += mu[i] * (2.0 * ax * bx + e * bx * bx)
        h01 += mu[i] * (ax * by + ay * bx + e * bx * by)
        h11 += mu[i] * (2.0 * ay * by + e * by * by)
    if h00 == h00 and h01 == h01 and h11 == h11:
        return h00, h01, h11
    return hxx, hxy, hyy


@jitable
def _sum_coupling(x, y, d, nu, hxx, hxy, hyy):
    """F's Hessian for ``sum``: the fixed-share one plus the shares' response,

        ∇²F = Σ_k w_k ∇²f_k + ν ∇²q + Σ_k a_k ∇β_kᵀ + ∇q ∇νᵀ,

    a_k = w_k ∂_β ∇f_k (a forward difference in β_k from :func:`joint_jet`'s ∇f_k, left in
    ``d.aux[:, 0:2]``; relative step
    :data:`COUPLING_EPS`), and from the KKT conditions w_k g_k(x, β_k) = λ of the free
    objects (b_k = w_k g_k' < 0): ∇β_k = (∇λ + a_k)/b_k, Σ_free ∇β_k = −∇β_s, ∇β_s = ∇q when the
    served object's QoS bound is active (0 else), ∇ν = ∇λ + a_s − b_s ∇q; objects at β_k <=
    :data:`COUPLING_MIN_SHARE` keep ∇β_k = 0. Where the bound is active the fixed-share Hessian
    overstates F's curvature (moving the UAV moves q and so every other share) and Newton's
    steps on it converge only linearly; on this one, quadratically. Symmetrised (it may be
    indefinite, as F may be: the refinement then takes steepest descent, as on the fixed-share
    Hessian, which can be indefinite too); the fixed-share Hessian where a b_k vanishes."""
    sl = d.sl
    m = d.m
    s = d.served
    aux = d.aux
    bound = nu > 0.0
    sib = 0.0  # Σ_free 1/b_k
    sax = 0.0  # Σ_free a_k/b_k
    say = 0.0
    for i in range(m):
        aux[i, 3] = 0.0
        b = sl.beta[i]
        if not b > COUPLING_MIN_SHARE and not (i == s and bound):
            continue  # at its bound 0 (or a rounding residue of Σ β = 1)
        w = sl.w[i]
        if w > 0.0:
            # aux[i, 0:2] holds joint_jet's ∇f_i at β_i (no second jet there)
            aux[i, 0], aux[i, 1] = _share_slope(x + d.ox[i], y + d.oy[i],
                                                _consts(d, d.sblocks, i), b, w, aux[i, 0],
                                                aux[i, 1])
        else:
            aux[i, 0] = 0.0
            aux[i, 1] = 0.0
        aux[i, 2] = w * d.fg[2, i]
        if i == s and bound:
            continue
        if not aux[i, 2] < 0.0:
            return hxx, hxy, hyy
        aux[i, 3] = 1.0
        sib += 1.0 / aux[i, 2]
        sax += aux[i, 0] / aux[i, 2]
        say += aux[i, 1] / aux[i, 2]
    if sib == 0.0:
        return hxx, hxy, hyy
    qx = 0.0
    qy = 0.0
    if bound:
        qc = 2.0 * d.k.qos_gain / d.k.snr_const_m2
        qx = qc * x
        qy = qc * y
    lx = (-qx - sax) / sib
    ly = (-qy - say) / sib
    h00 = hxx
    h01 = hxy
    h10 = hxy
    h11 = hyy
    for i in range(m):
        if aux[i, 3] > 0.0:
            bx = (lx + aux[i, 0]) / aux[i, 2]
            by = (ly + aux[i, 1]) / aux[i, 2]
        elif i == s and bound:
            bx = qx
            by = qy
        else:
            continue
        h00 += aux[i, 0] * bx
        h01 += aux[i, 0] * by
        h10 += aux[i, 1] * bx
        h11 += aux[i, 1] * by
    if bound:
        vx = lx + aux[s, 0] - aux[s, 2] * qx
        vy = ly + aux[s, 1] - aux[s, 2] * qy
        h00 += qx * vx
        h01 += qx * vy
        h10 += qy * vx
        h11 += qy * vy
    hc = 0.5 * (h01 + h10)
    if h00 == h00 and hc == hc and h11 == h11:
        return h00, hc, h11
    return hxx, hxy, hyy


# ------------------------------------------------------------------------- joint design
@jitable
def _pattern_fast(x, y, f, step, d, ex, ey, w, rq):
    """Projected pattern search (8 directions, step halving to :data:`OBJ_TOL_M`) on
    :func:`objects_fast_value` (``uniform`` with ``max``: non-smooth at fixed shares).
    Returns (x, y, value, evaluations)."""
    evals = 0
    c8 = np.sqrt(0.5)
    while step > OBJ_TOL_M and evals < OBJ_MAX_EVAL:
        moved = False
        bx = x
        by = y
        bf = f
        for q in range(8):
            ddx = (1.0, c8, 0.0, -c8, -1.0, -c8, 0.0, c8)[q]
            ddy = (0.0, c8, 1.0, c8, 0.0, -c8, -1.0, -c8)[q]
            px, py = project_feasible(x + step * ddx, y + step * ddy, ex, ey, w, rq)
            if (px - x) ** 2 + (py - y) ** 2 < 1e-24:
                continue
            v = objects_fast_value(px, py, d)
            evals += 1
            if v < bf:
                bx, by, bf = px, py, v
                moved = True
        if moved:
            x, y, f = bx, by, bf
        else:
            step *= 0.5
    return x, y, f, evals


@jitable
def _data_at(h, p):
    """:func:`design_data` at altitude h from the solve's tuple ``p`` (the shares of the grid
    reset to the start shares ``p[9]``)."""
    m = p[5]
    shares = p[7]
    for i in range(m):
        shares[i] = p[9][i]
    _forget_pieces(p[20])
    return design_data_in(h, p[0], p[1], p[2], p[3], p[4], m, p[6], shares, p[8], p[10],
                          p[11], p[18], p[19], p[20], p[21], p[22],
                          p[23], p[24])


@jitable
def _solve_at(h, p):
    """Global minimisation of F (joint) or F_β (``fixed``) over the feasible set at altitude
    h (non-empty; module docstring). Returns (x, y, value, evaluations) in r̆_s
    coordinates."""
    d = _data_at(h, p)
    sl = d.sl
    k = d.k
    fixed = p[12]
    xs = p[13]
    ys = p[14]
    fs = p[15]
    prev_dx = p[16]
    prev_dy = p[17]
    m = d.m
    w = k.max_speed_mps * k.slot_s
    rq = plane_qos_radius(h, k)
    ex = sl.eta_x[d.served]
    ey = sl.eta_y[d.served]
    cx, cy, _, _, spacing = star_grid(ex, ey, w, rq, OBJ_N_DIR, OBJ_N_RING, xs, ys, fs)
    ng = OBJ_N_DIR * OBJ_N_RING
    # special points (r̆_s = η_s − D): D = 0, the warm start, each object right below the
    # UAV (D = η_o), each object's v̆ = 0 (D = η_o − r̂_o)
    n = ng + 1
    xs[n], ys[n] = project_feasible(ex, ey, ex, ey, w, rq)
    n += 1
    if prev_dx == prev_dx and prev_dy == prev_dy:
        xs[n], ys[n] = project_feasible(ex - prev_dx, ey - prev_dy, ex, ey, w, rq)
        n += 1
    for o in range(m):
        xs[n], ys[n] = project_feasible(ex - sl.eta_x[o], ey - sl.eta_y[o], ex, ey, w, rq)
        xs[n + 1], ys[n + 1] = project_feasible(ex - sl.eta_x[o] + sl.xhat[o],
                                                ey - sl.eta_y[o] + sl.yhat[o], ex, ey, w, rq)
        n += 2
    if not fixed or d.objective != OBJ_MAX:  # the jet p[25]: objects_fast_jet with fixed
        return grid_refine(objects_fast_values, p[25], d, n, OBJ_N_DIR, OBJ_N_RING, cx,
                           cy, spacing, ex, ey, w, rq, OBJ_TOL_M, OBJ_MAX_JETS, xs, ys, fs)
    # uniform with max: F_β is non-smooth (the objects' levels cross); the pattern search on
    # the fast values from the best two grid points
    objects_fast_values(xs, ys, fs, 0, n, d)
    bx = cx
    by = cy
    bf = np.inf
    b2x = cx
    b2y = cy
    b2f = np.inf
    for q in range(n):
        if fs[q] < bf:
            b2x, b2y, b2f = bx, by, bf
            bx, by, bf = xs[q], ys[q], fs[q]
        elif fs[q] < b2f:
            b2x, b2y, b2f = xs[q], ys[q], fs[q]
    step = 0.5 * spacing
    if not step > OBJ_TOL_M:
        step = 2.0 * OBJ_TOL_M
    xa, ya, fa, ea = _pattern_fast(bx, by, bf, step, d, ex, ey, w, rq)
    if b2f < np.inf and (b2x - xa) ** 2 + (b2y - ya) ** 2 > step * step:
        xb, yb, fb, eb = _pattern_fast(b2x, b2y, b2f, step, d, ex, ey, w, rq)
        ea += eb
        if fb < fa:
            xa, ya, fa = xb, yb, fb
    return xa, ya, fa, ea


@jitable
def _refine_at(h, x0, y0, radius, p):
    """Local refinement at altitude h from (x0, y0) projected onto the feasible set there
    (the golden-section steps of the altitude search). Returns (x, y, value, evaluations)."""
    d = _data_at(h, p)
    k = d.k
    fixed = p[12]
    w = k.max_speed_mps * k.slot_s
    rq = plane_qos_radius(h, k)
    ex = d.sl.eta_x[d.served]
    ey = d.sl.eta_y[d.served]
    x, y = project_feasible(x0, y0, ex, ey, w, rq)
    if not fixed or d.objective != OBJ_MAX:  # the jet p[25]: objects_fast_jet with fixed
        jet = p[25]
        return refine_with(jet, x, y, jet(x, y, d), radius, d, ex, ey, w, rq,
                           OBJ_TOL_M, OBJ_MAX_JETS, np.inf, 0.0, 0.0, -1.0)
    return _pattern_fast(x, y, objects_fast_value(x, y, d), radius, d, ex, ey, w, rq)


@jitable
def solve_objects(h_prev, infos, alpha, served, objective, m, sl, prev_dx, prev_dy, k, fixed):
    """Joint design of one slot: the UAV displacement D, the altitude and the shares β
    (module docstring).

    Parameters
    ----------
    h_prev : float
        H_{n−1}, m.
    infos : ndarray, shape (>= M, 10)
        Prior informations M_p,k⁻¹ of the M objects (upper triangles in Sym4 order).
    alpha : float
        Weight α.
    served : int
        Index of the served object.
    objective : int
        :data:`OBJ_SUM` or :data:`OBJ_MAX`.
    m : int
        Objects M.
    sl : ObjectsSlot
        η_k, r̂_k, weights and scratch; ``sl.beta`` receives the shares of the design. On
        entry ``sl.beta`` may hold start shares for the joint design's grid (the previous
        slot's; used when they are finite, >= 0 and sum to 1 within 1e-9, else 1/M).
    prev_dx, prev_dy : float
        Warm start (the previous displacement, m; NaN: none).
    k : ModelConstants
        (For ``fixed``: the constants at the fixed share, ``power_constants(k, β)``.)
    fixed : bool
        Design the position only, every β_k = 1 under ``k`` (the ``uniform`` policy).

    Returns
    -------
    ObjectsDesign
        ``evaluations``: the exact allocations (joint; the refinement's jets, each one
        allocation, and the final one) or the jets / fast evaluations of the refinement
        (``fixed``).
    """
    if fixed:
        return solve_objects_fixed(h_prev, infos, alpha, served, objective, m, sl, prev_dx,
                                   prev_dy, k)
    return solve_objects_joint(h_prev, infos, alpha, served, objective, m, sl, prev_dx,
                               prev_dy, k)


@jitable
def solve_objects_joint(h_prev, infos, alpha, served, objective, m, sl, prev_dx, prev_dy, k):
    """:func:`solve_objects` with the shares optimised (``fixed`` False; the ``proposed``
    policy: compiles only the joint design, once per objective: one design with a jet that
    branches on the objective compiles in 144 s instead of 185 s but runs ~10 % slower,
    engine ABBA, docs/benchmarks.md)."""
    if objective == OBJ_MAX:
        return _solve_objects_with(h_prev, infos, alpha, served, objective, m, sl, prev_dx,
                                   prev_dy, k, False, joint_jet_max, _empty_joint,
                                   _final_joint)
    return _solve_objects_with(h_prev, infos, alpha, served, objective, m, sl, prev_dx,
                               prev_dy, k, False, joint_jet, _empty_joint, _final_joint)


@jitable
def solve_objects_fixed(h_prev, infos, alpha, served, objective, m, sl, prev_dx, prev_dy, k):
    """:func:`solve_objects` with ``fixed`` (the ``uniform`` policy: compiles only the
    position's design at fixed shares, none of the allocation's code)."""
    return _solve_objects_with(h_prev, infos, alpha, served, objective, m, sl, prev_dx,
                               prev_dy, k, True, objects_fast_jet, _objects_value_fixed,
                               _final_fixed)


@jitable
def _empty_joint(dx, dy, h, h_prev, infos, alpha, served, objective, m, sl, k):
    """The joint design's value on the empty feasible set (D the fallback): the served
    object gets all the power it can use, the allocation above β_s = 1 where even that
    misses its QoS."""
    f = _objects_value_joint(dx, dy, h, h_prev, infos, alpha, served, objective, m, sl, k)
    if not f < np.inf:
        for i in range(m):
            sl.lo[i] = 0.0
        sl.lo[served] = 1.0
        f = allocate(objective, sl.c, sl.lam, sl.w, sl.lo, m, sl.beta, sl.tmp)
    return f


@jitable
def _final_joint(x, y, h, p):
    """The joint design's value and shares at its point: one more allocation (the last one
    may have been a rejected trial's); (value, allocations)."""
    return joint_value(x, y, _data_at(h, p)), 1


@jitable
def _final_fixed(x, y, h, p):
    """The fixed-share design's value at its point (the exact F_β; no allocation)."""
    sl = p[6]
    served = p[3]
    return _objects_value_fixed(sl.eta_x[served] - x, sl.eta_y[served] - y, h, p[0], p[1],
                                p[2], served, p[4], p[5], sl, p[8]), 0


@jitable
def _solve_objects_with(h_prev, infos, alpha, served, objective, m, sl, prev_dx, prev_dy, k,
                        fixed, jet, empty, final):
    """:func:`solve_objects` with the objective's jet ``jet`` (:func:`joint_jet`, or
    :func:`joint_jet_max` for ``max``; ``objects_fast_jet`` with ``fixed``), its value on the
    empty feasible set ``empty`` and at the design ``final``: function arguments, so that
    each design is a separate compilation holding only its own code (``fixed`` selects the
    cheap branches only)."""
    es_x = sl.eta_x[served]
    es_y = sl.eta_y[served]
    hl, hu, ok = feasible_altitudes(es_x, es_y, h_prev, k)
    if not ok:
        px, py = empty_set_fallback(es_x, es_y, k)
        dx = es_x - px
        dy = es_y - py
        f = empty(dx, dy, hl, h_prev, infos, alpha, served, objective, m, sl, k)
        return ObjectsDesign(dx, dy, hl, f, 1, False)
    shares0 = np.empty(m)
    tot = 0.0
    good = True
    for i in range(m):
        b = sl.beta[i]
        if not b >= 0.0:
            good = False
        tot += b
    good = good and abs(tot - 1.0) <= 1e-9
    for i in range(m):
        shares0[i] = 1.0 if fixed else (sl.beta[i] if good else 1.0 / m)
    xs = np.empty(OBJ_GRID_LEN)
    ys = np.empty(OBJ_GRID_LEN)
    fs = np.empty(OBJ_GRID_LEN)
    p = (h_prev, infos, alpha, served, objective, m, sl, np.empty(m), k, shares0,
         np.empty((m, NB)), np.empty((m, NB)), fixed, xs, ys, fs, prev_dx, prev_dy,
         np.empty((m, 4, 4)), np.empty((m, 4)), _warm_array(),
         np.empty((4, 4, 4)), np.empty((3, OBJ_GRID_LEN)), np.empty((m, 10)),
         np.empty((3, m)), jet)
    if not hu > hl:
        x, y, f, e = _solve_at(hl, p)
        h = hl
    else:
        x, y, h, f, e = altitude_search(_solve_at, _refine_at, p, hl, hu, h_prev, OBJ_N_RING,
                                        k)
    v, e1 = final(x, y, h, p)
    return ObjectsDesign(es_x - x, es_y - y, h, v, e + e1, True)


def objects_slot_arrays(m: int, eta_x, eta_y, xhat, yhat, weights) -> ObjectsSlot:
    """An :class:`ObjectsSlot` for M = ``m`` objects from Python (scratch allocated)."""
    f = np.ascontiguousarray
    return ObjectsSlot(f(eta_x, dtype=float), f(eta_y, dtype=float), f(xhat, dtype=float),
                       f(yhat, dtype=float), f(weights, dtype=float), np.zeros((m, 4)),
                       np.zeros((m, 4)), np.zeros(m), np.zeros(m), np.zeros(m))


__all__ = ["FAST_FLOOR", "FAST_ITERS", "FAST_TOL", "KINK_RADIUS_REL", "MAX_OBJECTS", "NB",
           "OBJECTIVES", "OBJ_GRID_LEN", "OBJ_MAX", "OBJ_SUM", "ObjectsDesign",
           "ObjectsDesignData", "ObjectsSlot", "WARM_LEN", "allocate", "allocate_max",
           "allocate_max_from", "allocate_sum", "allocate_sum_from", "design_data",
           "design_data_in", "fast_allocate", "joint_jet", "joint_jet_max", "joint_multipliers",
           "joint_value", "multipliers_from", "object_terms", "object_terms_from",
           "objective_value", "objects_fast_jet", "objects_fast_value", "objects_fast_values",
           "objects_slot_arrays", "objects_value", "power_constants", "qos_share", "row_sym4",
           "scale_blocks", "share_jet", "share_value", "solve_objects",
           "solve_objects_fixed", "solve_objects_joint", "two_piece_minimax"]
