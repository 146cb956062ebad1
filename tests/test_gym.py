"""The Gymnasium environments (issue 19): registered IDs, ``check_env``, the vector
environment on the stepped engine (its first episode is trials 0..N−1 of ``montecarlo``,
next-step autoreset), the action mappings and bad actions."""

from __future__ import annotations

import runpy
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import uavisac.gym  # noqa: E402  (registers the environments)
from uavisac.bounds.steady_state import steady_state  # noqa: E402
from uavisac.engine.montecarlo import run_montecarlo  # noqa: E402
from uavisac.engine.stepped import SteppedRun  # noqa: E402
from uavisac.gym.envs import OBSERVATION_FIELDS  # noqa: E402
from uavisac.params import ParameterError, SystemParams  # noqa: E402
from uavisac.simulation import closed_loop as cl  # noqa: E402
from uavisac.simulation.scenario import Scenario  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SLOTS = 8


@pytest.mark.parametrize("env_id", uavisac.gym.ENV_IDS)
def test_check_env_passes(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(env_id, slots=SLOTS)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # only the (documented) unbounded observation space is remarked on
    assert all("infinity" in str(w.message) for w in caught), [str(w.message) for w in caught]
    obs, _ = env.reset(seed=1)
    assert obs.shape == (len(OBSERVATION_FIELDS[env.unwrapped.core.geometry]),)
    for n in range(SLOTS):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert not terminated and truncated == (n == SLOTS - 1)
        assert np.isfinite(reward) and reward < 0


@pytest.mark.parametrize("env_id", uavisac.gym.ENV_IDS)
def test_make_vec_gives_the_stepped_vector_env(env_id):
    from gymnasium.vector import AutoresetMode, VectorEnv

    envs = gymnasium.make_vec(env_id, num_envs=5, vectorization_mode="vector_entry_point",
                              slots=SLOTS)
    assert isinstance(envs.unwrapped, VectorEnv) and envs.num_envs == 5
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=3)
    assert obs.shape == (5, envs.single_observation_space.shape[0])
    assert obs in envs.observation_space
    a = envs.action_space.sample()
    obs, rew, term, trunc, _ = envs.step(a)
    assert rew.shape == term.shape == trunc.shape == (5,) and obs in envs.observation_space


def _fixed_angle_positions(obs, p, alpha):
    """Fixed-angle designs from line observations (independent of the kernels): the SP1 point
    x* on the side of η = x̂ + v̂ΔT + v_AΔT, clipped to [lo, hi]."""
    from uavisac.design.sp1 import optimal_state

    x_star = optimal_state(p, alpha).x_star_m
    eta = obs[:, 0] + obs[:, 1] * p.slot_s + obs[:, 5] * p.slot_s
    return np.clip(np.where(eta >= 0, x_star, -x_star), obs[:, 6], obs[:, 7])[:, None]


def test_an_episode_is_the_montecarlo_run_and_autoreset_starts_the_next_trials():
    p = SystemParams()
    n = 70
    envs = gymnasium.make_vec("uavisac/LineTracking-v0", num_envs=n,
                              vectorization_mode="vector_entry_point", slots=SLOTS,
                              action_mode="position")
    obs, _ = envs.reset(seed=5)
    rewards = []
    for k in range(SLOTS):
        obs, rew, term, trunc, _ = envs.step(_fixed_angle_positions(obs, p, p.alpha))
        rewards.append(rew.mean())
        assert not term.any() and trunc.all() == (k == SLOTS - 1)
    mc = run_montecarlo(p, Scenario(slots=SLOTS), "fixed-angle", trials=n, seed=5)
    bound = steady_state(p, p.alpha).pcrb_weighted
    expect = -mc.stats["mean_pcrb_weighted_actual"].values[1:] / bound
    np.testing.assert_allclose(rewards, expect, rtol=1e-9)
    # next step: the first observation of episode 2 (trials n..2n−1), reward 0, actions ignored
    obs, rew, term, trunc, _ = envs.step(np.full((n, 1), np.nan))
    assert np.all(rew == 0) and not term.any() and not trunc.any()
    second = SteppedRun(p, Scenario(slots=SLOTS), trials=n, seed=5, first_trial=n)
    np.testing.assert_array_equal(obs[:, 0], second.state[:, cl.S_XHAT])
    np.testing.assert_array_equal(obs[:, 8], 0.0)


def test_normalised_actions_span_the_feasible_set():
    envs = gymnasium.make_vec("uavisac/LineTracking-v0", num_envs=4,
                              vectorization_mode="vector_entry_point", slots=SLOTS)
    obs, _ = envs.reset(seed=2)
    core = envs.unwrapped.core
    envs.step(np.array([[-1.0], [1.0], [0.0], [7.0]], np.float32))
    design = core.run.outputs[:, cl.F_DESIGN]
    lo, hi = obs[:, 6], obs[:, 7]
    np.testing.assert_allclose(design, [lo[0], hi[1], 0.5 * (lo[2] + hi[2]), hi[3]],
                               rtol=1e-12)
    assert np.all(core.run.outputs[:, cl.F_PROJECTED] == 0.0)


def test_plane_normalised_actions_are_feasible():
    envs = gymnasium.make_vec("uavisac/PlaneTracking-v0", num_envs=64,
                              vectorization_mode="vector_entry_point", slots=SLOTS)
    envs.reset(seed=2)
    envs.action_space.seed(0)
    core = envs.unwrapped.core
    col = core.run.setup.geom.trace.index("projected")
    for _ in range(SLOTS):
        envs.step(envs.action_space.sample() * 1.5)  # beyond [-1, 1]: clipped
        assert np.all(core.run.outputs[:, col] == 0.0)


def test_bad_actions_and_options_are_refused():
    envs = gymnasium.make_vec("uavisac/LineTracking-v0", num_envs=3,
                              vectorization_mode="vector_entry_point", slots=SLOTS)
    envs.reset(seed=0)
    with pytest.raises(ParameterError, match=r"actions of shape \(3,\).*allowed: \(3, 1\)"):
        envs.step(np.zeros(3))
    with pytest.raises(ParameterError, match="action of environment 1 is"):
        envs.step(np.array([[0.0], [np.nan], [0.0]]))
    envs.step(np.zeros((3, 1)))  # nothing lost
    assert envs.unwrapped.core.run.slot == 1
    with pytest.raises(ParameterError, match="action_mode='angle'"):
        gymnasium.make("uavisac/LineTracking-v0", action_mode="angle")
    with pytest.raises(ParameterError, match="reward='snr'"):
        gymnasium.make("uavisac/PlaneTracking-v0", reward="snr")
    with pytest.raises(ParameterError, match="scenario geometry='line'"):
        gymnasium.make("uavisac/PlaneTracking-v0", scenario=Scenario())


def test_the_squared_error_reward():
    envs = gymnasium.make_vec("uavisac/LineTracking-v0", num_envs=3,
                              vectorization_mode="vector_entry_point", slots=SLOTS,
                              reward="squared_error", alpha=0.3)
    envs.reset(seed=0)
    _, rew, _, _, _ = envs.step(np.zeros((3, 1)))
    out = envs.unwrapped.core.run.outputs
    ep = out[:, cl.F_EST_POS] - out[:, cl.F_REL_POS]
    ev = out[:, cl.F_EST_VEL] - out[:, cl.F_REL_VEL]
    b = steady_state(SystemParams(), 0.3).pcrb_weighted
    np.testing.assert_allclose(rew, -(0.3 * ep**2 + 0.7 * ev**2) / b, rtol=1e-12)


def test_the_ppo_example_parses_its_arguments(monkeypatch, capsys):
    """Smoke test only: its arguments and its help (stable-baselines3 is not installed)."""
    monkeypatch.setattr(sys, "argv", ["rl_ppo.py", "--help"])
    with pytest.raises(SystemExit) as exc:
        runpy.run_path(str(ROOT / "examples" / "rl_ppo.py"), run_name="__main__")
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--timesteps" in text and "--num-envs" in text


def test_a_geometry_without_an_environment_is_refused_in_one_line():
    from uavisac.gym.envs import GYM_GEOMETRIES, TrackingCore

    assert "objects" not in GYM_GEOMETRIES
    with pytest.raises(ParameterError) as e:
        TrackingCore("objects", 2)
    msg = str(e.value)
    assert "\n" not in msg and "geometry='objects'" in msg and "line, plane" in msg
