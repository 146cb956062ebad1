"""The objects closed loop's per-step overhead (issue 18's throughput): the engine's
trial-steps/s of ``fixed-angle`` (a closed-form design, so that the loop around the design
dominates) in one process for the plane geometry (one object), the objects geometry with
M = 1 (the same object: the plane's default scenario) and with M = 3 (the default layout of
``--objects 3``), and each one's cost per step and core, threads / rate (µs).

The three runs alternate (ABC, then CBA, ...) over ``--repeats`` rounds after a first
small run of each (compilation excluded); the median of each is reported with the load
average before and after. ``excess`` is the M = 3 step's cost beyond three plane steps.

Usage: ``.venv/bin/python benchmarks/bench_objects_loop.py [--trials 1024] [--slots 40]
[--repeats 5] [--policy fixed-angle] [--objective sum] [--threads N]``.
"""

from __future__ import annotations

import argparse
import os
import statistics

from uavisac.engine.montecarlo import run_montecarlo
from uavisac.simulation import objects_loop as ol
from uavisac.simulation.scenario import Scenario


def cases(slots: int, objective: str) -> dict[str, Scenario]:
    """The three scenarios by label."""
    return {
        "plane": Scenario(geometry="plane", slots=slots),
        "objects M=1": Scenario(geometry="objects", slots=slots,
                                objects=ol.layout("default", 1), objective=objective),
        "objects M=3": Scenario(geometry="objects", slots=slots,
                                objects=ol.layout("default", 3), objective=objective),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1024)
    ap.add_argument("--slots", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--policy", default="fixed-angle")
    ap.add_argument("--objective", default="sum", choices=("sum", "max"))
    ap.add_argument("--threads", type=int, default=None,
                    help="numba threads (default: all; 1 is steadier on a loaded machine)")
    a = ap.parse_args(argv)
    print(f"load average before {os.getloadavg()}", flush=True)
    sc = cases(a.slots, a.objective)
    for s in sc.values():
        run_montecarlo(None, s, a.policy, trials=8, slots=2, seed=a.seed)  # compile
    rates: dict[str, list[float]] = {name: [] for name in sc}
    threads = 0
    names = list(sc)
    for rep in range(a.repeats):
        for name in (names if rep % 2 == 0 else names[::-1]):
            r = run_montecarlo(None, sc[name], a.policy, trials=a.trials, seed=a.seed,
                               threads=a.threads)
            rates[name].append(r.trial_steps_per_s)
            threads = r.threads
    cost = {}
    for name in names:
        med = statistics.median(rates[name])
        cost[name] = threads / med * 1e6
        print(f"{name:12s} {a.policy} {a.objective}: {med:.3g} trial-steps/s, "
              f"{cost[name]:.3f} us/step/core (median of {a.repeats}: "
              f"{', '.join(f'{x:.3g}' for x in rates[name])}; {threads} threads)", flush=True)
    print(f"excess of M = 3 over three plane steps: "
          f"{cost['objects M=3'] - 3.0 * cost['plane']:.3f} us/step/core; "
          f"M = 1 over the plane: {cost['objects M=1'] - cost['plane']:.3f} us/step/core")
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
