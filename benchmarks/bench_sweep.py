"""Sweep speed-up: 1 local worker against 2, on a 12-point sweep like the issue's example.

Run by hand: ``.venv/bin/python benchmarks/bench_sweep.py [--trials T] [--slots N]
[--repeats R]``. Both clusters are started (and their workers have loaded the compiled
engine) before timing; the runs alternate 1, 2, 1, 2, ... so that drifts in machine load hit
both alike. Prints the median sweep time per worker count, the ratio, and the time of one
cold run per worker count (cluster start and engine loading included). The default
trials × slots makes one point (proposed policy) take about 1 s on one core.

The target: 2 workers at least 1.7x faster than one.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path


def _machine_busy() -> float:
    """CPU seconds all cores spent busy since boot."""
    import psutil

    t = psutil.cpu_times()
    return sum(t) - t.idle - getattr(t, "iowait", 0.0)


def _tree_cpu() -> float:
    """CPU seconds of this process and its live descendants (clients, workers)."""
    import psutil

    me = psutil.Process()
    total = 0.0
    for p in [me, *me.children(recursive=True)]:
        try:
            c = p.cpu_times()
            total += c.user + c.system
        except psutil.NoSuchProcess:
            pass
    return total


def spec_data(trials: int, slots: int) -> dict:
    return {"trials": trials, "slots": slots, "seed": 7,
            "grid": {"altitude_m": [30, 50, 80], "alpha": [0.2, 0.8],
                     "policy": ["proposed", "right-above"]}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4096)
    ap.add_argument("--slots", type=int, default=600)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    from distributed import Client

    from uavisac.sweep import parse_spec, run_sweep
    from uavisac.sweep.runner import local_cluster
    from uavisac.sweep.worker import warm_up

    warm_up()  # compile the engine once here, so that the workers only load the cache
    spec = parse_spec(spec_data(args.trials, args.slots))
    steps = spec.n_points * spec.trials * spec.slots
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        cold = {}
        for n in (1, 2):
            t0 = time.perf_counter()
            run_sweep(spec, tmp / f"cold{n}.zarr", workers=n)
            cold[n] = time.perf_counter() - t0
        clusters = {n: local_cluster(n) for n in (1, 2)}
        clients = {n: Client(c) for n, c in clusters.items()}
        for c in clients.values():
            c.run(warm_up)
        times: dict[int, list[float]] = {1: [], 2: []}
        busy0, own0, t_all = _machine_busy(), _tree_cpu(), time.perf_counter()
        for r in range(args.repeats):
            for n in (1, 2):
                store = tmp / f"run{n}-{r}.zarr"
                t0 = time.perf_counter()
                run_sweep(spec, store, client=clients[n])
                times[n].append(time.perf_counter() - t0)
                shutil.rmtree(store)
        other = (_machine_busy() - busy0) - (_tree_cpu() - own0)
        t_all = time.perf_counter() - t_all
        for n in (1, 2):
            clients[n].close()
            clusters[n].close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    med = {n: statistics.median(t) for n, t in times.items()}
    print(f"sweep: {spec.n_points} points x {spec.trials} trials x {spec.slots} slots "
          f"= {steps:.3g} trial-steps, {args.repeats} repeats (warm clusters)")
    for n in (1, 2):
        print(f"  {n} worker(s): median {med[n]:.2f} s  (runs: "
              f"{', '.join(f'{t:.2f}' for t in times[n])})  {steps / med[n]:.3g} trial-steps/s"
              f"  cold run incl. cluster start {cold[n]:.2f} s")
    ratio = med[1] / med[2]
    best = min(times[1]) / min(times[2])
    print(f"  speed-up 2 vs 1 workers: {ratio:.2f}x of the medians (target >= 1.7x), "
          f"{best:.2f}x of the best runs, cold: {cold[1] / cold[2]:.2f}x")
    share = other / (t_all * (os.cpu_count() or 1))
    print(f"  other processes used {max(other, 0.0):.1f} core-s during the timed runs "
          f"({100 * max(share, 0.0):.0f} % of the machine)"
          + ("  -- the machine was not quiet: the numbers are not clean" if share > 0.05
             else ""))


if __name__ == "__main__":
    main()
