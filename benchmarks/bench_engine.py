"""Monte Carlo engine benchmarks, side by side in one run (medians and ratios).

Measures, on this machine:

1. engine throughput (trial-steps/s, in-process, compiled code only) for every policy at
   1e4 trials × 1e3 slots (targets: ``proposed`` >= 5e6/s, ``receding-horizon`` >= 2e5/s,
   issue 9; its ratio to ``proposed`` is printed, both measured in the same run);
2. the single-trial reference loop (``simulate``) per trial-step;
3. the whole ``uavisac montecarlo`` process for 2e4 × 500 (start-up, imports, cache loading
   or compilation, writing outputs), per trial-step, and its ratio to 2 (target >= 1000×);
4. peak RSS of a stats-only ``uavisac montecarlo`` process for 1e5 × 1e3 (target <= 300 MB),
   reported by the child itself (``resource.getrusage(RUSAGE_SELF).ru_maxrss``);
5. the real-time tracker, µs per slot (``step``, and ``step_raw`` without result objects;
   target <= 20 µs), beside a filterpy ``ExtendedKalmanFilter`` loop with the same model
   (predict + update only, no design) per step.

Usage: ``.venv/bin/python benchmarks/bench_engine.py [--quick] [--engine-only] [--repeats 3]``.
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
from pathlib import Path

import numpy as np

from uavisac.design.policies import POLICIES
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.engine.realtime import RealTimeTracker
from uavisac.params import SystemParams
from uavisac.simulation.closed_loop import TRACE_FIELDS
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate

COL = {name: i for i, name in enumerate(TRACE_FIELDS)}

RSS_CHILD = """
import resource, sys
from uavisac.cli.main import main
try:
    main(sys.argv[1:])
finally:
    print("MAXRSS_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
"""


def median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def bench_engine(trials, slots, repeats):
    rates = {}
    for p in POLICIES:
        run_montecarlo(policy=p, trials=64, slots=10)  # compile or load
        rs = [run_montecarlo(policy=p, trials=trials, slots=slots, seed=r).trial_steps_per_s
              for r in range(repeats)]
        rates[p] = statistics.median(rs)
    return rates


def bench_simulate(slots, repeats):
    per = {}
    for p in POLICIES:
        simulate(policy=p, scenario=Scenario(slots=5))
        t = median_time(lambda p=p: simulate(policy=p, scenario=Scenario(slots=slots)), repeats)
        per[p] = t / slots
    return per


def bench_cli(trials, slots, repeats):
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "uavisac", "montecarlo", "--trials", str(trials),
               "--slots", str(slots), "--quiet", "--out", d]
        subprocess.run(cmd, check=True, capture_output=True)  # ensure the cache is warm

        def run():
            subprocess.run(cmd, check=True, capture_output=True)

        t = median_time(run, repeats)
        summary = json.loads((Path(d) / "summary.json").read_text())
    return t, summary


def bench_rss(trials, slots):
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-c", RSS_CHILD, "montecarlo", "--trials", str(trials),
               "--slots", str(slots), "--quiet", "--out", d]
        t = time.perf_counter()
        r = subprocess.run(cmd, check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t
    kb = int(r.stderr.split("MAXRSS_KB")[1].split()[0])
    return kb / 1024.0, wall


def _measurements(slots=200):
    ref = simulate(scenario=Scenario(slots=slots), seed=2).trace
    y = ref[:, [COL["meas_elev_rad"], COL["meas_delay_s"], COL["meas_doppler_hz"]]]
    return ref, y


def bench_realtime(n_steps, repeats):
    ref, y = _measurements()
    params = SystemParams()
    out = {}
    for name in ("step", "step_raw"):
        def run(name=name):
            trk = RealTimeTracker(params, "proposed", None, ref[0, [COL["est_pos_m"],
                                  COL["est_vel_mps"]]], np.eye(2), -20.0, 10.0)
            trk.plan()
            m = len(y) - 1
            t = time.perf_counter()
            if name == "step":
                for i in range(n_steps):
                    trk.step(y[1 + i % m])
            else:
                for i in range(n_steps):
                    yi = y[1 + i % m]
                    trk.step_raw(yi[0], yi[1], yi[2])
            return time.perf_counter() - t

        run()
        out[name] = statistics.median(run() for _ in range(repeats)) / n_steps
    return out


def bench_filterpy(n_steps, repeats):
    from filterpy.kalman import ExtendedKalmanFilter

    from uavisac.model.motion import process_noise_cov, transition_matrix
    from uavisac.model.radar import jacobian, measurement, noise_variances

    params = SystemParams()
    k = params.constants()
    ref, y = _measurements()
    G = transition_matrix(params.slot_s)
    Q = process_noise_cov(params.slot_s, params.process_noise)

    def hx(s):
        return np.array(measurement(s[0], s[1], k))

    def hjac(s):
        return jacobian(s[0], s[1], k)

    def run():
        f = ExtendedKalmanFilter(dim_x=2, dim_z=3)
        f.x = ref[0, [COL["est_pos_m"], COL["est_vel_mps"]]].copy()
        f.P = np.eye(2)
        f.F = G
        f.Q = Q
        m = len(y) - 1
        t = time.perf_counter()
        for i in range(n_steps):
            f.predict()
            f.R = np.diag(noise_variances(f.x[0], k))
            f.update(y[1 + i % m], hjac, hx)
            if not np.all(np.isfinite(f.x)):  # keep the loop numerically alive
                f.x = ref[0, [COL["est_pos_m"], COL["est_vel_mps"]]].copy()
                f.P = np.eye(2)
        return time.perf_counter() - t

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # filterpy's LinAlgWarning (cond(S) ~ 1e24) each step
        run()
        return statistics.median(run() for _ in range(repeats)) / n_steps


def bench_conventional(n_slots, repeats):
    """A conventional per-trial Python loop: filterpy EKF + the paper's SCA, per slot.

    What the issue's "about 450 µs per slot for EKF plus SCA design" describes: truth and
    measurements drawn with NumPy's Generator, the design by the paper's SCA
    (``solve_p1_sca`` run as plain Python), the filter by filterpy's ExtendedKalmanFilter.
    """
    from filterpy.kalman import ExtendedKalmanFilter

    from uavisac.design.p1 import DEFAULT_MAX_ITER, DEFAULT_TOL_M, solve_p1_sca
    from uavisac.model.motion import process_noise_cov, transition_matrix
    from uavisac.model.radar import jacobian, measurement, noise_variances

    params = SystemParams()
    k = params.constants()
    dt = params.slot_s
    G = transition_matrix(dt)
    Q = process_noise_cov(dt, params.process_noise)
    L = np.linalg.cholesky(Q)

    def run():
        rng = np.random.default_rng(1)
        f = ExtendedKalmanFilter(dim_x=2, dim_z=3)
        f.x = np.array([20.0, 0.0])
        f.P = np.eye(2)
        f.Q = Q
        obj = np.array([0.0, 10.0])
        uav = np.array([-20.0, 10.0])
        t = time.perf_counter()
        for _ in range(n_slots):
            mp = G @ f.P @ G.T + Q
            r = np.linalg.inv(mp)
            eta = f.x[0] + f.x[1] * dt + uav[1] * dt
            xd, _, _ = solve_p1_sca(eta, f.x[0], r[0, 0], r[0, 1], r[1, 1], 0.5,
                                    f.x[0] + f.x[1] * dt, DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
            v_new = (eta - xd) / dt
            dv = v_new - uav[1]
            uav = np.array([uav[0] + v_new * dt, v_new])
            f.F = G
            f.B = np.eye(2)
            f.predict(u=-np.array([dv * dt, dv]))
            obj = G @ obj + L @ rng.standard_normal(2)
            x, v = obj - uav
            y = np.array(measurement(x, v, k)) + np.sqrt(noise_variances(x, k)) * \
                rng.standard_normal(3)
            f.R = np.diag(noise_variances(f.x[0], k))
            f.update(y, lambda s: jacobian(s[0], s[1], k), lambda s: np.array(
                measurement(s[0], s[1], k)))
        return time.perf_counter() - t

    import warnings

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # filterpy's LinAlgWarning (cond(S) ~ 1e24) each slot
        run()
        return statistics.median(run() for _ in range(repeats)) / n_slots


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10x smaller sizes")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--engine-only", action="store_true", help="only measurement 1")
    a = ap.parse_args()
    s = 10 if a.quick else 1
    import numba

    print(f"numba {numba.__version__}, threads {numba.get_num_threads()}, "
          f"cpus {os.cpu_count()}, load {os.getloadavg()[0]:.2f}")
    rates = bench_engine(10_000 // s, 1000, a.repeats)
    targets = {"proposed": 5e6, "receding-horizon": 2e5}
    if a.engine_only:
        for p, r in rates.items():
            t = targets.get(p)
            print(f"engine {p:18s} {r:12.4g} trial-steps/s  {r / rates['proposed']:.4f} x proposed"
                  + (f"  target >= {t:.0e} {'OK' if r >= t else 'MISSED'}" if t else ""))
        print(f"load at the end {os.getloadavg()[0]:.2f}")
        return
    sim = bench_simulate(200, a.repeats)
    cli_trials, cli_slots = 20_000 // s, 500
    cli_t, cli_summary = bench_cli(cli_trials, cli_slots, a.repeats)
    rss_mb, rss_wall = bench_rss(100_000 // s, 1000)
    rt = bench_realtime(20_000, a.repeats)
    fp = bench_filterpy(2_000, a.repeats)
    conv = bench_conventional(300, a.repeats)

    print(f"\n{'measurement':58s} {'value':>14s}  {'target / ratio':s}")
    print("-" * 100)
    for p, r in rates.items():
        t = targets.get(p)
        tgt = f">= {t:.0e} {'OK' if r >= t else 'MISSED'}" if t else ""
        print(f"{'engine ' + p + f' {10_000 // s}x1000 (trial-steps/s)':58s} {r:14.4g}  "
              f"{tgt}  (vs simulate: {r * sim[p]:.0f}x, {r / rates['proposed']:.3f}x proposed)")
    for p, t in sim.items():
        print(f"{'simulate single-trial loop ' + p + ' (us/trial-step)':58s} {t * 1e6:14.4g}")
    per_step = cli_t / (cli_trials * cli_slots)
    ratio = sim["proposed"] / per_step
    print(f"{f'CLI process {cli_trials}x{cli_slots} proposed, wall (s)':58s} {cli_t:14.4g}  "
          f"in-process {cli_summary['trial_steps_per_s']:.3g}/s, "
          f"compile/load {cli_summary['compile_s']:.2f} s")
    print(f"{'CLI process per trial-step (us)':58s} {per_step * 1e6:14.4g}  "
          f"{ratio:.0f}x faster than simulate ({'OK' if ratio >= 1000 else 'MISSED'} >= 1000x)")
    print(f"{'conventional loop: filterpy EKF + paper SCA (us/slot)':58s} {conv * 1e6:14.4g}  "
          f"CLI process is {conv / per_step:.0f}x faster per trial-step")
    print(f"{f'peak RSS, CLI {100_000 // s}x1000 stats only (MB)':58s} {rss_mb:14.4g}  "
          f"<= 300 {'OK' if rss_mb <= 300 else 'MISSED'} (wall {rss_wall:.1f} s)")
    print(f"{'realtime RealTimeTracker.step (us/slot)':58s} {rt['step'] * 1e6:14.4g}  "
          f"<= 20 {'OK' if rt['step'] <= 20e-6 else 'MISSED'}")
    print(f"{'realtime RealTimeTracker.step_raw (us/slot)':58s} {rt['step_raw'] * 1e6:14.4g}")
    print(f"{'filterpy ExtendedKalmanFilter predict+update (us/step)':58s} {fp * 1e6:14.4g}  "
          f"tracker step is {fp / rt['step']:.1f}x faster (incl. design)")


if __name__ == "__main__":
    main()
