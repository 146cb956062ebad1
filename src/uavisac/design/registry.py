"""The policy registry: names, kernel codes and which geometry runs which policy.

Kept free of numba and of the solvers so that the command line, the spec validation and
the stores can check names without compiling anything.
"""

from __future__ import annotations

from uavisac.params import ParameterError

#: Policy names and their integer codes (what the compiled kernels take).
POLICIES: dict[str, int] = {"proposed": 0, "paper-sca": 1, "fixed-angle": 2, "right-above": 3,
                            "receding-horizon": 4}

#: Policies the plane geometry runs (the paper's SCA is a 1-D method).
PLANE_POLICIES: tuple[str, ...] = ("proposed", "fixed-angle", "right-above", "receding-horizon")


def policy_code(name: str) -> int:
    """Integer code of the policy ``name`` (see :data:`POLICIES`).

    Raises
    ------
    ParameterError
        For an unknown name; the message lists the allowed ones.
    """
    try:
        return POLICIES[name]
    except (KeyError, TypeError):
        raise ParameterError(
            f"unknown policy {name!r}; allowed: {', '.join(POLICIES)}"
        ) from None


def check_plane_policy(name: str) -> None:
    """Raise ParameterError unless the plane geometry runs the policy ``name``."""
    policy_code(name)
    if name not in PLANE_POLICIES:
        raise ParameterError(
            f"policy {name!r} is not available in the plane geometry; allowed: "
            f"{', '.join(PLANE_POLICIES)}")


__all__ = ["PLANE_POLICIES", "POLICIES", "check_plane_policy", "policy_code"]
