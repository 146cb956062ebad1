"""Receding-horizon trajectory design (issue 9): plan K slots, fly the first.

(P1) is myopic: it minimises the next slot's predicted PCRB only, and moving toward a better
geometry costs velocity information in that very slot (the Doppler row ζ ∝ v̆ of eq.
``formu::Hne``), so the paper's design may never get there (errata E21). The
``receding-horizon`` policy plans the next K = ``horizon_slots`` relative positions
x̆_1..x̆_K and minimises the sum of their weighted predicted PCRBs,

    C(x̆_1..x̆_K) = Σ_k α [M̆_k]_11 + (1 − α) [M̆_k]_22,

with the certainty-equivalent recursion (no future measurement noise; the predicted MSE is
carried as the next slot's posterior)

    M̆_1 = (Mp⁻¹ + J(x̆_1, v̆_1))⁻¹,   M̆_{k+1} = ((G M̆_k Gᵀ + Q_s)⁻¹ + J(x̆_{k+1}, v̆_{k+1}))⁻¹

(``uavisac.bounds.pcrb.pcrb_recursion_step``), v̆_k = (x̆_k − x̆_{k−1})/ΔT, x̆_0 = x̂_{n−1}.
The object's velocity estimate v_obj = (η − x̂_{n−1})/ΔT is held over the horizon, so the
UAV's speed limit and the QoS constraint of step k read

    |x̆_k − x̆_{k−1} − v_obj ΔT| <= v_max ΔT,   |x̆_k| <= x_c

(step 1: the feasible interval of (P1.k)). The UAV flies x̆_1; the next slot plans again.
The only geometry-specific part is the Fisher information J(x̆, v̆)
(``uavisac.bounds.pcrb.fisher_information``), called in :func:`plan_cost`.

Search (:func:`plan_receding`), every plan feasible by construction:

1. candidate plans (:func:`rollout`): approach the SP1 target ±x* (side sign(η)) at the
   relative speeds :data:`STEER_FRACTIONS` of v_max and hold it when reached (0: hold the
   current relative position); the myopic (P1) step of ``proposed`` then hold; the UAV at
   constant velocities f v_max (:data:`UAV_SPEED_FRACTIONS`); hold for j = 0..K−1 slots,
   then full UAV speed to ±x* and hold it (j = 0 is what ``fixed-angle`` flies);
2. the best candidate is refined by coordinate descent on the relative displacements
   δ_i = x̆_i − x̆_{i−1}, whose speed limits form a box (:data:`N_PASSES` passes; a move of
   δ_i shifts the tail x̆_i..x̆_K; per coordinate a three-point parabola with a shrinking
   step, within the box and the QoS radius), accepting only decreases;
   Before the refinement, the warm start: the previous slot's plan (carried by the caller in
   ``plan``) shifted by one slot, its last position held, each step moved to the nearest
   point of its (P1.k) interval;
3. the ``fixed-angle`` plan of 1 is kept unless the refined plan is cheaper by more than
   :data:`STEER_PREFERENCE` (a safeguard against track loss, see there). The plan flown is
   written back to ``plan`` for the next slot's warm start.

Kernels (``uavisac._jit.jitable``): they run in ``simulate``, the Monte Carlo engine, sweeps
and the real-time tracker.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.pcrb import fisher_information, pcrb_recursion_step
from uavisac.design.p1 import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_GRID,
    DEFAULT_TOL_M,
    feasible_interval,
    solve_p1_global,
)
from uavisac.design.p1 import nearest_point as _nearest
from uavisac.estimation.ekf import inverse_2x2
from uavisac.params import PARAM_SPECS

#: Longest plan (the upper bound of ``horizon_slots``): the length of the carried plan.
MAX_HORIZON = int(PARAM_SPECS["horizon_slots"].hi)


class RecedingOptions(NamedTuple):
    """Options of the ``receding-horizon`` policies (line and plane), from the parameters of
    the same names (``SystemParams.horizon_slots``, ``SystemParams.horizon_hold_slots``).

    Attributes
    ----------
    horizon_slots : float
        K, the planned slots (an integer value).
    horizon_hold_slots : float
        L, the slots of the terminal hold (an integer value).
    """

    horizon_slots: float
    horizon_hold_slots: float


def receding_options(params) -> RecedingOptions:
    """The :class:`RecedingOptions` of a run with ``params`` (a ``SystemParams``)."""
    return RecedingOptions(float(params.horizon_slots), float(params.horizon_hold_slots))


#: Relative speeds |v̆| of the slow-approach candidate plans, as fractions of v_max (0 = hold).
STEER_FRACTIONS = (0.0, 0.05, 0.15, 0.4)
#: UAV velocities f v_max of the constant-velocity candidate plans (0: hover, ±1: full
#: speed either way).
UAV_SPEED_FRACTIONS = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: The plan that steers to ±x* at full speed and holds it (what ``fixed-angle`` flies) is
#: kept unless the best plan found is cheaper by more than this fraction: plans that gain
#: their predicted position information from the Doppler term ζ ∝ v̆ near x̆ = 0 lose track
#: in some trials (docs/errata.md E24), and a few per cent of predicted cost is not worth it.
STEER_PREFERENCE = 0.05
#: Coordinate-descent passes over the plan.
N_PASSES = 3
#: First coordinate step as a fraction of v_max ΔT; divided by :data:`STEP_SHRINK` per pass.
FIRST_STEP = 1.0
STEP_SHRINK = 4.0


#: Held slots of the terminal cost computed by the recursion; the remaining L − this are
#: valued at the last one (the recursion at a held position converges within a few slots).
HOLD_EXPLICIT = 3


@jitable
def _plan_step(first, m11, m12, m22, r11, r12, r22, x, x_prev, k):
    """Predicted MSE after the planned slot at x̆ = x (v̆ = (x − x_prev)/ΔT).

    ``first``: the slot right after the filter's prediction, with prior information
    (r11, r12, r22); else one PCRB recursion step from the planned posterior (m11, m12, m22).
    """
    j11, j12, j22 = fisher_information(x, (x - x_prev) / k.slot_s, k)
    if first:
        return inverse_2x2(r11 + j11, r12 + j12, r22 + j22)
    return pcrb_recursion_step(m11, m12, m22, j11, j12, j22, k)


@jitable
def _suffix_cost(xs, n, i, m11, m12, m22, r11, r12, r22, xhat_prev, alpha, k, n_hold):
    """Cost of slots i..n−1 of the plan and of the terminal hold, from the planned posterior
    (m11, m12, m22) after slot i − 1 (i = 0: from the prior information (r11, r12, r22))."""
    beta = 1.0 - alpha
    cost = 0.0
    x_prev = xhat_prev if i == 0 else xs[i - 1]
    for s in range(i, n):
        x = xs[s]
        m11, m12, m22 = _plan_step(s == 0, m11, m12, m22, r11, r12, r22, x, x_prev, k)
        cost += alpha * m11 + beta * m22
        x_prev = x
    n_hold = int(n_hold)
    if n_hold > 0:
        j11, j12, j22 = fisher_information(x_prev, 0.0, k)
        b = 0.0
        for _ in range(min(n_hold, HOLD_EXPLICIT)):
            m11, m12, m22 = pcrb_recursion_step(m11, m12, m22, j11, j12, j22, k)
            b = alpha * m11 + beta * m22
            cost += b
        if n_hold > HOLD_EXPLICIT:
            cost += (n_hold - HOLD_EXPLICIT) * b
    return cost


@jitable
def plan_cost(xs, n, xhat_prev, r11, r12, r22, alpha, k, n_hold):
    """Cost of a plan: the sum of its weighted predicted PCRBs (certainty equivalent).

    The K = ``n`` planned slots, then a terminal cost: L = ``n_hold`` (``horizon_hold_slots``) slots
    holding x̆_K (v̆ = 0), the first :data:`HOLD_EXPLICIT` by the recursion, the others at
    the value of the last of them.

    Parameters
    ----------
    xs : ndarray
        Planned relative positions x̆_1..x̆_n, m (only the first ``n`` entries are read).
    n : int
        Planned slots K >= 1.
    xhat_prev : float
        Position estimate x̂_{n−1} = x̆_0, m.
    r11, r12, r22 : float
        Prior information Mp⁻¹ of the first planned slot.
    alpha : float
        Weight α of the position bound.
    k : ModelConstants

    Returns
    -------
    cost : float
        Σ α [M̆_k]_11 + (1 − α) [M̆_k]_22 over the K + L slots (mixed m² and m²/s²).
    """
    return _suffix_cost(xs, n, 0, 0.0, 0.0, 0.0, r11, r12, r22, xhat_prev, alpha, k, n_hold)


@jitable
def rollout(xs, n, x1, target, step_m, d_m, k):
    """Plan from the first step ``x1``, then toward ``target`` by at most ``step_m`` per slot.

    Step k is the point nearest to x̆_{k−1} + clip(target − x̆_{k−1}, ±step_m) in the (P1.k)
    interval of η = x̆_{k−1} + v_obj ΔT (``design.p1.feasible_interval``; an empty one gives
    its point nearest to the QoS region). ``step_m = 0`` holds the relative position.
    ``d_m`` = v_obj ΔT, m.
    """
    xs[0] = x1
    for i in range(1, n):
        prev = xs[i - 1]
        lo, hi, _ = feasible_interval(prev + d_m, k)
        xs[i] = _nearest(prev + _nearest(target - prev, -step_m, step_m), lo, hi)


@jitable
def _shift_interval(xs, n, i, xhat_prev, d_m, k):
    """Shifts t of the plan's tail x̆_i..x̆_K allowed by the speed limit of slot i and the QoS.

    Shifting the tail changes only the relative displacement of slot i,
    δ_i = x̆_i − x̆_{i−1} ∈ [v_obj ΔT − v_max ΔT, v_obj ΔT + v_max ΔT]; the later slots keep
    theirs. Every shifted position must stay in [−x_c, x_c].
    """
    w = k.max_speed_mps * k.slot_s
    xc = k.qos_radius_m
    delta = xs[i] - (xhat_prev if i == 0 else xs[i - 1])
    lo = d_m - w - delta
    hi = d_m + w - delta
    if xc < np.inf:
        top = xs[i]
        bot = xs[i]
        for j in range(i + 1, n):
            top = max(top, xs[j])
            bot = min(bot, xs[j])
        lo = max(lo, -xc - bot)
        hi = min(hi, xc - top)
    return lo, hi


@jitable(inline="always")
def parabola_vertex(ta, fa, f0, tb, fb):
    """Vertex of the parabola through (ta, fa), (0, f0), (tb, fb), ta < 0 < tb: the trial
    shift of the coordinate descent (both geometries); NaN when it is not inside (ta, tb) or
    is 0."""
    ga = (f0 - fb) * (-ta)
    gb = (f0 - fa) * (-tb)
    den = ga - gb
    if den != 0.0:
        y = 0.5 * (ta * ga - tb * gb) / den
        if y > ta and y < tb and y != 0.0:
            return y
    return np.nan


@jitable
def best_shift(ta, fa, tb, fb, f0):
    """The best of the shifts 0 (cost f0), ta (fa) and tb (fb) of the coordinate descent
    (both geometries; ties keep the earlier): (shift, cost)."""
    tn = 0.0
    fn = f0
    if fa < fn:
        tn = ta
        fn = fa
    if fb < fn:
        tn = tb
        fn = fb
    return tn, fn


@jitable
def _keep_better(trial, best, n, best_cost, args):
    """Cost f of the plan ``trial``; copied to ``best`` if f < best_cost. (new best, f)."""
    xhat_prev, r11, r12, r22, alpha, k, n_hold = args
    f = plan_cost(trial, n, xhat_prev, r11, r12, r22, alpha, k, n_hold)
    if f < best_cost:
        for i in range(n):
            best[i] = trial[i]
        return f, f
    return best_cost, f


@jitable
def _shifted_cost(best, trial, n, t, prefix, args):
    """Cost of ``best`` with its tail x̆_i..x̆_K shifted by t (written into ``trial``), from
    the planned posterior after slot i − 1 and the cost of the slots before i (``prefix``)."""
    i, p11, p12, p22, pc = prefix
    xhat_prev, r11, r12, r22, alpha, k, n_hold = args
    for j in range(i):
        trial[j] = best[j]
    for j in range(i, n):
        trial[j] = best[j] + t
    return pc + _suffix_cost(trial, n, i, p11, p12, p22, r11, r12, r22, xhat_prev, alpha, k,
                             n_hold)


class RecedingOps(NamedTuple):
    """A geometry's operations of the receding-horizon search (:func:`receding_planner`).

    Each is a kernel; ``sp`` is the geometry's search problem (a named tuple made by
    ``setup``, with at least ``n`` = K and ``w`` = v_max ΔT), ``bufs`` its plan buffers,
    ``pre`` the planned posterior and cost of the slots before the current one.

    Attributes
    ----------
    setup : kernel
        ``setup(problem) -> (feasible, sp)``.
    infeasible : kernel
        ``infeasible(sp, plan) -> result`` when the first step's feasible set is empty.
    buffers : kernel
        ``buffers(sp) -> bufs``: the best, trial (and kept) plans.
    candidates : kernel
        ``candidates(sp, bufs) -> (best_cost, steer_cost, steer, evaluations)``: the
        candidate plans of step 1 (``steer``: what ``finish`` needs of the fixed-angle plan).
    warm_start : kernel
        ``warm_start(sp, bufs, plan, best_cost) -> (best_cost, evaluations)``: the carried
        plan shifted by one slot.
    prefix0 : kernel
        ``prefix0(sp) -> pre`` before slot 1.
    coordinate : kernel
        ``coordinate(sp, bufs, i, step, best_cost, pre) -> (best_cost, evaluations)``: the
        coordinate moves of slot i with the step bound ``step`` (m).
    advance : kernel
        ``advance(sp, bufs, i, pre) -> pre`` past slot i of the best plan.
    finish : kernel
        ``finish(sp, bufs, plan, best_cost, steer_cost, steer, evaluations) -> result``: the
        fixed-angle safeguard, the plan written back, the result.
    n_passes : int
        Coordinate-descent passes.
    """

    setup: object
    infeasible: object
    buffers: object
    candidates: object
    warm_start: object
    prefix0: object
    coordinate: object
    advance: object
    finish: object
    n_passes: int


def receding_planner(ops: RecedingOps, name: str):
    """The receding-horizon search over a geometry's operations ``ops``: one planner for
    every geometry (the module docstring's steps; the line's and the plane's operations
    are :data:`LINE_RECEDING` and ``receding_plane.PLANE_RECEDING``).

    Returns a kernel ``search(problem, plan)``: ``problem`` is the tuple ``ops.setup``
    reads, ``plan`` the carried plan buffer (None: no warm start, nothing written).
    """
    setup = ops.setup
    infeasible = ops.infeasible
    buffers = ops.buffers
    candidates = ops.candidates
    warm_start = ops.warm_start
    prefix0 = ops.prefix0
    coordinate = ops.coordinate
    advance = ops.advance
    finish = ops.finish
    n_passes = int(ops.n_passes)

    def search(problem, plan):
        feasible, sp = setup(problem)
        if not feasible:
            return infeasible(sp, plan)
        bufs = buffers(sp)
        # 1. candidate plans; 2. the warm start
        best_cost, steer_cost, steer, evals = candidates(sp, bufs)
        best_cost, ev = warm_start(sp, bufs, plan, best_cost)
        evals += ev
        # 3. coordinate descent, slot by slot, with a shrinking step
        step = FIRST_STEP * sp.w
        for _ in range(n_passes):
            pre = prefix0(sp)
            for i in range(sp.n):
                best_cost, ev = coordinate(sp, bufs, i, step, best_cost, pre)
                evals += ev
                pre = advance(sp, bufs, i, pre)
            step /= STEP_SHRINK
        # 4. the fixed-angle safeguard, the plan written back
        return finish(sp, bufs, plan, best_cost, steer_cost, steer, evals)

    search.__name__ = search.__qualname__ = f"receding_search_{name}"
    return jitable(search)


# -------------------------------------------------------------- the line's operations
class _LineSearch(NamedTuple):
    n: int
    w: float
    d: float
    lo: float
    hi: float
    target: float
    eta: float
    xhat_prev: float
    r11: float
    r12: float
    r22: float
    alpha: float
    k: object
    args: object


@jitable
def _line_setup(problem):
    eta, xhat_prev, r11, r12, r22, alpha, x_star, k, opts = problem
    lo, hi, _ = feasible_interval(eta, k)
    args = (xhat_prev, r11, r12, r22, alpha, k, opts.horizon_hold_slots)
    return True, _LineSearch(int(opts.horizon_slots), k.max_speed_mps * k.slot_s,
                             eta - xhat_prev, lo, hi, x_star if eta >= 0.0 else -x_star, eta,
                             xhat_prev, r11, r12, r22, alpha, k, args)


@jitable
def _line_infeasible(sp, plan):
    return np.nan, 0, np.nan  # never: the line's caller handles an empty first interval


@jitable
def _line_buffers(sp):
    return np.empty(sp.n), np.empty(sp.n)


@jitable
def _line_candidates(sp, bufs):
    best, trial = bufs
    n, w, d, lo, hi, target = sp.n, sp.w, sp.d, sp.lo, sp.hi, sp.target
    xhat_prev, k, args = sp.xhat_prev, sp.k, sp.args
    # candidates: approach ±x* at relative speeds u (u = 0: hold)
    best_cost = np.inf
    for frac in STEER_FRACTIONS:
        u = frac * w
        rollout(trial, n, _nearest(xhat_prev + _nearest(target - xhat_prev, -u, u), lo, hi),
                target, u, d, k)
        best_cost, _ = _keep_better(trial, best, n, best_cost, args)
    # the myopic (P1) step of ``proposed``, then hold
    x1, _, _ = solve_p1_global(sp.eta, xhat_prev, sp.r11, sp.r12, sp.r22, sp.alpha,
                               DEFAULT_N_GRID, DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
    rollout(trial, n, x1, x1, 0.0, d, k)
    best_cost, _ = _keep_better(trial, best, n, best_cost, args)
    # the UAV at constant velocities f v_max: relative displacement δ = v_obj ΔT − f v_max ΔT
    for frac in UAV_SPEED_FRACTIONS:
        delta = d - frac * w
        x1 = _nearest(xhat_prev + delta, lo, hi)
        far = np.inf if delta > 0.0 else -np.inf
        rollout(trial, n, x1, far if delta != 0.0 else x1, abs(delta), d, k)
        best_cost, _ = _keep_better(trial, best, n, best_cost, args)
    # full UAV speed to ±x* and hold it (the ``fixed-angle`` plan), and the same after
    # holding (as near as reachable) for j = 1 .. K − 1 slots
    rollout(trial, n, _nearest(target, lo, hi), target, np.inf, d, k)
    steer_x1 = trial[0]
    best_cost, steer_cost = _keep_better(trial, best, n, best_cost, args)
    for j in range(1, n):
        rollout(trial, n, _nearest(xhat_prev, lo, hi), xhat_prev, 0.0, d, k)
        rollout(trial[j - 1:], n - j + 1, trial[j - 1], target, np.inf, d, k)
        best_cost, _ = _keep_better(trial, best, n, best_cost, args)
    evals = len(STEER_FRACTIONS) + len(UAV_SPEED_FRACTIONS) + 1 + n
    return best_cost, steer_cost, steer_x1, evals


@jitable
def _line_warm_start(sp, bufs, plan, best_cost):
    # the previous plan shifted by one slot (its last position held), each step moved to
    # the nearest point of its interval
    best, trial = bufs
    n = sp.n
    evals = 0
    if plan is not None:
        if plan[0] == plan[0]:
            prev = sp.xhat_prev
            for i in range(n):
                lo_i, hi_i, _ = feasible_interval(prev + sp.d, sp.k)
                trial[i] = _nearest(plan[min(i + 1, n - 1)], lo_i, hi_i)
                prev = trial[i]
            best_cost, _ = _keep_better(trial, best, n, best_cost, sp.args)
            evals += 1
    return best_cost, evals


@jitable
def _line_prefix0(sp):
    return 0.0, 0.0, 0.0, 0.0


@jitable
def _line_coordinate(sp, bufs, i, step, best_cost, pre):
    # a move of δ_i shifts the tail x̆_i..x̆_K, three-point parabola; the slots before i
    # are summarised by the planned posterior (p11, p12, p22) after slot i − 1 and their
    # cost pc
    best, trial = bufs
    n = sp.n
    p11, p12, p22, pc = pre
    evals = 0
    ta, tb = _shift_interval(best, n, i, sp.xhat_prev, sp.d, sp.k)
    ta = max(ta, -step)
    tb = min(tb, step)
    if tb > ta:
        prefix = (i, p11, p12, p22, pc)
        fa = _shifted_cost(best, trial, n, ta, prefix, sp.args)
        fb = _shifted_cost(best, trial, n, tb, prefix, sp.args)
        evals += 2
        tn, fn = best_shift(ta, fa, tb, fb, best_cost)
        if ta < 0.0 and tb > 0.0:
            y = parabola_vertex(ta, fa, best_cost, tb, fb)
            if y == y:
                fy = _shifted_cost(best, trial, n, y, prefix, sp.args)
                evals += 1
                if fy < fn:
                    tn = y
                    fn = fy
        if tn != 0.0:
            for j in range(i, n):
                best[j] += tn
        best_cost = fn
    return best_cost, evals


@jitable
def _line_advance(sp, bufs, i, pre):
    best = bufs[0]
    p11, p12, p22, pc = pre
    x_prev = sp.xhat_prev if i == 0 else best[i - 1]
    p11, p12, p22 = _plan_step(i == 0, p11, p12, p22, sp.r11, sp.r12, sp.r22, best[i], x_prev,
                               sp.k)
    pc += sp.alpha * p11 + (1.0 - sp.alpha) * p22
    return p11, p12, p22, pc


@jitable
def _line_finish(sp, bufs, plan, best_cost, steer_cost, steer_x1, evals):
    best = bufs[0]
    n = sp.n
    if steer_cost <= best_cost * (1.0 + STEER_PREFERENCE):
        if plan is not None:
            rollout(plan, n, _nearest(sp.target, sp.lo, sp.hi), sp.target, np.inf, sp.d, sp.k)
        return steer_x1, evals, steer_cost
    if plan is not None:
        for i in range(n):
            plan[i] = best[i]
    return best[0], evals, best_cost


#: The line's operations of the receding-horizon search.
LINE_RECEDING = RecedingOps(_line_setup, _line_infeasible, _line_buffers, _line_candidates,
                            _line_warm_start, _line_prefix0, _line_coordinate, _line_advance,
                            _line_finish, N_PASSES)
_line_search = receding_planner(LINE_RECEDING, "line")


@jitable
def plan_receding(eta, xhat_prev, r11, r12, r22, alpha, x_star, k, plan, opts):
    """First step x̆_1 of the best K-slot plan found (see the module docstring): the
    receding-horizon search (:func:`receding_planner`) with the line's operations.

    Parameters
    ----------
    eta : float
        η_{n−1} = x̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT, m.
    xhat_prev : float
        Position estimate x̂_{n−1}, m.
    r11, r12, r22 : float
        Prior information Mp⁻¹ (positive definite).
    alpha : float
        Weight α.
    x_star : float
        SP1 optimum x* >= 0, m (target of the steering candidates, on the side sign(η)).
    k : ModelConstants
    plan : ndarray, shape (>= K,) or None
        The carried plan x̆_1..x̆_K of the previous slot (warm start; ``plan[0]`` NaN: none),
        overwritten with the plan flown now. None: no warm start, nothing written.
    opts : RecedingOptions
        K = ``opts.horizon_slots``, L = ``opts.horizon_hold_slots``.

    Returns
    -------
    x_design : float
        x̆_1, m (the caller handles an empty first interval).
    evaluations : int
        Plan-cost evaluations (the measured search cost).
    cost : float
        Cost of the plan found.
    """
    return _line_search((eta, xhat_prev, r11, r12, r22, alpha, x_star, k, opts), plan)
