"""The built-in trajectory-design policies of the plane geometry (paper footnote 1).

Policy kernels ``f(ctx, state, work)`` of the plane context
(:class:`uavisac.design.context.PlaneContext`), registered with :func:`uavisac.policy`; the
framework (:func:`uavisac.design.step.plane_design`) handles an empty feasible set (E11) and
projects designs outside it.

- ``proposed``: (P1) in the plane solved globally, the altitude included
  (:func:`uavisac.design.p1_plane.solve_p1_plane`; its grid lives in ``work``, three
  separate arrays so that LLVM may vectorise the grid);
- ``fixed-angle``: the point x* (SP1) along the bearing of r̂_{n−1} (else of η), projected;
- ``right-above``: the feasible point nearest to ρ = 0;
- ``receding-horizon``: the first step of a K-slot plan
  (:func:`uavisac.design.receding_plane.plan_receding_plane`; the plan is its ``state``).

The closed-form policies keep the altitude ``ctx.hold_altitude_m`` (H_{n−1}, or the nearest
altitude with a non-empty feasible set).
"""

from __future__ import annotations

import numpy as np

from uavisac.design.p1_plane import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_DIR,
    DEFAULT_N_RING,
    DEFAULT_TOL_M,
    _bearing,
    grid_scratch_length,
    project_feasible,
    solve_p1_plane,
)
from uavisac.design.receding import receding_options
from uavisac.design.receding_plane import PLAN_LEN, plan_receding_plane
from uavisac.design.registry import policy

#: Length of one of the three work arrays of ``proposed`` (the star grid).
GRID_LEN = grid_scratch_length(DEFAULT_N_DIR, DEFAULT_N_RING)


@policy("proposed", geometry="plane", designs_altitude=True, reports_iterations=True,
        work_length=(GRID_LEN, GRID_LEN, GRID_LEN),
        doc="(P1) solved globally each slot (star grid + projected Newton; altitude too)")
def plane_proposed(ctx, state, work):
    """(P1) in the plane: :func:`uavisac.design.p1_plane.solve_p1_plane`.

    Its special point along the bearing is ρ = 0 (x_star = 0), as it always was.
    """
    if not ctx.feasible:
        return ctx.eta_x, ctx.eta_y, ctx.alt_lo_m, 0
    s = solve_p1_plane(ctx.eta_x, ctx.eta_y, ctx.xhat, ctx.yhat, ctx.altitude_m, ctx.info,
                       ctx.alpha, 0.0, ctx.prev_x, ctx.prev_y, DEFAULT_N_DIR, DEFAULT_N_RING,
                       DEFAULT_TOL_M, DEFAULT_MAX_ITER, ctx.k, work)
    return s.x_m, s.y_m, s.altitude_m, s.iterations


@policy("fixed-angle", geometry="plane",
        doc="steer to x* (SP1) along the bearing of the estimate, nearest feasible point")
def plane_fixed_angle(ctx, state, work):
    """x* along the bearing of r̂_{n−1} (else of η, else +x), projected onto the set."""
    if not ctx.feasible:
        return ctx.eta_x, ctx.eta_y
    bx, by = _bearing(ctx.xhat, ctx.yhat, ctx.eta_x, ctx.eta_y)
    return project_feasible(ctx.x_star * bx, ctx.x_star * by, ctx.eta_x, ctx.eta_y,
                            ctx.reach_m, ctx.qos_radius_m)


@policy("right-above", geometry="plane",
        doc="the paper's benchmark: as close to right above the object as feasible")
def plane_right_above(ctx, state, work):
    """The feasible point nearest to ρ = 0."""
    if not ctx.feasible:
        return ctx.eta_x, ctx.eta_y
    return project_feasible(0.0, 0.0, ctx.eta_x, ctx.eta_y, ctx.reach_m, ctx.qos_radius_m)


@policy("receding-horizon", geometry="plane", designs_altitude=True, reports_iterations=True,
        state_length=PLAN_LEN, options=receding_options,
        doc="first step of a K-slot plan of 2-D positions through the 4x4 PCRB recursion")
def plane_receding_horizon(ctx, state, work):
    """First step of :func:`uavisac.design.receding_plane.plan_receding_plane`."""
    r = plan_receding_plane(ctx.eta_x, ctx.eta_y, ctx.xhat, ctx.yhat, ctx.altitude_m,
                            ctx.info, ctx.alpha, ctx.x_star, state, ctx.k, ctx.options)
    return r.x_m, r.y_m, r.altitude_m, r.evaluations


def plane_design_step(policy, eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha, x_star, k,
                      prev_x=np.nan, prev_y=np.nan, state=None, options=None, slot=1,
                      vxhat=np.nan, vyhat=np.nan, work=None):
    """The designed state of one plane slot by the policy ``policy``, from Python.

    A convenience around :func:`uavisac.design.step.plane_design` (what the closed loop
    calls): it builds the :class:`~uavisac.design.context.PlaneContext` as the slot does.

    Parameters
    ----------
    policy : str or PolicySpec
        A registered plane policy.
    eta_x, eta_y : float
        η_{n−1}, m.
    xhat, yhat : float
        r̂_{n−1}, m.
    h_prev : float
        H_{n−1}, m.
    prior_info : Sym4
        M_p⁻¹.
    alpha, x_star : float
        Weight α and the SP1 optimum x* (m).
    k : ModelConstants
    prev_x, prev_y : float
        The previous design, m (NaN: none).
    state : ndarray, optional
        The policy's carried state (updated in place); NaN-filled when omitted.
    options : tuple, optional
        The policy's options (default: those of ``SystemParams()``).
    slot : int
    vxhat, vyhat : float
        v̂_{n−1}, m/s (``ctx.vxhat``, ``ctx.vyhat``; the built-ins do not read them).
    work : ndarray or tuple, optional
        Scratch memory (allocated when omitted).

    Returns
    -------
    Design
        ``design.step.Design`` (x_m, y_m, altitude_m, iterations, qos_ok, projected).
    """
    from uavisac.design.registry import PolicySpec, get_policy
    from uavisac.design.step import plane_context, plane_design, policy_kernel, work_factory
    from uavisac.params import SystemParams

    spec = policy if isinstance(policy, PolicySpec) else get_policy(policy, "plane")
    if options is None:
        options = spec.options_for(SystemParams())
    if state is None:
        state = np.full(spec.state_length, np.nan)
    ctx = plane_context(slot, eta_x, eta_y, xhat, yhat, vxhat, vyhat, h_prev, prior_info,
                        prev_x, prev_y, alpha, x_star, options, k)
    return plane_design(policy_kernel(spec), ctx, state,
                        work if work is not None else work_factory(spec)())


__all__ = ["GRID_LEN", "plane_design_step", "plane_fixed_angle", "plane_proposed",
           "plane_receding_horizon", "plane_right_above"]
