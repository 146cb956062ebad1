"""The built-in trajectory-design policies of the line geometry (paper Sec. III-A, Sec. IV).

Each is a policy kernel ``f(ctx, state, work)`` of the line context
(:class:`uavisac.design.context.LineContext`), registered with :func:`uavisac.policy`, that
returns the designed predicted relative position x̆_n inside the feasible interval
[ctx.lo, ctx.hi] of (P1.k) and its iteration count; the framework
(:func:`uavisac.design.step.line_design`) handles an empty interval (E11) and projects
anything outside.

=================  ============================================================================
name               design
=================  ============================================================================
proposed           (P1) solved globally: :func:`uavisac.design.p1.solve_p1_global` (a grid of
                   :data:`~uavisac.design.p1.DEFAULT_N_GRID` points, special points and
                   safeguarded Newton; its optimality gaps are on the docs' results page)
paper-sca          the paper's SCA (P1.k) from x̂_{n−1} + v̂_{n−1} ΔT:
                   :func:`~uavisac.design.p1.solve_p1_sca`
fixed-angle        nearest feasible point to ±x* of Prop. 1 (SP1), on the object's side
                   sign(η) (0 → +)
right-above        nearest feasible point to x̆ = 0 (the paper's "Right-above" benchmark)
receding-horizon   first step of a K-slot plan (K = ``horizon_slots``) minimising the sum of the
                   weighted predicted PCRBs through the PCRB recursion:
                   :func:`uavisac.design.receding.plan_receding`; the plan is its carried state
=================  ============================================================================
"""

from __future__ import annotations

from uavisac.design.p1 import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_GRID,
    DEFAULT_TOL_M,
    solve_p1_global,
    solve_p1_sca,
)
from uavisac.design.p1 import nearest_point as _nearest
from uavisac.design.receding import MAX_HORIZON, plan_receding, receding_options
from uavisac.design.registry import (  # noqa: F401 (re-exported)
    PLANE_POLICIES,
    POLICIES,
    check_plane_policy,
    policy,
)


@policy("proposed", geometry="line", reports_iterations=True,
        doc="(P1) solved globally each slot (grid + safeguarded Newton)")
def line_proposed(ctx, state, work):
    """(P1) solved globally: :func:`uavisac.design.p1.solve_p1_global`."""
    if not ctx.feasible:
        return ctx.lo, 0
    i = ctx.info
    x, it, _ = solve_p1_global(ctx.eta, ctx.xhat, i.r11, i.r12, i.r22, ctx.alpha,
                               DEFAULT_N_GRID, DEFAULT_TOL_M, DEFAULT_MAX_ITER, ctx.k)
    return x, it


@policy("paper-sca", geometry="line", reports_iterations=True,
        doc="the paper's SCA (P1.k) from the prediction x̂ + v̂ΔT (verbatim; errata E10)")
def line_paper_sca(ctx, state, work):
    """The paper's SCA: :func:`uavisac.design.p1.solve_p1_sca` from ``ctx.x_keep``."""
    if not ctx.feasible:
        return ctx.lo, 0
    i = ctx.info
    x, it, _ = solve_p1_sca(ctx.eta, ctx.xhat, i.r11, i.r12, i.r22, ctx.alpha, ctx.x_keep,
                            DEFAULT_TOL_M, DEFAULT_MAX_ITER, ctx.k)
    return x, it


@policy("fixed-angle", geometry="line",
        doc="steer to the SP1 optimum ±x* (Prop. 1), nearest feasible point")
def line_fixed_angle(ctx, state, work):
    """Nearest feasible point to x* sign(η) (SP1, Prop. 1)."""
    target = ctx.x_star if ctx.eta >= 0.0 else -ctx.x_star
    return _nearest(target, ctx.lo, ctx.hi)


@policy("right-above", geometry="line",
        doc="the paper's benchmark: as close to right above the object as feasible")
def line_right_above(ctx, state, work):
    """Nearest feasible point to x̆ = 0."""
    return _nearest(0.0, ctx.lo, ctx.hi)


@policy("receding-horizon", geometry="line", reports_iterations=True,
        state_length=MAX_HORIZON, options=receding_options,
        doc="first step of a K-slot plan through the PCRB recursion (K = horizon_slots)")
def line_receding_horizon(ctx, state, work):
    """First step of :func:`uavisac.design.receding.plan_receding`; ``state`` is the plan."""
    if not ctx.feasible:
        return ctx.lo, 0
    i = ctx.info
    x, it, _ = plan_receding(ctx.eta, ctx.xhat, i.r11, i.r12, i.r22, ctx.alpha, ctx.x_star,
                             ctx.k, state, ctx.options)
    return x, it


def design_step(policy, eta, xhat_prev, r11, r12, r22, alpha, x_star, x_init, k, plan=None,
                options=None, slot=1):
    """The designed x̆_n of one line slot by the policy ``policy``, from Python.

    A convenience around :func:`uavisac.design.step.line_design` (what the closed loop
    calls) for one prior: it builds the :class:`~uavisac.design.context.LineContext`.

    Parameters
    ----------
    policy : str or PolicySpec
        A registered line policy (name, ``PATH.py:NAME`` or ``MODULE:NAME``).
    eta : float
        η_{n−1}, m.
    xhat_prev : float
        x̂_{n−1}, m.
    r11, r12, r22 : float
        Prior information M_p⁻¹.
    alpha : float
        Weight α.
    x_star : float
        x* of (SP1), m.
    x_init : float
        ``ctx.x_keep`` (the paper's SCA starts from it), m.
    k : LineConstants or ModelConstants
    plan : ndarray, optional
        The policy's carried state (e.g. the receding-horizon plan; updated in place); a
        NaN-filled buffer of its ``state_length`` when omitted.
    options : tuple, optional
        The policy's options (default: those of ``SystemParams()``).
    slot : int
        ``ctx.slot``.

    Returns
    -------
    x_design : float
        x̆_n, m.
    iterations : int
    qos_ok : bool
    """
    import numpy as np

    from uavisac.design.registry import PolicySpec, get_policy
    from uavisac.design.step import line_context, line_design, policy_kernel, work_factory
    from uavisac.params import SystemParams

    spec = policy if isinstance(policy, PolicySpec) else get_policy(policy, "line")
    if options is None:
        options = spec.options_for(SystemParams())
    state = np.full(spec.state_length, np.nan) if plan is None else plan
    ctx = line_context(slot, eta, xhat_prev, np.nan, x_init, r11, r12, r22, alpha, x_star,
                       options, k)
    d = line_design(policy_kernel(spec), ctx, state, work_factory(spec)())
    return d.x_m, d.iterations, d.qos_ok


__all__ = ["PLANE_POLICIES", "POLICIES", "check_plane_policy", "design_step", "line_fixed_angle",
           "line_paper_sca", "line_proposed", "line_receding_horizon", "line_right_above"]
