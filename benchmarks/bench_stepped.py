"""The stepped engine and the Gymnasium vector environments: throughput and Python overhead.

Measures, on this machine (short runs; the machine is shared, so read the ratios):

1. trial-steps/s (2 and 1 numba threads) of ``gymnasium.make_vec(ID, num_envs=N, vectorization_mode=
   "vector_entry_point")`` stepped by a NumPy policy (fixed-angle computed from the
   observations, ``action_mode="position"``), line and plane, at N = 4096 (targets of issue
   19: >= 2e6 line, >= 5e5 plane), beside the compiled engine running the built-in
   ``fixed-angle`` on the same trials and slots (``run_montecarlo``, its in-loop rate);
2. the time of one slot against N for the line (N = 64 .. 16384), and the part of it spent
   outside the compiled step loop (Python: the policy, the action mapping, the checks, the
   observations and rewards; the compiled loop is timed around its call), with its share;
3. the episode return (sum of the rewards, -weighted actual PCRB / b(x_ss) per slot) of a
   uniformly random normalised action against that of ``proposed`` and ``fixed-angle`` on
   the same trials (``--returns``).

Every rate excludes compilation (a warm-up episode first); medians of ``--repeats``.

Usage: ``.venv/bin/python benchmarks/bench_stepped.py [--repeats 3] [--slots 100]
[--returns]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

import uavisac.gym  # noqa: F401  (registers the environments)
from uavisac.design.sp1 import optimal_state
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.params import SystemParams
from uavisac.simulation.batch import project_feasible_batch
from uavisac.simulation.scenario import Scenario


def line_policy(p, alpha):
    """Fixed-angle from line observations (x̂, v̂, M, v_A, lo, hi, n/N)."""
    x_star = optimal_state(p, alpha).x_star_m
    dt = p.slot_s

    def act(obs):
        eta = obs[:, 0] + (obs[:, 1] + obs[:, 5]) * dt
        return np.clip(np.where(eta >= 0, x_star, -x_star), obs[:, 6], obs[:, 7])[:, None]

    return act


def plane_policy(p, alpha):
    """Fixed-angle from plane observations (x* along the bearing of r̂, projected)."""
    x_star = optimal_state(p, alpha).x_star_m

    def act(obs):
        n = np.hypot(obs[:, 0], obs[:, 1])
        n = np.where(n > 0, n, 1.0)
        x, y = project_feasible_batch(x_star * obs[:, 0] / n, x_star * obs[:, 1] / n,
                                      obs[:, 17], obs[:, 18], obs[:, 19], obs[:, 20])
        return np.stack([x, y], axis=1)

    return act


def env_rate(env_id, n, slots, act, repeats, threads=None):
    """(median trial-steps/s, median s per step, median s per step outside the compiled
    step loop) of the vector env stepped by ``act`` (the policy's NumPy time included)."""
    import gymnasium

    envs = gymnasium.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                              slots=slots, action_mode="position", threads=threads)
    run = envs.unwrapped.core.run
    compiled = run._fns["step"]
    spent = [0.0]

    def timed(*a):
        t = time.perf_counter()
        compiled(*a)
        spent[0] += time.perf_counter() - t

    run._fns = {**run._fns, "step": timed}
    obs, _ = envs.reset(seed=0)
    for _ in range(slots):  # warm-up episode (compiles or loads the loops)
        obs, *_ = envs.step(act(obs))
    rates, per_step, python = [], [], []
    for r in range(repeats):
        obs, _ = envs.reset(seed=r + 1)
        spent[0] = 0.0
        t0 = time.perf_counter()
        for _ in range(slots):
            obs, *_ = envs.step(act(obs))
        dt = time.perf_counter() - t0
        rates.append(n * slots / dt)
        per_step.append(dt / slots)
        python.append((dt - spent[0]) / slots)
    return statistics.median(rates), statistics.median(per_step), statistics.median(python)


def engine_rate(geometry, n, slots, repeats, threads):
    """Median in-loop trial-steps/s of the compiled engine's ``fixed-angle``."""
    scen = Scenario(geometry=geometry, slots=slots)
    run_montecarlo(scenario=scen, policy="fixed-angle", trials=64, slots=2)  # compile/load
    return statistics.median(
        run_montecarlo(scenario=scen, policy="fixed-angle", trials=n, seed=r,
                       threads=threads).trial_steps_per_s for r in range(repeats))


def returns(slots, n):
    """Episode returns of a random action, proposed and fixed-angle on trials 0..n-1."""
    import gymnasium

    from uavisac.bounds.steady_state import steady_state

    p = SystemParams()
    envs = gymnasium.make_vec("uavisac/LineTracking-v0", num_envs=n,
                              vectorization_mode="vector_entry_point", slots=slots)
    envs.reset(seed=0)
    envs.action_space.seed(0)
    total = np.zeros(n)
    for _ in range(slots):
        _, rew, *_ = envs.step(envs.action_space.sample())
        total += rew
    out = {"random": float(total.mean())}
    b = steady_state(p).pcrb_weighted
    for name in ("proposed", "fixed-angle"):
        mc = run_montecarlo(p, Scenario(slots=slots), name, trials=n, seed=0)
        out[name] = float(-mc.stats["mean_pcrb_weighted_actual"].values[1:].sum() / b)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--slots", type=int, default=100)
    ap.add_argument("--returns", action="store_true")
    args = ap.parse_args()
    p = SystemParams()
    res = {"load_start": os.getloadavg()[0]}
    n = 4096
    for geometry, env_id, act in (("line", "uavisac/LineTracking-v0", line_policy(p, p.alpha)),
                                  ("plane", "uavisac/PlaneTracking-v0",
                                   plane_policy(p, p.alpha))):
        for threads in (2, 1):
            rate, _, _ = env_rate(env_id, n, args.slots, act, args.repeats, threads)
            eng = engine_rate(geometry, n, args.slots, args.repeats, threads)
            key = f"{geometry}_{threads}threads"
            res[key] = {"env_trial_steps_per_s": rate, "engine_trial_steps_per_s": eng,
                        "env_over_engine": rate / eng}
            print(key, json.dumps(res[key]), flush=True)
    sizes = [64, 256, 1024, 4096, 16384]
    t, py = [], []
    for m in sizes:
        _, s, o = env_rate("uavisac/LineTracking-v0", m, max(20, args.slots // 5),
                           line_policy(p, p.alpha), args.repeats)
        t.append(s)
        py.append(o)
    res["scaling"] = {"N": sizes, "us_per_step": [1e6 * x for x in t],
                      "python_us_per_step": [1e6 * x for x in py],
                      "python_share": [o / x for o, x in zip(py, t, strict=True)]}
    print("scaling", json.dumps(res["scaling"]), flush=True)
    if args.returns:
        res["returns"] = returns(args.slots, n)
        print("returns", json.dumps(res["returns"]), flush=True)
    res["load_end"] = os.getloadavg()[0]
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
