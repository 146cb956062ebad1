"""Engine throughput of the objects geometry at M = 3 (issue 18), the policies side by side
in one run: ``fixed-angle``, ``uniform`` and ``proposed`` with the ``sum`` and the ``max``
objective (the default layout of ``--objects 3``), trial-steps/s of the compiled loops
(the engine's ``trial_steps_per_s``: each trial-step runs all three objects' truth,
measurement, EKF, bounds and the design; compilation excluded by a first small run), the
median of ``--repeats`` runs, with the load average before and after.

Usage: ``.venv/bin/python benchmarks/bench_objects.py [--trials 2048] [--slots 40]
[--repeats 3]``.
"""

from __future__ import annotations

import argparse
import os
import statistics

from uavisac.engine.montecarlo import run_montecarlo
from uavisac.simulation import objects_loop as ol
from uavisac.simulation.scenario import Scenario


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=2048)
    ap.add_argument("--slots", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args(argv)
    print(f"load average before {os.getloadavg()}")
    objs = ol.layout("default", 3)
    for objective in ("sum", "max"):
        sc = Scenario(geometry="objects", slots=a.slots, objects=objs, objective=objective)
        for pol in ("fixed-angle", "uniform", "proposed"):
            run_montecarlo(None, sc, pol, trials=8, seed=a.seed)  # compile
            rates = []
            for _ in range(a.repeats):
                r = run_montecarlo(None, sc, pol, trials=a.trials, seed=a.seed)
                rates.append(r.trial_steps_per_s)
            print(f"M = 3 {objective:3s} {pol:12s} {statistics.median(rates):.3g} "
                  f"trial-steps/s (median of {a.repeats}: "
                  f"{', '.join(f'{x:.3g}' for x in rates)}; {r.threads} threads)", flush=True)
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
