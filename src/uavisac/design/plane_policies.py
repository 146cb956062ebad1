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


__all__ = ["GRID_LEN", "plane_fixed_angle", "plane_proposed", "plane_receding_horizon",
           "plane_right_above"]
