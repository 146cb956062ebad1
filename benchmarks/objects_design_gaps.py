"""Agreement of the objects geometry's joint design with a brute force (issue 18).

Random slot states of M = 1..4 objects (``tests/objects_reference.random_state``: estimates
uniform in a 100 m disc around the UAV, velocities U(±15 m/s)², a common UAV velocity in the
speed disc, closed-loop-like priors, random weights, α, served object and objective) at the
fixed altitude; for each, the joint design (``design.objects.solve_objects``) and the brute
force of ``tests/objects_reference.brute_force`` (F on a 0.25 m grid of the speed disc plus
its circle, then a compass search from the three best points). Prints the fraction within
0.1 % (and 1e-4) of the brute force, the worst gap, and the median CPU time per design.

Usage: ``.venv/bin/python benchmarks/objects_design_gaps.py [--cases 2000] [--seed 1]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from objects_reference import brute_force, random_state, solve  # noqa: E402
from uavisac.params import SystemParams  # noqa: E402


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    k = SystemParams().constants()
    rng = np.random.default_rng(a.seed)
    st = random_state(rng, 3, k)
    solve(*st, k)
    brute_force(*st, k, 0.25)  # compile
    gaps, times, evals = [], [], []
    infeasible = 0
    for i in range(a.cases):
        st = random_state(rng, 1 + i % 4, k)
        t0 = time.process_time()
        _, _, v, ok, e = solve(*st, k)
        times.append(time.process_time() - t0)
        _, _, bv = brute_force(*st, k, 0.25)
        if not ok:
            infeasible += 1
            continue
        gaps.append(v / bv - 1.0)
        evals.append(e)
    g = np.array(gaps)
    print(f"cases {a.cases} (feasible {g.size}, QoS out of reach {infeasible})")
    print(f"within 0.1 %: {np.mean(g <= 1e-3):.4%}   within 1e-4: {np.mean(g <= 1e-4):.4%}   "
          f"worst gap {g.max():.3e}   better than the brute force: {np.mean(g < 0):.2%}")
    print(f"median CPU per design {np.median(times) * 1e3:.3f} ms, median allocations "
          f"{np.median(evals):.0f}")


if __name__ == "__main__":
    main()
