"""Plane-geometry benchmarks beside the line geometry, side by side in one run (medians).

1. engine throughput (trial-steps/s, compiled loops only, all cores) of the line geometry's
   ``proposed`` (target stays >= 5e6/s) and ``receding-horizon`` (>= 2e5/s), and of the
   plane's ``proposed`` (target >= 1e6/s),
   ``fixed-angle``, ``right-above`` and ``receding-horizon`` (issue 9's target for the
   policy, measured in the line: >= 2e5/s; run with 1/8 of the trials, its plan-cost
   evaluations per slot printed), and the plane's ``proposed`` with climbing;
2. the plane real-time tracker, µs per slot (``PlaneRealTimeTracker.step``, target <= 50 µs),
   with ``proposed`` and ``receding-horizon`` (driven by the measurements of a ``proposed``
   trace), beside the line tracker;
3. the cold compile time of the engine (both geometries in one loop), in a child process
   with an empty numba cache.

Usage: ``.venv/bin/python benchmarks/bench_plane.py [--quick] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from uavisac.engine.montecarlo import run_montecarlo
from uavisac.engine.realtime import PlaneRealTimeTracker, RealTimeTracker
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate

CASES = (
    ("line proposed", "line", "proposed", {}),
    ("line receding-horizon", "line", "receding-horizon", {}),
    ("plane proposed", "plane", "proposed", {}),
    ("plane fixed-angle", "plane", "fixed-angle", {}),
    ("plane right-above", "plane", "right-above", {}),
    ("plane receding-horizon", "plane", "receding-horizon", {}),
    ("plane proposed, climbing", "plane", "proposed",
     {"max_climb_mps": 5.0, "min_altitude_m": 20.0, "max_altitude_m": 150.0}),
)


def bench_engine(trials, slots, repeats):
    out = {}
    evals = {}
    for label, geometry, policy, changes in CASES:
        p = SystemParams(**changes)
        scen = Scenario(geometry=geometry, slots=slots)
        run_montecarlo(p, scen, policy, 0.5, trials=64, slots=5)  # compile / load
        n = trials // 8 if policy == "receding-horizon" else trials
        runs = [run_montecarlo(p, scen, policy, 0.5, trials=n, seed=r) for r in range(repeats)]
        out[label] = statistics.median(r.trial_steps_per_s for r in runs)
        if policy == "receding-horizon":
            evals[label] = float(runs[0].stats["mean_design_iters"][1:].mean())
    for g in ("line", "plane"):
        out[f"{g} receding-horizon / {g} proposed"] = (out[f"{g} receding-horizon"]
                                                       / out[f"{g} proposed"])
    out["plan-cost evaluations per slot"] = evals
    return out


def bench_trackers(slots, repeats):
    p = SystemParams()
    out = {}
    line = simulate(p, Scenario(slots=slots), "proposed", 0.5, seed=1)
    plane = simulate(p, Scenario(geometry="plane", slots=slots), "proposed", 0.5, seed=1)
    for label in ("line", "plane", "plane receding-horizon"):
        policy = "receding-horizon" if label == "plane receding-horizon" else "proposed"
        ts = []
        for _ in range(repeats):
            if label == "line":
                c = line.column
                trk = RealTimeTracker(p, "proposed", 0.5, [c("est_pos_m")[0],
                                                           c("est_vel_mps")[0]],
                                      np.eye(2), c("uav_pos_m")[0], c("uav_vel_mps")[0])
                ys = [(c("meas_elev_rad")[n], c("meas_delay_s")[n], c("meas_doppler_hz")[n])
                      for n in range(1, slots + 1)]
            else:
                c = plane.column
                trk = PlaneRealTimeTracker(
                    p, policy, 0.5, [c("est_x_m")[0], c("est_y_m")[0], c("est_vx_mps")[0],
                                         c("est_vy_mps")[0]], np.eye(4),
                    (c("uav_x_m")[0], c("uav_y_m")[0]), (c("uav_vx_mps")[0], 0.0))
                ys = [(c("meas_elev_rad")[n], c("meas_azim_rad")[n], c("meas_delay_s")[n],
                       c("meas_doppler_hz")[n]) for n in range(1, slots + 1)]
            trk.plan()
            t = time.perf_counter()
            for y in ys:
                trk.step(y)
            ts.append((time.perf_counter() - t) / slots * 1e6)
        out[label] = statistics.median(ts)
    return out


def cold_compile_s():
    code = ("import time; t = time.perf_counter(); from uavisac.engine import run_montecarlo; "
            "run_montecarlo(trials=1, slots=1); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=env, check=True)
    return float(r.stdout.split()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    trials, slots = (2000, 100) if a.quick else (10_000, 200)
    res = {"engine_trial_steps_per_s": bench_engine(trials, slots, a.repeats),
           "tracker_us_per_slot": bench_trackers(200, a.repeats),
           "cold_compile_s": cold_compile_s(),
           "trials": trials, "slots": slots, "load_avg_start": os.getloadavg()[0]}
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
