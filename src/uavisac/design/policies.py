"""Trajectory-design policies of the closed loop (paper Sec. III-A and Sec. IV).

Each policy maps the prior of slot n (η_{n−1}, x̂_{n−1}, Mp⁻¹) to the designed predicted
relative position x̆_n inside the feasible interval of (P1.k)
[max(−x_c, η − v_max ΔT), min(x_c, η + v_max ΔT)] (``uavisac.design.p1.feasible_interval``);
the UAV then flies v_{A,n} = (η_{n−1} − x̆_n)/ΔT.

=============  ====  ========================================================================
name           code  design
=============  ====  ========================================================================
proposed       0     (P1) solved globally: :func:`uavisac.design.p1.solve_p1_global` (grid of
                     :data:`~uavisac.design.p1.DEFAULT_N_GRID` = 8 points + special points +
                     safeguarded Newton; within 0.1 % of the optimum in 100 % of the cases
                     of ``benchmarks/design_gaps.py``, ~0.14 µs per call on closed-loop
                     states, about half the former 16-point design)
paper-sca      1     the paper's SCA (P1.k) from ``x_init``: :func:`~uavisac.design.p1.solve_p1_sca`
fixed-angle    2     nearest feasible point to ±x* of Prop. 1 (SP1), on the object's side
                     sign(η) (0 → +)
right-above    3     nearest feasible point to x̆ = 0 (the paper's "Right-above" benchmark)
receding-      4     first step of a K-slot plan (K = ``horizon_slots``) minimising the sum of
horizon              the weighted predicted PCRBs through the PCRB recursion:
                     :func:`uavisac.design.receding.plan_receding` (issue 9)
=============  ====  ========================================================================

When the feasible interval is empty (the QoS region is out of reach within one slot) every
policy returns the point of the speed interval nearest to the QoS region with
``qos_ok = False``.
"""

from __future__ import annotations

import numpy as np

from uavisac._jit import jitable
from uavisac.design.p1 import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_GRID,
    DEFAULT_TOL_M,
    feasible_interval,
    solve_p1_global,
    solve_p1_sca,
)
from uavisac.design.p1 import nearest_point as _nearest
from uavisac.design.receding import plan_receding
from uavisac.design.registry import (  # noqa: F401 (re-exported)
    PLANE_POLICIES,
    POLICIES,
    check_plane_policy,
    policy_code,
)


@jitable
def design_step(policy, eta, xhat_prev, r11, r12, r22, alpha, x_star, x_init, k, plan=None):
    """Designed predicted relative position x̆_n of one slot.

    Parameters
    ----------
    policy : int
        Policy code (:data:`POLICIES`, :func:`policy_code`).
    eta : float
        η_{n−1} = x̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT, m.
    xhat_prev : float
        Position estimate x̂_{n−1}, m.
    r11, r12, r22 : float
        Prior information Mp⁻¹ (positive definite).
    alpha : float
        Weight α of (P1).
    x_star : float
        Optimal relative position x* >= 0 of (SP1), m (from
        ``uavisac.design.sp1.optimal_state``; used by ``fixed-angle`` and
        ``receding-horizon``).
    x_init : float
        Initial point of the paper's SCA (``paper-sca`` only), m, e.g. the previous design;
        NaN selects the projection of η.
    k : ModelConstants
    plan : ndarray, optional
        ``receding-horizon`` only: the carried plan (warm start, updated in place; see
        :func:`uavisac.design.receding.plan_receding`); None: no warm start.

    Returns
    -------
    x_design : float
        x̆_n, m. NaN for an unknown policy code (kernels do not raise; :func:`policy_code`
        validates names).
    iterations : int
        Solver iterations (0 for the closed-form policies and for an empty interval;
        ``proposed``: f, f', f'' evaluations of the Newton refinement;
        ``receding-horizon``: plan-cost evaluations).
    qos_ok : bool
        False when the QoS region is out of reach (x_design is then the reachable point
        nearest to it).
    """
    lo, hi, feasible = feasible_interval(eta, k)
    if not feasible:
        return lo, 0, False
    if policy == 0:
        x, it, _ = solve_p1_global(eta, xhat_prev, r11, r12, r22, alpha, DEFAULT_N_GRID,
                                   DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
        return x, it, True
    if policy == 1:
        x, it, _ = solve_p1_sca(eta, xhat_prev, r11, r12, r22, alpha, x_init,
                                DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
        return x, it, True
    if policy == 2:
        target = x_star if eta >= 0.0 else -x_star
        return _nearest(target, lo, hi), 0, True
    if policy == 3:
        return _nearest(0.0, lo, hi), 0, True
    if policy == 4:
        x, it, _ = plan_receding(eta, xhat_prev, r11, r12, r22, alpha, x_star, k, plan)
        return x, it, True
    return np.nan, 0, False
