"""A trajectory design of your own, on the paper's closed loop.

    uavisac simulate   --policy examples/my_policy.py:cautious --out runs/cautious
    uavisac montecarlo --policy examples/my_policy.py:cautious --trials 2000 --out runs/mc-cautious
"""

import uavisac


@uavisac.policy("cautious", geometry="line", doc="half way from hovering to the SP1 angle")
def cautious(ctx, state, work):
    """Move half way from η (the UAV hovers) towards ±x* of (SP1) each slot."""
    target = ctx.x_star if ctx.eta >= 0.0 else -ctx.x_star
    return 0.5 * (ctx.eta + target)  # outside [ctx.lo, ctx.hi] it is projected
