"""PPO (Stable-Baselines3) on ``uavisac/LineTracking-v0``, compared with the built-in policies.

Needs the optional extra ``uavisac[rl]`` (stable-baselines3, which pulls in PyTorch)::

    pip install 'uavisac[rl]'
    python examples/rl_ppo.py --timesteps 2000000 --num-envs 256 --out runs/ppo

It trains PPO (observations normalised by ``VecNormalize``) for ``--timesteps``
environment steps on N line trials stepped together by the stepped engine (an adapter
presents ``uavisac.gym``'s core as a Stable-Baselines3 ``VecEnv``), then plays the trained
policy (deterministic actions) on trials 0..T−1 of ``--seed`` and compares its mean weighted
actual PCRB per slot with ``proposed``, ``fixed-angle`` and ``receding-horizon`` on the same
trials (the first episode of the vector environment with seed S is trials 0..N−1 of
``montecarlo --seed S``), and with a uniformly random action. It writes
``ppo_vs_builtins.png`` and ``ppo_vs_builtins.json`` to ``--out``. Only its argument
parsing is tested in CI.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=1_000_000,
                    help="PPO training budget, environment steps (default 1e6)")
    ap.add_argument("--num-envs", type=int, default=256,
                    help="trials stepped together while training (default 256)")
    ap.add_argument("--slots", type=int, default=100, help="episode length (default 100)")
    ap.add_argument("--n-steps", type=int, default=128,
                    help="PPO rollout steps per environment and update (default 128)")
    ap.add_argument("--batch-size", type=int, default=1024,
                    help="PPO minibatch size (default 1024)")
    ap.add_argument("--eval-trials", type=int, default=1024,
                    help="trials of the comparison (default 1024)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the comparison (default 1)")
    ap.add_argument("--train-seed", type=int, default=0, help="seed of training (default 0)")
    ap.add_argument("--out", type=Path, default=Path("runs/ppo"), help="output directory")
    return ap.parse_args(argv)


def sb3_vec_env(core):
    """A Stable-Baselines3 ``VecEnv`` over a :class:`uavisac.gym.TrackingCore` (same-step
    autoreset, as Stable-Baselines3 expects: the final observation in ``infos``)."""
    from stable_baselines3.common.vec_env import VecEnv

    class TrackingVecEnv(VecEnv):
        def __init__(self):
            super().__init__(core.num_envs, core.observation_space(), core.action_space())
            self._actions = None

        def reset(self):
            return core.reset().astype(np.float32)

        def step_async(self, actions):
            self._actions = actions

        def step_wait(self):
            rewards = core.step(self._actions).astype(np.float32)
            obs = core.observations().astype(np.float32)
            dones = np.full(self.num_envs, core.done)
            infos = [{} for _ in range(self.num_envs)]
            if core.done:
                for i, info in enumerate(infos):
                    info["terminal_observation"] = obs[i]
                    info["TimeLimit.truncated"] = True
                obs = core.reset().astype(np.float32)
            return obs, rewards, dones, infos

        def close(self):
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(self, attr_name)] * self.num_envs

        def set_attr(self, attr_name, value, indices=None):
            setattr(self, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [None] * self.num_envs

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * self.num_envs

    return TrackingVecEnv()


def evaluate(core, act):
    """Mean weighted actual PCRB per slot of one episode of ``core`` under ``act(obs)``."""
    obs = core.reset(core.run.seed)
    rows = []
    while not core.done:
        core.step(act(obs))
        rows.append(-core.rewards(core.run.outputs).mean() * core.bound)
        obs = core.observations()
    return np.array(rows)


def main(argv=None):
    args = parse_args(argv)
    from stable_baselines3 import PPO  # the optional extra uavisac[rl]

    from uavisac.bounds.steady_state import steady_state
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.gym import TrackingCore
    from uavisac.params import SystemParams
    from uavisac.simulation.scenario import Scenario

    params = SystemParams()
    scen = Scenario(slots=args.slots)
    from stable_baselines3.common.vec_env import VecNormalize

    train = TrackingCore("line", args.num_envs, params, scen, seed=args.train_seed)
    venv = VecNormalize(sb3_vec_env(train), norm_obs=True, norm_reward=False)
    model = PPO("MlpPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size,
                seed=args.train_seed, verbose=1)
    model.learn(total_timesteps=args.timesteps)
    venv.training = False

    ev = TrackingCore("line", args.eval_trials, params, scen, seed=args.seed)
    curves = {"ppo": evaluate(ev, lambda o: model.predict(
        venv.normalize_obs(o.astype(np.float32)), deterministic=True)[0])}
    rng = np.random.default_rng(args.seed)
    curves["random"] = evaluate(ev, lambda o: rng.uniform(-1, 1, (len(o), 1)))
    for name in ("proposed", "fixed-angle", "receding-horizon"):
        mc = run_montecarlo(params, scen, name, trials=args.eval_trials, seed=args.seed)
        curves[name] = mc.stats["mean_pcrb_weighted_actual"].values[1:]
    b = steady_state(params).pcrb_weighted
    summary = {name: {"mean_pcrb_weighted_actual": float(c.mean()),
                      "episode_return": float(-c.sum() / b)} for name, c in curves.items()}
    summary["budget_timesteps"] = args.timesteps
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "ppo_vs_builtins.json").write_text(json.dumps(summary, indent=2))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, c in curves.items():
        ax.semilogy(np.arange(1, len(c) + 1), c, label=name)
    ax.axhline(b, color="k", ls=":", label="b(x_ss)")
    ax.set_xlabel("slot")
    ax.set_ylabel("mean weighted actual PCRB")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "ppo_vs_builtins.png", dpi=150)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
