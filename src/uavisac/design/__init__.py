"""Trajectory design (paper Sec. III): (P1) solvers, the (SP1) optimum and the policies."""

from uavisac.design.policies import POLICIES, design_step
from uavisac.design.registry import get_policy, policy
from uavisac.design.sp1 import OptimalState, optimal_state

__all__ = ["POLICIES", "OptimalState", "design_step", "get_policy", "optimal_state", "policy"]
