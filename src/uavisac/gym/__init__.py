"""Gymnasium environments on the stepped engine (optional extra ``uavisac[gym]``).

Importing this package registers

- ``uavisac/LineTracking-v0``: the line geometry (:class:`~uavisac.gym.envs.LineTrackingEnv`,
  vector: :class:`~uavisac.gym.envs.LineTrackingVectorEnv`);
- ``uavisac/PlaneTracking-v0``: the plane geometry (:class:`~uavisac.gym.envs.PlaneTrackingEnv`,
  vector: :class:`~uavisac.gym.envs.PlaneTrackingVectorEnv`);

each with an ``entry_point`` (``gymnasium.make``) and a ``vector_entry_point``
(``gymnasium.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point")``: N trials
on the stepped engine, compiled and parallel). Observation, action and reward:
``docs/stepped.md`` and :mod:`uavisac.gym.envs`. ``gymnasium.make("uavisac.gym:uavisac/
LineTracking-v0")`` imports this package on the fly.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - the optional extra is missing
    raise ImportError("uavisac.gym needs gymnasium >= 1.0: pip install 'uavisac[gym]'") from exc

from uavisac.gym.envs import (
    LineTrackingEnv,
    LineTrackingVectorEnv,
    PlaneTrackingEnv,
    PlaneTrackingVectorEnv,
    TrackingCore,
)

#: The registered environment IDs.
ENV_IDS = ("uavisac/LineTracking-v0", "uavisac/PlaneTracking-v0")


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (idempotent; done on import)."""
    specs = {
        "uavisac/LineTracking-v0": ("LineTrackingEnv", "LineTrackingVectorEnv"),
        "uavisac/PlaneTracking-v0": ("PlaneTrackingEnv", "PlaneTrackingVectorEnv"),
    }
    for env_id, (single, vector) in specs.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(id=env_id, entry_point=f"uavisac.gym.envs:{single}",
                           vector_entry_point=f"uavisac.gym.envs:{vector}",
                           disable_env_checker=False)


register_envs()

__all__ = ["ENV_IDS", "LineTrackingEnv", "LineTrackingVectorEnv", "PlaneTrackingEnv",
           "PlaneTrackingVectorEnv", "TrackingCore", "register_envs"]
