"""The built-in policies of the objects geometry (issue 18: one UAV, M objects, power split
over M beams).

Policy kernels ``f(ctx, state, work)`` of :class:`uavisac.design.context.ObjectsContext`
returning the served object's designed relative position, the altitude and the iterations,
the shares written into ``ctx.shares`` (:func:`uavisac.design.step.objects_design` projects
them):

- ``proposed``: the joint design of the UAV displacement and the shares
  (:func:`uavisac.design.objects.solve_objects_joint`); with one object the plane's ``proposed``
  (M = 1 is the plane geometry);
- ``uniform``: β = 1/M, the displacement designed for Σ w_k f_k (or the max) at those shares;
- ``fixed-angle``, ``right-above``, ``receding-horizon``: the plane policy for the served
  object, every object at β = 1/M (its beam's constants, so the QoS disc is the one of share
  1/M).
"""

from __future__ import annotations

import numpy as np

from uavisac._jit import jitable
from uavisac.design.objects import (
    ObjectsSlot,
    power_constants,
    solve_objects_fixed,
    solve_objects_joint,
)
from uavisac.design.plane_policies import (
    GRID_LEN,
    plane_fixed_angle,
    plane_proposed,
    plane_receding_horizon,
    plane_right_above,
)
from uavisac.design.receding import receding_options
from uavisac.design.receding_plane import PLAN_LEN
from uavisac.design.registry import policy
from uavisac.design.step import plane_context
from uavisac.sym4 import Sym4


@jitable(inline="always")
def _served_plane_context(ctx, k):
    """The served object's PlaneContext with the constants ``k`` (inlined: no call that
    copies the whole ObjectsContext)."""
    s = ctx.served
    a = ctx.info
    info = Sym4(a[s, 0], a[s, 1], a[s, 2], a[s, 3], a[s, 4], a[s, 5], a[s, 6], a[s, 7],
                a[s, 8], a[s, 9])
    return plane_context(ctx.slot, ctx.eta_x[s], ctx.eta_y[s], ctx.xhat[s], ctx.yhat[s],
                         ctx.vxhat[s], ctx.vyhat[s], ctx.altitude_m, info, ctx.prev_x,
                         ctx.prev_y, ctx.alpha, ctx.x_star, ctx.options, k)


@jitable
def _joint(ctx, fixed, state, solve):
    """``solve`` (``solve_objects_fixed`` with ``fixed``, else ``solve_objects_joint``: each
    policy compiles only its own design) on the context; (x̆_s, y̆_s, H̆, evaluations),
    shares written. With a ``state`` of >= M floats the joint design's grid starts from the
    shares there (NaN: uniform) and stores the new ones; ``proposed`` passes an empty one
    (uniform start shares, as ``benchmarks/objects_design_gaps.py`` measures)."""
    m = ctx.m
    s = ctx.served
    beta = np.zeros(m)
    if not fixed and state.size >= m:
        for i in range(m):
            beta[i] = state[i]
    sl = ObjectsSlot(ctx.eta_x, ctx.eta_y, ctx.xhat, ctx.yhat, ctx.weights, np.zeros((m, 4)),
                     np.zeros((m, 4)), np.zeros(m), beta, np.zeros(m))
    k = power_constants(ctx.k, 1.0 / m) if fixed else ctx.k
    pdx = ctx.eta_x[s] - ctx.prev_x
    pdy = ctx.eta_y[s] - ctx.prev_y
    d = solve(ctx.altitude_m, ctx.info, ctx.alpha, s, ctx.objective, m, sl, pdx, pdy, k)
    if not fixed:
        for i in range(m):
            ctx.shares[i] = sl.beta[i]
            if state.size >= m:
                state[i] = sl.beta[i]
    return ctx.eta_x[s] - d.dx_m, ctx.eta_y[s] - d.dy_m, d.altitude_m, d.evaluations


@policy("proposed", geometry="objects", designs_altitude=True, reports_iterations=True,
        work_length=(GRID_LEN, GRID_LEN, GRID_LEN),
        doc="joint design of the UAV displacement and the power shares (exact allocation)")
def objects_proposed(ctx, state, work):
    """The joint design (:func:`uavisac.design.objects.solve_objects_joint`); M = 1: the plane's
    ``proposed``."""
    if ctx.m == 1:
        ctx.shares[0] = 1.0
        return plane_proposed(_served_plane_context(ctx, ctx.k), state, work)
    if not ctx.feasible:
        ctx.shares[ctx.served] = 1.0
        for i in range(ctx.m):
            if i != ctx.served:
                ctx.shares[i] = 0.0
        return ctx.eta_x[ctx.served], ctx.eta_y[ctx.served], ctx.alt_lo_m, 0
    return _joint(ctx, False, state[:0], solve_objects_joint)


@policy("uniform", geometry="objects", designs_altitude=True, reports_iterations=True,
        work_length=(GRID_LEN, GRID_LEN, GRID_LEN),
        doc="beta = 1/M; the UAV displacement designed for the objective at these shares")
def objects_uniform(ctx, state, work):
    """Uniform power, the displacement by the joint solver with the shares fixed; M = 1:
    the plane's ``proposed``."""
    if ctx.m == 1:
        return plane_proposed(_served_plane_context(ctx, ctx.k), state, work)
    return _joint(ctx, True, state, solve_objects_fixed)


@policy("fixed-angle", geometry="objects", designs_altitude=True, reports_iterations=True,
        doc="the plane's fixed-angle for the served object, uniform power")
def objects_fixed_angle(ctx, state, work):
    """:func:`uavisac.design.plane_policies.plane_fixed_angle` for the served object."""
    c = _served_plane_context(ctx, power_constants(ctx.k, 1.0 / ctx.m))
    x, y = plane_fixed_angle(c, state, work)
    return x, y, c.hold_altitude_m, 0


@policy("right-above", geometry="objects", designs_altitude=True, reports_iterations=True,
        doc="the plane's right-above for the served object, uniform power")
def objects_right_above(ctx, state, work):
    """:func:`uavisac.design.plane_policies.plane_right_above` for the served object."""
    c = _served_plane_context(ctx, power_constants(ctx.k, 1.0 / ctx.m))
    x, y = plane_right_above(c, state, work)
    return x, y, c.hold_altitude_m, 0


@policy("receding-horizon", geometry="objects", designs_altitude=True,
        reports_iterations=True, state_length=PLAN_LEN, options=receding_options,
        doc="the plane's receding-horizon plan for the served object, uniform power")
def objects_receding_horizon(ctx, state, work):
    """:func:`uavisac.design.plane_policies.plane_receding_horizon` for the served object."""
    c = _served_plane_context(ctx, power_constants(ctx.k, 1.0 / ctx.m))
    return plane_receding_horizon(c, state, work)


__all__ = ["objects_fixed_angle", "objects_proposed", "objects_receding_horizon",
           "objects_right_above", "objects_uniform"]
