"""Receding-horizon trajectory design in the plane geometry (issues 8 and 9).

The plane counterpart of :mod:`uavisac.design.receding` (read that first: same structure,
same constants). Each slot the policy plans K = ``horizon_slots`` relative positions
r̆_1..r̆_K (2-D vectors) and minimises the sum of their weighted predicted PCRBs,

    C(r̆_1..r̆_K) = Σ_k α ([M̆_k]_11 + [M̆_k]_22) + (1 − α) ([M̆_k]_33 + [M̆_k]_44),

through the certainty-equivalent 4 × 4 recursion

    M̆_1 = (M_p⁻¹ + J(r̆_1, v̆_1))⁻¹,   M̆_{k+1} = ((G M̆_k Gᵀ + Q_s)⁻¹ + J(r̆_{k+1}, v̆_{k+1}))⁻¹

(:func:`uavisac.bounds.plane_recursion.plane_pcrb_recursion_step`, J of
:func:`uavisac.bounds.plane.plane_fisher_information`), v̆_k = (r̆_k − r̆_{k−1})/ΔT,
r̆_0 = r̂_{n−1}, then the terminal cost of the line: L = ``horizon_hold_slots`` slots holding
r̆_K (v̆ = 0), the first :data:`~uavisac.design.receding.HOLD_EXPLICIT` by the recursion, the
others at the value of the last. The object's velocity estimate, d = η − r̂_{n−1} = v_obj ΔT
per slot, is held over the horizon, so step k's feasible set is

    |r̆_k − r̆_{k−1} − d| <= v_max ΔT  (speed disc),   |r̆_k| <= x_c(H̆)  (QoS disc)

(step 1: the feasible set of (P1) in the plane, :mod:`uavisac.design.p1_plane`). A step
whose QoS disc is out of reach takes the point of its speed disc nearest to the QoS region
(``p1_plane.empty_set_fallback``), as every policy does.

Altitude: when climbing is allowed the plan holds the altitude of the closed-form policies
(H̆ = H_{n−1}, unless the feasible set is empty there: then the nearest feasible lower one;
``p1_plane._closed_form_altitude``, the altitude of ``right-above``) for all K slots;
v̆_z = (H̆ − H_{n−1})/ΔT in slot 1, 0 after. Choosing H̆ by the myopic solver would tie the
plan to that solver's step tolerance
(its compiled and NumPy runs stop ~1e-6 m apart), which would cost the engine = simulate
agreement to rounding.

Search (:func:`plan_receding_plane`), every plan feasible by construction:

1. candidate plans (:func:`rollout_plane`): approach the fixed-angle target
   x*·e (e: the bearing of r̂_{n−1}, as ``fixed-angle``) at the relative speeds
   ``receding.STEER_FRACTIONS`` of v_max (0: hold r̂_{n−1}); the myopic (P1) step of
   ``proposed`` (``p1_plane.solve_p1_plane``) then hold, if :data:`MYOPIC_CANDIDATE`;
   the ``fixed-angle`` plan (full speed to x*·e, then hold); hold for j = 1..K−1 slots,
   then full speed to x*·e;
2. the warm start: the previous slot's plan shifted by one slot (its last position held
   once more), each step re-projected onto this slot's feasible sets (the plan is carried
   across slots in the caller's ``plan`` buffer: the plane slot state, the real-time
   tracker);
3. the best of these is refined by coordinate descent on the 2-D displacements
   δ_i = r̆_i − r̆_{i−1} along e and e⟂ (a move of δ_i shifts the tail r̆_i..r̆_K; per
   coordinate a three-point parabola with a shrinking step, inside the line's intersection
   with the step's speed disc and every tail point's QoS disc), accepting only decreases;
4. the ``fixed-angle`` plan is kept unless the refined plan is cheaper by more than
   :data:`PLANE_STEER_PREFERENCE` (the line's safeguard against track loss,
   ``receding.STEER_PREFERENCE`` = 0.05; 0 in the plane, ``docs/results.md``).

The line's constant-UAV-velocity candidates have no plane counterpart here (a direction
would have to be chosen); the myopic candidate is off (:data:`MYOPIC_CANDIDATE`) and so are
the joint tail moves (:data:`JOINT_MOVES`), both measured not to pay (``docs/results.md``).

Measurements of the search (plans against a brute force, closed-loop ratios, cost per slot):
``docs/results.md`` and ``docs/benchmarks.md``, entry 2026-12-13.

Conditioning: the plan found is an ill-conditioned function of its inputs along flat
directions of the plan cost (a relative change of 1e-13 in η moved r̆_1 by up to 1e-7 m
on 200 random states, median 3e-12 m), so the engine and the NumPy ``simulate`` agree to
rounding only over the first slots (~1e-10 m after one slot, ~1e-7 m after a few); over
tens of slots near ties between plans flip and single traces part. The engine is
bit-identical across threads and chunk sizes, and its statistics are those of the same
model.

Kernels (``uavisac._jit.jitable``): they run in ``simulate``, the Monte Carlo engine, sweeps
and the real-time tracker.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.plane import plane_fisher_information
from uavisac.bounds.plane_recursion import plane_pcrb_recursion_step
from uavisac.design.p1_plane import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_DIR,
    DEFAULT_N_RING,
    DEFAULT_TOL_M,
    _bearing,
    _closed_form_altitude,
    empty_set_fallback,
    plane_qos_radius,
    project_feasible,
    solve_p1_plane,
)
from uavisac.design.receding import (
    HOLD_EXPLICIT,
    MAX_HORIZON,
    STEER_FRACTIONS,
    RecedingOps,
    best_shift,
    parabola_vertex,
    receding_planner,
)
from uavisac.sym4 import sym4_add, sym4_inverse

#: Length of the carried plan buffer: (x̆_k, y̆_k) pairs, x̆_1 = NaN for none.
PLAN_LEN = 2 * MAX_HORIZON
#: The ``fixed-angle`` plan is kept unless the best plan found is cheaper by more than this
#: fraction (the line's ``receding.STEER_PREFERENCE`` is 0.05).
PLANE_STEER_PREFERENCE = 0.0
#: Coordinate-descent passes over the plan (the line's ``receding.N_PASSES`` is 3).
PLANE_N_PASSES = 3
#: Whether the coordinate descent also turns and scales all the tail's offsets at once.
JOINT_MOVES = False
#: Whether the myopic (P1) step of ``proposed`` then hold is a candidate plan.
MYOPIC_CANDIDATE = False
#: Shift end points within SNAP · v_max ΔT of 0 are taken as 0 in the coordinate descent
#: (a boundary end point carries a rounding error of ~sqrt(1e-16) relative; see there).
SNAP = 1e-6


class RecedingPlanePlan(NamedTuple):
    """Result of :func:`plan_receding_plane`.

    Attributes
    ----------
    x_m, y_m : float
        First planned relative position r̆_1 (what the UAV flies), m.
    altitude_m : float
        Altitude H̆ of the plan, m.
    evaluations : int
        Plan-cost evaluations (the measured search cost; 0 for an empty feasible set).
    qos_ok : bool
        False when the QoS region was out of reach (r̆_1 is then the fallback point).
    cost : float
        Cost C of the plan chosen (NaN for an empty feasible set).
    """

    x_m: float
    y_m: float
    altitude_m: float
    evaluations: int
    qos_ok: bool
    cost: float


@jitable
def _plan_step(first, m, prior_info, x, y, x_prev, y_prev, h, vz, k):
    """Predicted MSE (Sym4) after the planned slot at r̆ = (x, y), v̆ = (r̆ − r̆_prev)/ΔT.

    ``first``: the slot right after the filter's prediction, with prior information
    ``prior_info``; else one recursion step from the planned posterior ``m``.
    """
    idt = 1.0 / k.slot_s
    j = plane_fisher_information(x, y, (x - x_prev) * idt, (y - y_prev) * idt, h, vz, k)
    if first:
        return sym4_inverse(sym4_add(prior_info, j))
    return plane_pcrb_recursion_step(m, j, k)


@jitable(inline="always")
def _weighted(m, alpha):
    """α (M_11 + M_22) + (1 − α)(M_33 + M_44)."""
    return alpha * (m.m00 + m.m11) + (1.0 - alpha) * (m.m22 + m.m33)


@jitable
def _suffix_cost(xs, ys, n, i, m, args):
    """Cost of slots i..n−1 of the plan (xs, ys) and of the terminal hold, from the planned
    posterior ``m`` after slot i − 1 (i = 0: from the prior; ``m`` unused)."""
    xhat, yhat, info, h, vz1, alpha, k, n_hold = args
    cost = 0.0
    xp = xhat if i == 0 else xs[i - 1]
    yp = yhat if i == 0 else ys[i - 1]
    for s in range(i, n):
        m = _plan_step(s == 0, m, info, xs[s], ys[s], xp, yp, h, vz1 if s == 0 else 0.0, k)
        cost += _weighted(m, alpha)
        xp = xs[s]
        yp = ys[s]
    n_hold = int(n_hold)
    if n_hold > 0:
        j = plane_fisher_information(xp, yp, 0.0, 0.0, h, 0.0, k)
        b = 0.0
        for _ in range(min(n_hold, HOLD_EXPLICIT)):
            m = plane_pcrb_recursion_step(m, j, k)
            b = _weighted(m, alpha)
            cost += b
        if n_hold > HOLD_EXPLICIT:
            cost += (n_hold - HOLD_EXPLICIT) * b
    return cost


@jitable
def plane_plan_cost(xs, ys, n, xhat, yhat, prior_info, h, vz, alpha, k, n_hold):
    """Cost C of a plane plan: the sum of its weighted predicted PCRBs (module docstring).

    Parameters
    ----------
    xs, ys : ndarray
        Planned relative positions r̆_1..r̆_n, m (the first ``n`` entries are read).
    n : int
        Planned slots K >= 1.
    xhat, yhat : float
        Position estimate r̂_{n−1} = r̆_0, m.
    prior_info : Sym4
        Prior information M_p⁻¹ of the first planned slot.
    h : float
        Altitude H̆ of the plan, m.
    vz : float
        Vertical speed of the first planned slot, m/s (0 after).
    alpha : float
        Weight α of the position bound.
    k : ModelConstants

    Returns
    -------
    cost : float
        Σ α tr M̆_pos + (1 − α) tr M̆_vel over the K + L slots (mixed m² and m²/s²).
    """
    return _suffix_cost(xs, ys, n, 0, prior_info,
                        (xhat, yhat, prior_info, h, vz, alpha, k, n_hold))


@jitable
def _toward(px, py, tx, ty, step):
    """The point from p toward t by at most ``step`` (t itself if nearer)."""
    dx = tx - px
    dy = ty - py
    dist = np.sqrt(dx * dx + dy * dy)
    if dist <= step:
        return tx, ty
    s = step / dist
    return px + dx * s, py + dy * s


@jitable
def project_step(px, py, cx, cy, w, rq, k):
    """Nearest point to p of a plan step's feasible set: the speed disc |q − c| <= w
    (c = r̆_{k−1} + d) and the QoS disc |q| <= rq; when the QoS disc is out of reach, the
    speed disc's point nearest to it (``p1_plane.empty_set_fallback``)."""
    if rq < np.inf and not np.sqrt(cx * cx + cy * cy) - w <= rq:
        return empty_set_fallback(cx, cy, k)
    return project_feasible(px, py, cx, cy, w, rq)


@jitable
def rollout_plane(xs, ys, i0, n, tx, ty, step_m, dx, dy, w, rq, k):
    """Fill steps i0 + 1 .. n − 1 of a plan from step i0: toward the target (tx, ty) by at
    most ``step_m`` per slot, each step projected onto its feasible set
    (:func:`project_step`, speed disc centred at r̆_{k−1} + d, d = (dx, dy)).
    ``step_m = 0`` holds the relative position; ``inf`` goes straight for the target."""
    for i in range(i0 + 1, n):
        px, py = _toward(xs[i - 1], ys[i - 1], tx, ty, step_m)
        xs[i], ys[i] = project_step(px, py, xs[i - 1] + dx, ys[i - 1] + dy, w, rq, k)


@jitable
def _line_disc(px, py, ux, uy, cx, cy, r):
    """Interval of t with |p + t u − c| <= r (|u| = 1); r = inf: the whole line."""
    if not r < np.inf:
        return -np.inf, np.inf
    ox = px - cx
    oy = py - cy
    b = ux * ox + uy * oy
    disc = b * b - (ox * ox + oy * oy - r * r)
    if disc < 0.0:
        disc = 0.0
    s = np.sqrt(disc)
    return -b - s, -b + s


@jitable
def _shift_interval(xs, ys, n, i, ux, uy, xhat, yhat, dx, dy, w, rq):
    """Shifts t of the plan's tail r̆_i..r̆_K by t u allowed by the speed disc of slot i
    (|r̆_i + t u − r̆_{i−1} − d| <= w; later slots keep their displacements) and the QoS
    disc of every tail point."""
    cx = (xhat if i == 0 else xs[i - 1]) + dx
    cy = (yhat if i == 0 else ys[i - 1]) + dy
    lo, hi = _line_disc(xs[i], ys[i], ux, uy, cx, cy, w)
    if rq < np.inf:
        for j in range(i, n):
            a, b = _line_disc(xs[j], ys[j], ux, uy, 0.0, 0.0, rq)
            lo = max(lo, a)
            hi = min(hi, b)
    return lo, hi


@jitable
def _keep_better(tx, ty, bx, by, n, best_cost, args):
    """Cost f of the plan (tx, ty); copied to (bx, by) if f < best_cost. (new best, f)."""
    f = _suffix_cost(tx, ty, n, 0, args[2], args)
    if f < best_cost:
        for i in range(n):
            bx[i] = tx[i]
            by[i] = ty[i]
        return f, f
    return best_cost, f


@jitable
def _shift(t, mode, vx, vy):
    """Tail shift of coordinate value t: mode 0 the line t (vx, vy); mode 1 the rotation of
    the offset (vx, vy) = δ_i − d by the angle t about the speed disc's centre."""
    if mode == 0:
        return t * vx, t * vy
    c = np.cos(t) - 1.0
    s = np.sin(t)
    return c * vx - s * vy, s * vx + c * vy


@jitable
def _trial_plan(bx, by, tx, ty, n, i, t, mode, vx, vy, rq, args):
    """Write into (tx, ty) the plan (bx, by) moved by the coordinate value t from slot i on:
    mode 0, 1 shift the tail r̆_i..r̆_K by :func:`_shift`; mode 2 rotates every tail offset
    δ_j − d (j >= i) by the angle t, mode 3 scales them by 1 + t (the tail's heading and
    speed). False if a moved point leaves the QoS disc (modes 1-3; mode 0's interval keeps
    it inside)."""
    xhat, yhat, _, _, _, _, k, _ = args
    for j in range(i):
        tx[j] = bx[j]
        ty[j] = by[j]
    if mode < 2:
        sx, sy = _shift(t, mode, vx, vy)
        for j in range(i, n):
            tx[j] = bx[j] + sx
            ty[j] = by[j] + sy
    else:
        dx = vx
        dy = vy
        c = np.cos(t) if mode == 2 else 1.0 + t
        s = np.sin(t) if mode == 2 else 0.0
        for j in range(i, n):
            ox = bx[j] - (xhat if j == 0 else bx[j - 1]) - dx
            oy = by[j] - (yhat if j == 0 else by[j - 1]) - dy
            tx[j] = (xhat if j == 0 else tx[j - 1]) + dx + c * ox - s * oy
            ty[j] = (yhat if j == 0 else ty[j - 1]) + dy + s * ox + c * oy
    if mode > 0 and rq < np.inf:
        for j in range(i, n):
            if tx[j] * tx[j] + ty[j] * ty[j] > rq * rq:
                return False
    return True


@jitable
def _shifted_cost(bx, by, tx, ty, n, i, t, mode, vx, vy, rq, pm, pc, args):
    """Cost of the plan (bx, by) moved by :func:`_trial_plan` (written into (tx, ty)), from
    the planned posterior ``pm`` after slot i − 1 and the cost ``pc`` of the slots before
    i; +inf if a moved point leaves the QoS disc."""
    if not _trial_plan(bx, by, tx, ty, n, i, t, mode, vx, vy, rq, args):
        return np.inf
    return pc + _suffix_cost(tx, ty, n, i, pm, args)


@jitable
def _coordinate(bx, by, tx, ty, n, i, mode, vx, vy, ta, tb, best_cost, rq, pm, pc, args):
    """One coordinate step: the costs at the ends ta < 0 < tb (either may be 0: not tried)
    and at the vertex of the parabola through them and t = 0; the plan moves to the best
    (only decreases). Returns (new best cost, evaluations)."""
    evals = 0
    fa = np.inf
    fb = np.inf
    if ta < 0.0:
        fa = _shifted_cost(bx, by, tx, ty, n, i, ta, mode, vx, vy, rq, pm, pc, args)
        evals += 1
    if tb > 0.0:
        fb = _shifted_cost(bx, by, tx, ty, n, i, tb, mode, vx, vy, rq, pm, pc, args)
        evals += 1
    tn, fn = best_shift(ta, fa, tb, fb, best_cost)
    if ta < 0.0 and tb > 0.0 and fa < np.inf and fb < np.inf:
        yv = parabola_vertex(ta, fa, best_cost, tb, fb)
        if yv == yv:
            fy = _shifted_cost(bx, by, tx, ty, n, i, yv, mode, vx, vy, rq, pm, pc, args)
            evals += 1
            if fy < fn:
                tn = yv
                fn = fy
    if tn != 0.0:
        _trial_plan(bx, by, tx, ty, n, i, tn, mode, vx, vy, rq, args)
        for j in range(i, n):
            bx[j] = tx[j]
            by[j] = ty[j]
    return fn, evals


class _PlaneSearch(NamedTuple):
    n: int
    w: float
    h: float
    rq: float
    dx: float
    dy: float
    ex: float
    ey: float
    tgx: float
    tgy: float
    eta_x: float
    eta_y: float
    xhat: float
    yhat: float
    h_prev: float
    prior_info: object
    alpha: float
    x_star: float
    vz1: float
    k: object
    args: object


@jitable
def _plane_setup(problem):
    eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, k, opts = problem
    n = int(opts.horizon_slots)
    w = k.max_speed_mps * k.slot_s
    h, feasible = _closed_form_altitude(eta_x, eta_y, h_prev, k)
    vz1 = (h - h_prev) / k.slot_s
    rq = plane_qos_radius(h, k)
    ex, ey = _bearing(xhat, yhat, eta_x, eta_y)
    args = (xhat, yhat, prior_info, h, vz1, alpha, k, opts.horizon_hold_slots)
    return feasible, _PlaneSearch(n, w, h, rq, eta_x - xhat, eta_y - yhat, ex, ey,
                                  x_star * ex, x_star * ey, eta_x, eta_y, xhat, yhat, h_prev,
                                  prior_info, alpha, x_star, vz1, k, args)


@jitable
def _plane_infeasible(sp, plan):
    plan[0] = np.nan
    px, py = empty_set_fallback(sp.eta_x, sp.eta_y, sp.k)
    return RecedingPlanePlan(px, py, sp.h, 0, False, np.nan)


@jitable
def _plane_buffers(sp):
    n = sp.n
    return np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)


@jitable
def _plane_candidates(sp, bufs):
    bx, by, tx, ty, sx, sy = bufs
    n, w, rq, dx, dy, tgx, tgy = sp.n, sp.w, sp.rq, sp.dx, sp.dy, sp.tgx, sp.tgy
    eta_x, eta_y, xhat, yhat, k, args = sp.eta_x, sp.eta_y, sp.xhat, sp.yhat, sp.k, sp.args
    evals = 0
    best_cost = np.inf
    # approach x*·e at relative speeds u (u = 0: hold)
    for frac in STEER_FRACTIONS:
        u = frac * w
        px, py = _toward(xhat, yhat, tgx, tgy, u)
        tx[0], ty[0] = project_step(px, py, eta_x, eta_y, w, rq, k)
        rollout_plane(tx, ty, 0, n, tgx, tgy, u, dx, dy, w, rq, k)
        best_cost, _ = _keep_better(tx, ty, bx, by, n, best_cost, args)
        evals += 1
    # the myopic (P1) step of ``proposed``, then hold
    if MYOPIC_CANDIDATE:
        s = solve_p1_plane(eta_x, eta_y, xhat, yhat, sp.h_prev, sp.prior_info, sp.alpha,
                           sp.x_star, np.nan, np.nan, DEFAULT_N_DIR, DEFAULT_N_RING,
                           DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
        tx[0], ty[0] = project_step(s.x_m, s.y_m, eta_x, eta_y, w, rq, k)
        rollout_plane(tx, ty, 0, n, tgx, tgy, 0.0, dx, dy, w, rq, k)
        best_cost, _ = _keep_better(tx, ty, bx, by, n, best_cost, args)
        evals += 1
    # the ``fixed-angle`` plan: full speed to x*·e and hold it (kept in sx, sy)
    sx[0], sy[0] = project_step(tgx, tgy, eta_x, eta_y, w, rq, k)
    rollout_plane(sx, sy, 0, n, tgx, tgy, np.inf, dx, dy, w, rq, k)
    best_cost, steer_cost = _keep_better(sx, sy, bx, by, n, best_cost, args)
    evals += 1
    # hold (as near as reachable) for j slots, then full speed to x*·e
    hx, hy = project_step(xhat, yhat, eta_x, eta_y, w, rq, k)
    for j in range(1, n):
        tx[0] = hx
        ty[0] = hy
        rollout_plane(tx, ty, 0, j, tgx, tgy, 0.0, dx, dy, w, rq, k)
        rollout_plane(tx, ty, j - 1, n, tgx, tgy, np.inf, dx, dy, w, rq, k)
        best_cost, _ = _keep_better(tx, ty, bx, by, n, best_cost, args)
        evals += 1
    return best_cost, steer_cost, 0.0, evals


@jitable
def _plane_warm_start(sp, bufs, plan, best_cost):
    # the previous plan shifted by one slot, re-projected step by step
    bx, by, tx, ty, _, _ = bufs
    n = sp.n
    evals = 0
    if plan[0] == plan[0]:
        for i in range(n):
            q = i + 1 if i + 1 < n else n - 1
            cx = (sp.xhat if i == 0 else tx[i - 1]) + sp.dx
            cy = (sp.yhat if i == 0 else ty[i - 1]) + sp.dy
            tx[i], ty[i] = project_step(plan[2 * q], plan[2 * q + 1], cx, cy, sp.w, sp.rq,
                                        sp.k)
        best_cost, _ = _keep_better(tx, ty, bx, by, n, best_cost, sp.args)
        evals += 1
    return best_cost, evals


@jitable
def _plane_prefix0(sp):
    return sp.prior_info, 0.0


@jitable
def _plane_coordinate(sp, bufs, i, step, best_cost, pre):
    # the displacement δ_i (a move shifts the tail r̆_i..r̆_K) radially (the line through
    # the speed disc's centre c_i = r̆_{i−1} + d) and around c_i (the angle of δ_i − d:
    # slides along the speed boundary, where a plan's steps often sit); the slots before i
    # are summarised by the planned posterior pm and its cost pc
    bx, by, tx, ty, _, _ = bufs
    n, w, rq, dx, dy, xhat, yhat = sp.n, sp.w, sp.rq, sp.dx, sp.dy, sp.xhat, sp.yhat
    args = sp.args
    pm, pc = pre
    snap = SNAP * w
    evals = 0
    cx = (xhat if i == 0 else bx[i - 1]) + dx
    cy = (yhat if i == 0 else by[i - 1]) + dy
    ox = bx[i] - cx
    oy = by[i] - cy
    r0 = np.sqrt(ox * ox + oy * oy)
    ux = sp.ex
    uy = sp.ey
    if r0 > snap:
        ux = ox / r0
        uy = oy / r0
    ta, tb = _shift_interval(bx, by, n, i, ux, uy, xhat, yhat, dx, dy, w, rq)
    ta = max(ta, -step)
    tb = min(tb, step)
    # end points within SNAP of 0 are 0 (an end point on a disc boundary is known only to
    # ~sqrt(rounding), which must not decide branches); a point outside a disc (a fallback
    # step) is left alone
    ok = True
    if ta > -snap:
        ok = ta <= snap
        ta = 0.0
    if tb < snap:
        ok = ok and tb >= -snap
        tb = 0.0
    if ok and tb > ta:
        best_cost, ev = _coordinate(bx, by, tx, ty, n, i, 0, ux, uy, ta, tb, best_cost, rq,
                                    pm, pc, args)
        evals += ev
    ox = bx[i] - cx
    oy = by[i] - cy
    r0 = np.sqrt(ox * ox + oy * oy)
    if r0 > snap and ok:
        ang = min(step / r0, np.pi)
        best_cost, ev = _coordinate(bx, by, tx, ty, n, i, 1, ox, oy, -ang, ang, best_cost, rq,
                                    pm, pc, args)
        evals += ev
    if JOINT_MOVES and ok:
        # the tail's heading and speed: rotate / scale every offset δ_j − d, j >= i
        top = 0.0
        for j in range(i, n):
            qx = bx[j] - (xhat if j == 0 else bx[j - 1]) - dx
            qy = by[j] - (yhat if j == 0 else by[j - 1]) - dy
            top = max(top, np.sqrt(qx * qx + qy * qy))
        if top > snap:
            ang = min(step / top, np.pi)
            best_cost, ev = _coordinate(bx, by, tx, ty, n, i, 2, dx, dy, -ang, ang,
                                        best_cost, rq, pm, pc, args)
            evals += ev
            sa = max(-1.0, -step / top)
            sb = min(w / top - 1.0, step / top)
            if sb < snap / top:
                sb = 0.0
            best_cost, ev = _coordinate(bx, by, tx, ty, n, i, 3, dx, dy, sa, sb, best_cost,
                                        rq, pm, pc, args)
            evals += ev
    return best_cost, evals


@jitable
def _plane_advance(sp, bufs, i, pre):
    bx, by = bufs[0], bufs[1]
    pm, pc = pre
    xp = sp.xhat if i == 0 else bx[i - 1]
    yp = sp.yhat if i == 0 else by[i - 1]
    pm = _plan_step(i == 0, pm, sp.prior_info, bx[i], by[i], xp, yp, sp.h,
                    sp.vz1 if i == 0 else 0.0, sp.k)
    pc += _weighted(pm, sp.alpha)
    return pm, pc


@jitable
def _plane_finish(sp, bufs, plan, best_cost, steer_cost, steer, evals):
    # the fixed-angle plan unless the best is cheaper by more than STEER_PREFERENCE
    bx, by, _, _, sx, sy = bufs
    n = sp.n
    cost = best_cost
    if steer_cost <= best_cost * (1.0 + PLANE_STEER_PREFERENCE):
        cost = steer_cost
        for i in range(n):
            bx[i] = sx[i]
            by[i] = sy[i]
    for i in range(n):
        plan[2 * i] = bx[i]
        plan[2 * i + 1] = by[i]
    return RecedingPlanePlan(bx[0], by[0], sp.h, evals, True, cost)


#: The plane's operations of the receding-horizon search (``receding.receding_planner``).
PLANE_RECEDING = RecedingOps(_plane_setup, _plane_infeasible, _plane_buffers,
                             _plane_candidates, _plane_warm_start, _plane_prefix0,
                             _plane_coordinate, _plane_advance, _plane_finish, PLANE_N_PASSES)
_plane_search = receding_planner(PLANE_RECEDING, "plane")


@jitable
def plan_receding_plane(eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, plan, k,
                        opts):
    """The best K-slot plane plan found (module docstring); its first step is flown: the
    receding-horizon search (``receding.receding_planner``) with the plane's operations
    :data:`PLANE_RECEDING`.

    Parameters
    ----------
    eta_x, eta_y : float
        η_{n−1} = r̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT, m.
    xhat, yhat : float
        Position estimate r̂_{n−1}, m.
    h_prev : float
        Altitude H_{n−1}, m.
    prior_info : Sym4
        Prior information M_p⁻¹ (positive definite).
    alpha : float
        Weight α.
    x_star : float
        The line geometry's x* of (SP1) >= 0, m (the target distance of the steering plans).
    plan : ndarray, shape (>= 2 K,)
        The previous slot's plan as (x̆_k, y̆_k) pairs (``plan[0]`` NaN: none), the warm
        start; overwritten with the plan chosen (``plan[0]`` = NaN when the feasible set is
        empty).
    k : ModelConstants
    opts : RecedingOptions
        K = ``opts.horizon_slots``, L = ``opts.horizon_hold_slots``
        (``design.receding.RecedingOptions``).

    Returns
    -------
    RecedingPlanePlan
    """
    return _plane_search((eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, k,
                          opts), plan)


__all__ = ["MYOPIC_CANDIDATE", "PLANE_RECEDING", "PLAN_LEN", "RecedingPlanePlan",
           "plan_receding_plane", "plane_plan_cost", "project_step",
           "rollout_plane"]
