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

1. candidate plans: a first step from {the (P1) optimum of ``proposed``, x̆_1 = x̂_{n−1}
   (v̆ = 0), the point nearest to the SP1 target ±x*, :data:`N_FIRST_GRID` uniform points of
   the first interval}, each followed either by holding that relative position or by steering
   to ±x* at full speed (:func:`rollout`): hold, approach, steer at full speed, the myopic
   step then hold, ...;
2. the best candidate is refined by coordinate descent (:data:`N_PASSES` passes; per
   coordinate a three-point parabola inside the interval allowed by its neighbours, with a
   shrinking step), accepting only decreases.

Kernels (``uavisac._jit.jitable``): they run in ``simulate``, the Monte Carlo engine, sweeps
and the real-time tracker.
"""

from __future__ import annotations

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
from uavisac.estimation.ekf import inverse_2x2

#: Relative steering speeds of the candidate plans, as fractions of v_max (0 = hold).
STEER_FRACTIONS = (0.0, 0.05, 0.15, 0.4, 1.0)
#: Coordinate-descent passes over the plan.
N_PASSES = 2
#: First coordinate step as a fraction of v_max ΔT; divided by :data:`STEP_SHRINK` per pass.
FIRST_STEP = 0.25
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
def _suffix_cost(xs, n, i, m11, m12, m22, r11, r12, r22, xhat_prev, alpha, k):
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
    n_hold = int(k.horizon_hold_slots)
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
def plan_cost(xs, n, xhat_prev, r11, r12, r22, alpha, k):
    """Cost of a plan: the sum of its weighted predicted PCRBs (certainty equivalent).

    The K = ``n`` planned slots, then a terminal cost: L = ``k.horizon_hold_slots`` slots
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
    return _suffix_cost(xs, n, 0, 0.0, 0.0, 0.0, r11, r12, r22, xhat_prev, alpha, k)


@jitable
def _nearest(target, lo, hi):
    if target < lo:
        return lo
    if target > hi:
        return hi
    return target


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
def _coordinate_interval(xs, n, i, xhat_prev, d_m, k):
    """Interval of x̆_i allowed by the speed limits towards both neighbours and the QoS."""
    w = k.max_speed_mps * k.slot_s
    xc = k.qos_radius_m
    prev = xhat_prev if i == 0 else xs[i - 1]
    lo = prev + d_m - w
    hi = prev + d_m + w
    if i + 1 < n:
        lo = max(lo, xs[i + 1] - d_m - w)
        hi = min(hi, xs[i + 1] - d_m + w)
    lo = max(lo, -xc)
    hi = min(hi, xc)
    return lo, hi


@jitable
def plan_receding(eta, xhat_prev, r11, r12, r22, alpha, x_star, k):
    """First step x̆_1 of the best K-slot plan found (see the module docstring).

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
        ``k.horizon_slots`` = K, ``k.horizon_hold_slots`` = L.

    Returns
    -------
    x_design : float
        x̆_1, m (the caller handles an empty first interval).
    evaluations : int
        Plan-cost evaluations (the measured search cost).
    cost : float
        Cost of the plan found.
    """
    n = int(k.horizon_slots)
    w = k.max_speed_mps * k.slot_s
    d = eta - xhat_prev
    lo, hi, _ = feasible_interval(eta, k)
    target = x_star if eta >= 0.0 else -x_star
    best = np.empty(n)
    trial = np.empty(n)
    best_cost = np.inf
    evals = 0
    # candidates: steer toward ±x* at a fraction of full speed (0: hold), and the myopic
    # (P1) first step then hold
    n_cand = len(STEER_FRACTIONS) + 1
    for c in range(n_cand):
        if c < n_cand - 1:
            u = STEER_FRACTIONS[c] * w
            x1 = _nearest(xhat_prev + _nearest(target - xhat_prev, -u, u), lo, hi)
            rollout(trial, n, x1, target, u, d, k)
        else:
            x1, _, _ = solve_p1_global(eta, xhat_prev, r11, r12, r22, alpha, DEFAULT_N_GRID,
                                       DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
            rollout(trial, n, x1, x1, 0.0, d, k)
        f = plan_cost(trial, n, xhat_prev, r11, r12, r22, alpha, k)
        evals += 1
        if f < best_cost:
            best_cost = f
            for i in range(n):
                best[i] = trial[i]
    # coordinate descent with three-point parabolas; slots before i are summarised by the
    # planned posterior (p11, p12, p22) after slot i − 1 and their cost pc
    beta = 1.0 - alpha
    step = FIRST_STEP * w
    for _ in range(N_PASSES):
        p11 = 0.0
        p12 = 0.0
        p22 = 0.0
        pc = 0.0
        for i in range(n):
            a, b = _coordinate_interval(best, n, i, xhat_prev, d, k)
            x0 = best[i]
            if b > a:
                xa = max(a, x0 - step)
                xb = min(b, x0 + step)
                for j in range(i, n):
                    trial[j] = best[j]
                trial[i] = xa
                fa = pc + _suffix_cost(trial, n, i, p11, p12, p22, r11, r12, r22, xhat_prev,
                                       alpha, k)
                trial[i] = xb
                fb = pc + _suffix_cost(trial, n, i, p11, p12, p22, r11, r12, r22, xhat_prev,
                                       alpha, k)
                evals += 2
                xn = x0
                fn = best_cost
                if fa < fn:
                    xn = xa
                    fn = fa
                if fb < fn:
                    xn = xb
                    fn = fb
                # vertex of the parabola through (xa, fa), (x0, f0), (xb, fb)
                da = x0 - xa
                db = x0 - xb
                ga = (best_cost - fb) * da
                gb = (best_cost - fa) * db
                den = ga - gb
                if den != 0.0 and da > 0.0 and db < 0.0:
                    y = x0 - 0.5 * (da * ga - db * gb) / den
                    if y > xa and y < xb and y != x0:
                        trial[i] = y
                        fy = pc + _suffix_cost(trial, n, i, p11, p12, p22, r11, r12, r22,
                                               xhat_prev, alpha, k)
                        evals += 1
                        if fy < fn:
                            xn = y
                            fn = fy
                best[i] = xn
                best_cost = fn
            x_prev = xhat_prev if i == 0 else best[i - 1]
            p11, p12, p22 = _plan_step(i == 0, p11, p12, p22, r11, r12, r22, best[i], x_prev, k)
            pc += alpha * p11 + beta * p22
        step /= STEP_SHRINK
    return best[0], evals, best_cost
