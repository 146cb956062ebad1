"""The Monte Carlo engine of several source trees side by side, in one run (medians, ratios).

Each tree (``LABEL=SRC_DIR``, e.g. ``c1d3ddb=/work/wt-old/src``) gets one persistent worker
process with ``PYTHONPATH=SRC_DIR`` (so that tree's ``uavisac`` is imported) and the chosen
``NUMBA_NUM_THREADS``; after compiling (or loading) its engine, the workers are asked in
turn, round-robin, for one measurement each, ``--repeats`` times: interleaving spreads the
load of a shared machine evenly over the trees. The printed numbers are medians of the
in-process throughput (trial-steps/s of the compiled loops) and their ratio to the first
tree, and the process CPU time per trial-step (all threads; less sensitive to other jobs
taking the cores than the wall-clock rate) with its speed ratio to the first tree; the load
average is printed beside them.

Plane cases (``--plane``) run only in trees that have the plane geometry.

Usage::

    .venv/bin/python benchmarks/bench_line_side_by_side.py \\
        old=/work/wt-old/src new=src --threads 1 2 --trials 10000 --slots 200 --repeats 7
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

WORKER = r"""
import json, sys, time
t0 = time.perf_counter()
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.simulation.scenario import Scenario
import_s = time.perf_counter() - t0
def case(policy, geometry, trials, slots, seed):
    kw = {}
    if geometry != "line":
        kw["scenario"] = Scenario(geometry=geometry)
    c0 = time.process_time()
    r = run_montecarlo(policy=policy, trials=trials, slots=slots, seed=seed, **kw)
    return r, time.process_time() - c0
print(json.dumps({"ready": True, "import_s": import_s}), flush=True)
for line in sys.stdin:
    c = json.loads(line)
    try:
        r, cpu_s = case(c["policy"], c["geometry"], c["trials"], c["slots"], c["seed"])
        print(json.dumps({"rate": r.trial_steps_per_s, "compile_s": r.compile_s,
                          "cpu_ns": 1e9 * cpu_s / (r.trials * r.slots)}), flush=True)
    except Exception as exc:  # a tree without this case
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}), flush=True)
"""


class Worker:
    def __init__(self, label, src, threads):
        env = dict(os.environ, PYTHONPATH=os.path.abspath(src), NUMBA_NUM_THREADS=str(threads))
        self.label = label
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER], env=env, text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self.ready = json.loads(self.proc.stdout.readline())

    def ask(self, **case):
        self.proc.stdin.write(json.dumps(case) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", help="LABEL=SRC_DIR")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--trials", type=int, default=10_000)
    ap.add_argument("--slots", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--policies", nargs="+", default=["proposed"])
    ap.add_argument("--plane", nargs="*", default=[],
                    help="plane policies to measure too (e.g. proposed right-above)")
    ap.add_argument("--plane-trials", type=int, default=2000)
    ap.add_argument("--plane-slots", type=int, default=100)
    a = ap.parse_args()
    trees = [t.split("=", 1) for t in a.trees]
    cases = [("line", p, a.trials, a.slots) for p in a.policies]
    cases += [("plane", p, a.plane_trials, a.plane_slots) for p in a.plane]
    print(f"trees: {', '.join(f'{lab}={src}' for lab, src in trees)}; "
          f"cpus {os.cpu_count()}, repeats {a.repeats}")
    for threads in a.threads:
        load0 = os.getloadavg()
        workers = [Worker(lab, src, threads) for lab, src in trees]
        compile_s = {}
        for w in workers:  # compile or load every case once, and warm up
            for geometry, policy, _, _ in cases:
                r = w.ask(policy=policy, geometry=geometry, trials=64, slots=10, seed=0)
                compile_s[(w.label, geometry)] = r.get("compile_s", float("nan"))
        rates = {(w.label, c): [] for w in workers for c in cases}
        cpu_ns = {(w.label, c): [] for w in workers for c in cases}
        for rep in range(a.repeats):
            for c in cases:
                order = workers if rep % 2 == 0 else workers[::-1]
                for w in order:
                    geometry, policy, trials, slots = c
                    r = w.ask(policy=policy, geometry=geometry, trials=trials, slots=slots,
                              seed=rep)
                    if "rate" in r:
                        rates[(w.label, c)].append(r["rate"])
                        cpu_ns[(w.label, c)].append(r["cpu_ns"])
        for w in workers:
            w.close()
        load1 = os.getloadavg()
        print(f"\nNUMBA_NUM_THREADS={threads}  load {load0[0]:.2f} -> {load1[0]:.2f} "
              f"({time.strftime('%H:%M:%S', time.gmtime())} UTC)")
        for c in cases:
            geometry, policy, trials, slots = c
            ref = ref_cpu = None
            for w in workers:
                rs = rates[(w.label, c)]
                if not rs:
                    print(f"  {geometry:5s} {policy:16s} {w.label:12s}  (not available)")
                    continue
                med = statistics.median(rs)
                cpu = statistics.median(cpu_ns[(w.label, c)])
                ref = med if ref is None else ref
                ref_cpu = cpu if ref_cpu is None else ref_cpu
                print(f"  {geometry:5s} {policy:16s} {trials}x{slots} {w.label:12s} "
                      f"median {med:10.4g} trial-steps/s  x{med / ref:.3f}  "
                      f"(min {min(rs):.3g}, max {max(rs):.3g}, n={len(rs)});  "
                      f"CPU {cpu:6.1f} ns/trial-step  x{ref_cpu / cpu:.3f} "
                      f"(min {min(cpu_ns[(w.label, c)]):6.1f})")


if __name__ == "__main__":
    main()
