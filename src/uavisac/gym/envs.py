"""The tracking environments: one trial (``gymnasium.Env``) or N trials (``VectorEnv``) of the
closed loop, a slot per step, on the stepped engine (``uavisac.engine.stepped``).

An episode is one trial of ``slots`` slots (``Scenario.slots``); it ends truncated after the
last slot (there is no terminal state). Episode e of sub-environment i is trial
e·N + i of the run seed (``reset(seed=S)``: the seed S, episode 0): the first episode of a
vector environment with seed S is trials 0..N−1 of ``montecarlo --seed S``.

Observation (float64; the posterior of the previous slot and the feasible set of the next
design):

- line, 9 values: x̂ (m), v̂ (m/s), M_11 (m²), M_12 (m²/s), M_22 (m²/s²), v_A (UAV velocity,
  m/s), lo, hi (the feasible interval of (P1.k), m), n/N (the slot's fraction of the
  horizon, 1);
- plane, 24 values: x̂, ŷ (m), v̂_x, v̂_y (m/s), the 10 entries of the upper triangle of M
  (order m00 m01 m02 m03 m11 m12 m13 m22 m23 m33 of (x, y, v_x, v_y); m², m²/s, m²/s²),
  v_A,x, v_A,y (m/s), H (m), η_x, η_y (centre of the speed disc, m), v_max ΔT (its radius,
  m), x_c(H) (the QoS radius at the held altitude, m; +inf without a QoS threshold), the
  feasible altitudes H_lo, H_hi (m), n/N.

Action (float32):

- ``action_mode="normalised"`` (default): a ∈ [−1, 1]^d (clipped) mapped onto the feasible
  set — line d = 1: x̆ = lo + (a + 1)(hi − lo)/2; plane d = 2: r̆ = η + v_max ΔT · a/max(1,
  |a|) projected onto the QoS disc (``simulation.batch.project_feasible_batch``), d = 3 when
  the UAV may climb (``max_climb_mps`` > 0): H̆ = H_lo + (a_3 + 1)(H_hi − H_lo)/2;
- ``action_mode="position"``: the designed relative position itself, m (line x̆; plane
  (x̆, y̆) or (x̆, y̆, H̆)); outside the feasible set it is projected (``projected_rate``).

Reward (``reward=``), normalised by the steady-state bound b(x_ss) (``uavisac steady-state``,
``bounds.steady_state``) so that near-optimal play scores about −1 per slot:

- ``"pcrb_actual"`` (default): −(α PCRB_pos + (1 − α) PCRB_vel at the true state)/b;
- ``"pcrb_pred"``: the same at the predicted state (what problem (P1) minimises);
- ``"squared_error"``: −(α |r̂ − r|² + (1 − α) |v̂ − v|²)/b (the filter's actual error).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from uavisac.engine.stepped import SteppedRun
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation import closed_loop as cl
from uavisac.simulation import plane_loop as pl
from uavisac.simulation.batch import project_feasible_batch
from uavisac.simulation.geometry import get_geometry
from uavisac.simulation.scenario import Scenario

ACTION_MODES = ("normalised", "position")
REWARDS = ("pcrb_actual", "pcrb_pred", "squared_error")
OBS_DIM = {"line": 9, "plane": 24}

#: Names and units of the observation entries, per geometry (docs and checks).
OBSERVATION_FIELDS = {
    "line": (("xhat", "m"), ("vhat", "m/s"), ("cov_pos_pos", "m2"), ("cov_pos_vel", "m2/s"),
             ("cov_vel_vel", "m2/s2"), ("uav_vel", "m/s"), ("lo", "m"), ("hi", "m"),
             ("slot_fraction", "1")),
    "plane": (("xhat", "m"), ("yhat", "m"), ("vxhat", "m/s"), ("vyhat", "m/s"),
              ("cov_x_x", "m2"), ("cov_x_y", "m2"), ("cov_x_vx", "m2/s"), ("cov_x_vy", "m2/s"),
              ("cov_y_y", "m2"), ("cov_y_vx", "m2/s"), ("cov_y_vy", "m2/s"),
              ("cov_vx_vx", "m2/s2"), ("cov_vx_vy", "m2/s2"), ("cov_vy_vy", "m2/s2"),
              ("uav_vx", "m/s"), ("uav_vy", "m/s"), ("altitude", "m"), ("eta_x", "m"),
              ("eta_y", "m"), ("reach", "m"), ("qos_radius", "m"), ("alt_lo", "m"),
              ("alt_hi", "m"), ("slot_fraction", "1")),
}
assert all(len(OBSERVATION_FIELDS[g]) == OBS_DIM[g] for g in OBS_DIM)


# ------------------------------------------------------------------ the geometries' parts
def _line_observe(o, S, C, run):
    o[:, 0:5] = S[:, cl.S_XHAT:cl.S_M22 + 1]
    o[:, 5] = S[:, cl.S_UAV_VEL]
    o[:, 6] = C[4]
    o[:, 7] = C[5]


def _plane_observe(o, S, C, run):
    k = run.setup.k
    o[:, 0:14] = S[:, pl.Q_X:pl.Q_M + 10]
    o[:, 14:17] = S[:, pl.Q_UAV_VX:pl.Q_UAV_H + 1]
    o[:, 17] = C[0]
    o[:, 18] = C[1]
    o[:, 19] = k.max_speed_mps * k.slot_s
    o[:, 20] = C[6]
    o[:, 21] = C[8]
    o[:, 22] = C[9]


def _line_design(a, C, run, action_dim):
    return C[4] + 0.5 * (a[:, 0] + 1.0) * (C[5] - C[4])


def _plane_design(a, C, run, action_dim):
    k = run.setup.k
    reach = k.max_speed_mps * k.slot_s
    scale = reach / np.maximum(1.0, np.hypot(a[:, 0], a[:, 1]))
    eta_x, eta_y = C[0], C[1]
    px = eta_x + scale * a[:, 0]
    py = eta_y + scale * a[:, 1]
    rq = C[6]
    if action_dim == 3:
        h = C[8] + 0.5 * (a[:, 2] + 1.0) * (C[9] - C[8])
        if k.qos_gain > 0.0:
            with np.errstate(invalid="ignore"):
                rq = np.sqrt(k.snr_const_m2 / k.qos_gain - h * h)
    x, y = project_feasible_batch(px, py, eta_x, eta_y, reach, rq)
    feasible = C[11] != 0.0
    out = np.empty((a.shape[0], action_dim))
    out[:, 0] = np.where(feasible & np.isfinite(x), x, eta_x)
    out[:, 1] = np.where(feasible & np.isfinite(y), y, eta_y)
    if action_dim == 3:
        out[:, 2] = h
    return out


class GymGeometry(NamedTuple):
    """What an environment needs of one geometry (module docstring): the observation's
    entries (:data:`OBSERVATION_FIELDS`; the last, n/N, is written by the core), the
    action's dimension, and the observation and normalised-action kernels
    (``observe(o, state, context, run)`` writes o[:, :-1]; ``design(a, context, run,
    action_dim)`` maps clipped actions onto the feasible set). The rewards read the trace
    by the geometry descriptor's roles (``simulation.geometry.TraceRoles``)."""

    action_dim: Callable
    observe: Callable
    design: Callable
    position: Callable


#: The geometries with environments (those with batch kernels; ``simulation.batch``).
GYM_GEOMETRIES = {
    "line": GymGeometry(lambda params: 1, _line_observe, _line_design, lambda a: a[:, 0]),
    "plane": GymGeometry(lambda params: 3 if params.max_climb_mps > 0 else 2, _plane_observe,
                         _plane_design, lambda a: a),
}
assert set(GYM_GEOMETRIES) == set(OBS_DIM) == set(OBSERVATION_FIELDS)


class TrackingCore:
    """N trials of one geometry as an RL problem: observations, actions → designs, rewards
    (module docstring); shared by the single and the vector environments.

    Parameters
    ----------
    geometry : {"line", "plane"}
    num_envs : int
        N >= 1.
    params : SystemParams, optional
    scenario : Scenario, optional
        Of ``geometry`` (default ``Scenario(geometry=geometry)``).
    alpha : float, optional
    slots : int, optional
        Episode length (default ``scenario.slots``).
    action_mode : {"normalised", "position"}
    reward : {"pcrb_actual", "pcrb_pred", "squared_error"}
    seed : int
        Run seed until ``reset(seed=...)`` gives another.
    threads : int, optional
        numba threads of the stepped engine (``SteppedRun``; default: numba's, one per 256
        trials at most).
    """

    def __init__(self, geometry: str, num_envs: int, params: SystemParams | None = None,
                 scenario: Scenario | None = None, alpha: float | None = None,
                 slots: int | None = None, action_mode: str = "normalised",
                 reward: str = "pcrb_actual", seed: int = 0, threads: int | None = None):
        from uavisac.bounds.steady_state import steady_state

        if action_mode not in ACTION_MODES:
            raise ParameterError(f"action_mode={action_mode!r} is not allowed; allowed: "
                                 f"{', '.join(ACTION_MODES)}")
        if reward not in REWARDS:
            raise ParameterError(f"reward={reward!r} is not allowed; allowed: "
                                 f"{', '.join(REWARDS)}")
        scenario = scenario if scenario is not None else Scenario(geometry=geometry)
        if scenario.geometry != geometry:
            raise ParameterError(f"scenario geometry={scenario.geometry!r} is not allowed "
                                 f"here; allowed: {geometry!r}")
        if geometry not in GYM_GEOMETRIES:
            raise ParameterError(f"geometry={geometry!r} has no environment; allowed: "
                                 f"{', '.join(GYM_GEOMETRIES)}")
        self.geometry = geometry
        self._gym = GYM_GEOMETRIES[geometry]
        self.run = SteppedRun(params, scenario, None, alpha, num_envs, seed, slots,
                              threads=threads)
        setup = self.run.setup
        self.num_envs = self.run.trials
        self.action_mode = action_mode
        self.reward = reward
        self.alpha = setup.alpha
        #: b(x_ss): the weighted steady-state bound the rewards are divided by.
        self.bound = float(steady_state(setup.params, setup.alpha, geometry).pcrb_weighted)
        self.action_dim = self._gym.action_dim(setup.params)
        self.obs_dim = OBS_DIM[geometry]
        trace = get_geometry(geometry).trace
        roles = get_geometry(geometry).roles
        self._col = {"pcrb_actual": trace.index("pcrb_weighted_actual"),
                     "pcrb_pred": trace.index("pcrb_weighted_pred")}
        self._err_pos = [(trace.index(e), trace.index(r))
                         for e, r in zip(roles.est_pos, roles.rel_pos, strict=True)]
        self._err_vel = [(trace.index(e), trace.index(r))
                         for e, r in zip(roles.est_vel, roles.rel_vel, strict=True)]
        self._obs = np.empty((self.num_envs, self.obs_dim))
        self._episode = -1

    # spaces of one sub-environment
    def observation_space(self) -> spaces.Box:
        return spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float64)

    def action_space(self) -> spaces.Box:
        if self.action_mode == "normalised":
            return spaces.Box(-1.0, 1.0, (self.action_dim,), np.float32)
        return spaces.Box(-np.inf, np.inf, (self.action_dim,), np.float32)

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Start the next episode (``seed``: a new run seed, episode 0); observations."""
        if seed is not None:
            self._episode = 0
            self.run.reset(seed=seed, first_trial=0)
        else:
            self._episode += 1
            self.run.reset(first_trial=self._episode * self.num_envs)
        return self.observations()

    @property
    def done(self) -> bool:
        return self.run.done

    def observations(self) -> np.ndarray:
        """(N, obs_dim) observations of the current state (module docstring)."""
        S = self.run.state
        C = self.run.context_buffer()
        o = self._obs
        self._gym.observe(o, S, C, self.run)
        o[:, -1] = self.run.slot / self.run.slots
        return o.copy()

    def designs(self, actions) -> np.ndarray:
        """The designs of ``actions`` (N, action_dim) (module docstring)."""
        a = np.asarray(actions, dtype=np.float64) if np.asarray(actions).dtype.kind in "fiu" \
            else None
        if a is None:
            raise ParameterError(f"actions of dtype {np.asarray(actions).dtype} are not "
                                 "allowed; allowed: real numbers")
        if a.shape != (self.num_envs, self.action_dim):
            raise ParameterError(f"actions of shape {a.shape} are not allowed; allowed: "
                                 f"({self.num_envs}, {self.action_dim})")
        if not np.isfinite(a).all():
            i = int(np.argwhere(~np.isfinite(a))[0][0])
            raise ParameterError(f"action of environment {i} is {a[i].tolist()!r}; allowed: "
                                 "finite numbers")
        if self.action_mode == "position":
            return self._gym.position(a)
        return self._gym.design(np.clip(a, -1.0, 1.0), self.run.context_buffer(), self.run,
                                self.action_dim)

    def step(self, actions) -> np.ndarray:
        """Run one slot with ``actions``; the rewards (N,)."""
        out = self.run.step(self.designs(actions))
        return self.rewards(out)

    def rewards(self, out: np.ndarray) -> np.ndarray:
        """Rewards of the output rows ``out`` of a slot (module docstring)."""
        if self.reward in self._col:
            r = out[:, self._col[self.reward]]
        else:
            al = self.alpha
            sp = 0.0
            for e, t in self._err_pos:
                d = out[:, e] - out[:, t]
                sp = sp + d * d
            sv = 0.0
            for e, t in self._err_vel:
                d = out[:, e] - out[:, t]
                sv = sv + d * d
            r = al * sp + (1.0 - al) * sv
        return -r / self.bound


class _TrackingEnv(gymnasium.Env):
    """One trial of the closed loop per episode (module docstring); kwargs of
    :class:`TrackingCore`."""

    metadata = {"render_modes": []}
    geometry = "line"

    def __init__(self, **kwargs):
        self.core = TrackingCore(self.geometry, 1, **kwargs)
        self.observation_space = self.core.observation_space()
        self.action_space = self.core.action_space()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self.core.reset(seed)[0], {}

    def step(self, action):
        a = np.asarray(action)
        if a.dtype.kind in "fiu":
            a = a.reshape(1, -1) if a.size == self.core.action_dim else a
        reward = self.core.step(a)
        obs = self.core.observations()[0]
        return obs, float(reward[0]), False, bool(self.core.done), {}


class LineTrackingEnv(_TrackingEnv):
    """``uavisac/LineTracking-v0``: one line trial per episode."""

    geometry = "line"


class PlaneTrackingEnv(_TrackingEnv):
    """``uavisac/PlaneTracking-v0``: one plane trial per episode."""

    geometry = "plane"


class _TrackingVectorEnv(VectorEnv):
    """N trials on the stepped engine, next-step autoreset (Gymnasium's default: the step
    after an episode's last returns the first observation of the next episode, reward 0,
    and ignores its actions). Episodes of all sub-environments have the same length, so they
    end and restart together."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    geometry = "line"

    def __init__(self, num_envs: int = 1, **kwargs):
        kwargs.pop("max_episode_steps", None)  # the horizon is the scenario's slots
        self.core = TrackingCore(self.geometry, num_envs, **kwargs)
        self.num_envs = self.core.num_envs
        self.single_observation_space = self.core.observation_space()
        self.single_action_space = self.core.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._autoreset = False
        return self.core.reset(seed), {}

    def step(self, actions):
        n = self.num_envs
        if self._autoreset:
            self._autoreset = False
            obs = self.core.reset()
            return obs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), {}
        rewards = self.core.step(actions)
        done = self.core.done
        self._autoreset = done
        return (self.core.observations(), rewards, np.zeros(n, bool), np.full(n, done), {})


class LineTrackingVectorEnv(_TrackingVectorEnv):
    """``uavisac/LineTracking-v0`` as a vector environment of N line trials."""

    geometry = "line"


class PlaneTrackingVectorEnv(_TrackingVectorEnv):
    """``uavisac/PlaneTracking-v0`` as a vector environment of N plane trials."""

    geometry = "plane"


__all__ = ["ACTION_MODES", "GYM_GEOMETRIES", "GymGeometry", "LineTrackingEnv",
           "LineTrackingVectorEnv", "OBSERVATION_FIELDS", "PlaneTrackingEnv",
           "PlaneTrackingVectorEnv", "REWARDS", "TrackingCore"]
