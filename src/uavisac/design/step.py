"""The design step of a slot, for any policy: call it, then project its design.

:func:`policy_kernel` wraps a registered policy (:mod:`uavisac.design.registry`) into a
kernel with one return type per geometry (line: ``(x, iterations)``; plane:
``(x, y, H, iterations)``); :func:`line_design` and :func:`plane_design` call it with the
slot's context (:mod:`uavisac.design.context`) and make the design feasible:

- empty feasible set (the QoS region out of reach within one slot): the design is ignored
  and the slot takes the E11 point (``docs/errata.md`` E11), ``qos_ok`` = False;
- a design outside the feasible set (or NaN) is projected onto it (the nearest feasible
  point; NaN: the projection of η, "keep the velocity"), and the slot is counted in the
  statistic ``projected_rate``. A design within :data:`PROJECT_TOL` (relative to the speed
  radius, plus 1 nm) of the set is taken as it is: the built-in solvers end on the boundary
  up to rounding.

All are kernels (``uavisac._jit.jitable``): the simulator calls them from Python, the engine
compiles them, with the policy, into its trial loop.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.design.context import LineContext, LineInfo, ObjectsContext, PlaneContext
from uavisac.design.objects import power_constants
from uavisac.design.p1 import feasible_interval
from uavisac.design.p1_plane import (
    empty_set_fallback,
    feasible_altitudes,
    plane_qos_radius,
    project_feasible,
)

#: Relative tolerance of the feasibility test of a design (of the speed radius v_max ΔT).
PROJECT_TOL = 1e-9


class Design(NamedTuple):
    """The designed state of one slot, after projection: one type for every policy and
    geometry (as scipy's ``OptimizeResult`` for every method).

    Attributes
    ----------
    x_m, y_m : float
        Designed predicted relative position r̆_n = (x̆_n, y̆_n), m (the line: y_m = 0).
    altitude_m : float
        Altitude H̆_n, m (the line: the constant altitude H).
    iterations : int
        The policy's solver iterations (0 for closed forms and empty sets).
    qos_ok : bool
        False when the QoS region was out of reach (the E11 point was flown).
    projected : bool
        Whether the policy's design was outside the feasible set and projected onto it.
    """

    x_m: float
    y_m: float
    altitude_m: float
    iterations: int
    qos_ok: bool
    projected: bool


def _line_adapter(spec):
    """The line's policy kernel: ``(x, iterations)``."""
    fn = spec.function
    if spec.reports_iterations:
        def line_kernel(ctx, state, work):
            x, it = fn(ctx, state, work)
            return x, it
    else:
        def line_kernel(ctx, state, work):
            return fn(ctx, state, work), 0
    return line_kernel


def _plane_adapter(spec):
    """The plane's policy kernel: ``(x, y, H, iterations)``."""
    fn = spec.function
    if spec.designs_altitude and spec.reports_iterations:
        def plane_kernel(ctx, state, work):
            x, y, h, it = fn(ctx, state, work)
            return x, y, h, it
    elif spec.designs_altitude:
        def plane_kernel(ctx, state, work):
            x, y, h = fn(ctx, state, work)
            return x, y, h, 0
    elif spec.reports_iterations:
        def plane_kernel(ctx, state, work):
            x, y, it = fn(ctx, state, work)
            return x, y, ctx.hold_altitude_m, it
    else:
        def plane_kernel(ctx, state, work):
            x, y = fn(ctx, state, work)
            return x, y, ctx.hold_altitude_m, 0
    return plane_kernel


#: Each geometry's policy-kernel adapter (its part of the design layer; the geometry
#: descriptors of ``simulation.geometry`` check that every geometry has one).
#: The objects geometry's policies return the served object's position as the plane's do
#: (their shares are written into ``ctx.shares``).
KERNEL_ADAPTERS = {"line": _line_adapter, "plane": _plane_adapter, "objects": _plane_adapter}


@functools.cache
def policy_kernel(spec):
    """The kernel ``g(ctx, state, work)`` of the registered policy ``spec`` with the return
    type of its geometry (:data:`KERNEL_ADAPTERS`): line ``(x, iterations)``, plane
    ``(x, y, H, iterations)`` (H the context's ``hold_altitude_m`` for a policy that does
    not design it).

    Memoised: one kernel object per policy (numba's cache key hashes it).
    """
    kernel = KERNEL_ADAPTERS[spec.geometry](spec)
    kernel.__qualname__ = kernel.__name__ = f"{kernel.__name__}_{spec.ident}_{spec.geometry}"
    return jitable(inline="always")(kernel)


@jitable(inline="always")
def line_context(n, eta, xhat, vhat, x_keep, r11, r12, r22, alpha, x_star, options, k):
    """The :class:`~uavisac.design.context.LineContext` of slot ``n`` (its feasible interval
    by ``p1.feasible_interval``): the one place it is built."""
    lo, hi, feasible = feasible_interval(eta, k)
    return LineContext(n, eta, xhat, vhat, x_keep, lo, hi, feasible, alpha, x_star,
                       LineInfo(r11, r12, r22), options, k)


@jitable(inline="always")
def plane_context(n, eta_x, eta_y, xhat, yhat, vxhat, vyhat, h_prev, info, prev_x, prev_y,
                  alpha, x_star, options, k):
    """The :class:`~uavisac.design.context.PlaneContext` of slot ``n``: the feasible
    altitudes (``p1_plane.feasible_altitudes``), the held altitude H_{n−1} clamped to them,
    the QoS radius there and the speed radius; the one place it is built."""
    alt_lo, alt_hi, feasible = feasible_altitudes(eta_x, eta_y, h_prev, k)
    hold = h_prev
    if hold > alt_hi:
        hold = alt_hi
    if hold < alt_lo:
        hold = alt_lo
    return PlaneContext(n, eta_x, eta_y, xhat, yhat, vxhat, vyhat, k.max_speed_mps * k.slot_s,
                        plane_qos_radius(hold, k), h_prev, alt_lo, alt_hi, hold, feasible,
                        alpha, x_star, info, prev_x, prev_y, options, k)


@jitable(inline="always")
def line_design(kernel, ctx, state, work):
    """Call the line policy ``kernel`` (:func:`policy_kernel`) and project its design onto
    the feasible interval [ctx.lo, ctx.hi].

    Returns
    -------
    Design
    """
    x, it = kernel(ctx, state, work)
    h = ctx.k.altitude_m
    if not ctx.feasible:
        return Design(ctx.lo, 0.0, h, 0, False, False)
    if x >= ctx.lo and x <= ctx.hi:
        return Design(x, 0.0, h, it, True, False)
    if x != x:
        x = ctx.eta
    if x < ctx.lo:
        x = ctx.lo
    if x > ctx.hi:
        x = ctx.hi
    return Design(x, 0.0, h, it, True, True)


@jitable(inline="always")
def plane_design(kernel, ctx, state, work):
    """Call the plane policy ``kernel`` (:func:`policy_kernel`) and project its design onto
    the feasible set: H̆ onto [ctx.alt_lo_m, ctx.alt_hi_m] (NaN: ``hold_altitude_m``), then
    r̆ onto the speed disc ∩ the QoS disc at H̆ (``p1_plane.project_feasible``).

    Returns
    -------
    Design
    """
    x, y, h, it = kernel(ctx, state, work)
    k = ctx.k
    if not ctx.feasible:
        px, py = empty_set_fallback(ctx.eta_x, ctx.eta_y, k)
        return Design(px, py, ctx.alt_lo_m, 0, False, False)
    projected = False
    if not (h >= ctx.alt_lo_m and h <= ctx.alt_hi_m):
        projected = True
        if h != h:
            h = ctx.hold_altitude_m
        elif h < ctx.alt_lo_m:
            h = ctx.alt_lo_m
        else:
            h = ctx.alt_hi_m
    rq = ctx.qos_radius_m if h == ctx.hold_altitude_m else plane_qos_radius(h, k)
    w = ctx.reach_m
    tol = PROJECT_TOL * w + 1e-9
    dx = x - ctx.eta_x
    dy = y - ctx.eta_y
    if not (np.sqrt(dx * dx + dy * dy) <= w + tol and np.sqrt(x * x + y * y) <= rq + tol):
        projected = True
        if x != x or y != y:
            x = ctx.eta_x
            y = ctx.eta_y
        x, y = project_feasible(x, y, ctx.eta_x, ctx.eta_y, w, rq)
    return Design(x, y, h, it, True, projected)




@functools.cache
def work_factory(spec):
    """A kernel ``new_work()`` returning the scratch memory the policy ``spec`` declares
    (``work_length``: one array, or a tuple of separate arrays)."""
    n = spec.work_length
    if isinstance(n, tuple):
        if len(n) == 1:
            (a,) = n

            def new_work():
                return (np.empty(a),)
        elif len(n) == 2:
            a, b = n

            def new_work():
                return np.empty(a), np.empty(b)
        elif len(n) == 3:
            a, b, c = n

            def new_work():
                return np.empty(a), np.empty(b), np.empty(c)
        elif len(n) == 4:
            a, b, c, d = n

            def new_work():
                return np.empty(a), np.empty(b), np.empty(c), np.empty(d)
        else:
            from uavisac.params import ParameterError

            raise ParameterError(f"policy {spec.name!r}: work_length={n!r} is not allowed; "
                                 "allowed: an integer or a tuple of at most 4")
    else:
        def new_work():
            return np.empty(n)
    new_work.__qualname__ = new_work.__name__ = f"new_work_{spec.ident}_{spec.geometry}"
    return jitable(inline="always")(new_work)



# ------------------------------------------------------------------- the objects geometry
@jitable(inline="always")
def objects_context(n, m, served, objective, weights, eta_x, eta_y, xhat, yhat, vxhat, vyhat,
                    h_prev, info, prev_x, prev_y, alpha, x_star, shares, options, k):
    """The :class:`~uavisac.design.context.ObjectsContext` of slot ``n`` (the feasible
    altitudes and QoS radius of the served object at full power, as
    :func:`plane_context`); the one place it is built."""
    alt_lo, alt_hi, feasible = feasible_altitudes(eta_x[served], eta_y[served], h_prev, k)
    hold = h_prev
    if hold > alt_hi:
        hold = alt_hi
    if hold < alt_lo:
        hold = alt_lo
    return ObjectsContext(n, m, served, objective, weights, eta_x, eta_y, xhat, yhat, vxhat,
                          vyhat, info, k.max_speed_mps * k.slot_s, plane_qos_radius(hold, k),
                          h_prev, alt_lo, alt_hi, hold, feasible, alpha, x_star, prev_x,
                          prev_y, shares, options, k)


@jitable(inline="always")
def objects_design(kernel, ctx, state, work):
    """Call the objects policy ``kernel`` and make its design feasible.

    The shares (``ctx.shares``, pre-filled with 1/M) are clipped to [0, 1] and
    renormalised to sum 1 (all zero or NaN: uniform; counted as projected). Then, with the
    served object's share β_s, the design is projected as :func:`plane_design` does for the
    served object with the constants of its beam (``design.objects.power_constants``): the
    QoS disc at β_s; if the served object's QoS region is out of reach at β_s, the E11
    point (``qos_ok`` = False).

    Returns
    -------
    Design
        The served object's designed relative position, the altitude, ...
    """
    m = ctx.m
    sh = ctx.shares
    for i in range(m):
        sh[i] = 1.0 / m
    x, y, h, it = kernel(ctx, state, work)
    projected = False
    tot = 0.0
    for i in range(m):
        b = sh[i]
        if not b >= 0.0:
            b = 0.0
            projected = True
        elif b > 1.0:
            b = 1.0
            projected = True
        sh[i] = b
        tot += b
    if not tot > 0.0:
        projected = True
        for i in range(m):
            sh[i] = 1.0 / m
    elif abs(tot - 1.0) > 1e-12:
        projected = True
        for i in range(m):
            sh[i] = sh[i] / tot
    k = ctx.k
    s = ctx.served
    ex = ctx.eta_x[s]
    ey = ctx.eta_y[s]
    full = sh[s] == 1.0  # the served beam's constants are k: the context's set is its set
    if full:
        ks = k
        alt_lo = ctx.alt_lo_m
        alt_hi = ctx.alt_hi_m
        feasible = ctx.feasible
    else:
        ks = power_constants(k, sh[s])
        alt_lo, alt_hi, feasible = feasible_altitudes(ex, ey, ctx.altitude_m, ks)
    if not feasible:
        px, py = empty_set_fallback(ex, ey, k)
        return Design(px, py, alt_lo, 0, False, projected)
    hold = ctx.altitude_m
    if hold > alt_hi:
        hold = alt_hi
    if hold < alt_lo:
        hold = alt_lo
    if not (h >= alt_lo and h <= alt_hi):
        projected = True
        if h != h:
            h = hold
        elif h < alt_lo:
            h = alt_lo
        else:
            h = alt_hi
    rq = ctx.qos_radius_m if full and h == ctx.hold_altitude_m else plane_qos_radius(h, ks)
    w = ctx.reach_m
    tol = PROJECT_TOL * w + 1e-9
    dx = x - ex
    dy = y - ey
    if not (np.sqrt(dx * dx + dy * dy) <= w + tol and np.sqrt(x * x + y * y) <= rq + tol):
        projected = True
        if x != x or y != y:
            x = ex
            y = ey
        x, y = project_feasible(x, y, ex, ey, w, rq)
    return Design(x, y, h, it, True, projected)


__all__ = ["KERNEL_ADAPTERS", "PROJECT_TOL", "Design", "line_context", "line_design",
           "objects_context", "objects_design", "plane_context", "plane_design",
           "policy_kernel", "work_factory"]
