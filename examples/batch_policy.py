"""Batch policies in NumPy: ``fixed-angle`` and ``right-above`` of both geometries, written
on the contexts of all trials at once (``docs/stepped.md``).

Run them like any policy::

    uavisac montecarlo --policy examples/batch_policy.py:fixed_angle_np --trials 4096
    uavisac simulate --policy examples/batch_policy.py:fixed_angle_np --geometry plane

They compute what the built-in ``fixed-angle`` and ``right-above`` compute
(``uavisac.design.policies``, ``uavisac.design.plane_policies``), so their statistics equal
the built-ins' (``tests/test_stepped.py``).
"""

import numpy as np

import uavisac
from uavisac.simulation.batch import project_feasible_batch


@uavisac.policy("fixed-angle-np", geometry="line", batch=True,
                doc="fixed-angle as a NumPy batch policy")
def fixed_angle_np_line(ctx):
    """Nearest feasible point to x* sign(η) (SP1), for all trials at once."""
    target = np.where(ctx.eta >= 0.0, ctx.x_star, -ctx.x_star)
    return np.clip(target, ctx.lo, ctx.hi)


@uavisac.policy("fixed-angle-np", geometry="plane", batch=True,
                doc="fixed-angle as a NumPy batch policy")
def fixed_angle_np_plane(ctx):
    """x* along the bearing of r̂ (else of η, else +x), projected; η where infeasible."""
    n1 = np.hypot(ctx.xhat, ctx.yhat)
    n2 = np.hypot(ctx.eta_x, ctx.eta_y)
    with np.errstate(all="ignore"):
        bx = np.where(n1 > 0, ctx.xhat / n1, np.where(n2 > 0, ctx.eta_x / n2, 1.0))
        by = np.where(n1 > 0, ctx.yhat / n1, np.where(n2 > 0, ctx.eta_y / n2, 0.0))
    x, y = project_feasible_batch(ctx.x_star * bx, ctx.x_star * by, ctx.eta_x, ctx.eta_y,
                               ctx.reach_m, ctx.qos_radius_m)
    x = np.where(ctx.feasible, x, ctx.eta_x)
    y = np.where(ctx.feasible, y, ctx.eta_y)
    return np.stack([x, y], axis=1)


@uavisac.policy("right-above-np", geometry="line", batch=True,
                doc="right-above as a NumPy batch policy")
def right_above_np_line(ctx):
    """Nearest feasible point to x̆ = 0."""
    return np.clip(0.0, ctx.lo, ctx.hi)


@uavisac.policy("right-above-np", geometry="plane", batch=True,
                doc="right-above as a NumPy batch policy")
def right_above_np_plane(ctx):
    """The feasible point nearest to ρ = 0 (η where infeasible)."""
    zero = np.zeros_like(ctx.eta_x)
    x, y = project_feasible_batch(zero, zero, ctx.eta_x, ctx.eta_y, ctx.reach_m,
                               ctx.qos_radius_m)
    return np.stack([np.where(ctx.feasible, x, ctx.eta_x),
                     np.where(ctx.feasible, y, ctx.eta_y)], axis=1)
