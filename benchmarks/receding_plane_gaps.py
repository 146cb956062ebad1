"""Plane receding-horizon plans (K = 2) against a brute force, on random prior states (run
by hand, not a test).

The brute force and the random states are those of ``tests/test_receding_plane.py``
(:func:`brute_force_gaps`: polar grids over the two feasible discs, then scipy SLSQP from
the best grid plans; settings H = 50, 100, 30, 50 m, α = 0.5, 0, 1, 0.25, γ_C = 0, 0, 0,
11 bps/Hz in turn, L = 20 held slots). Prints the distribution of the relative gap
cost(policy) / cost(brute force) − 1 (negative: the policy beat the brute force).

Usage: ``.venv/bin/python benchmarks/receding_plane_gaps.py [--cases 200] [--seed 10]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_receding_plane import brute_force_gaps  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=10)
    a = ap.parse_args()
    t = time.perf_counter()
    g = brute_force_gaps(a.cases, seed=a.seed)
    print(json.dumps({
        "cases": a.cases, "seed": a.seed, "wall_s": round(time.perf_counter() - t, 1),
        "median": float(np.median(g)), "p90": float(np.percentile(g, 90)),
        "p99": float(np.percentile(g, 99)), "max": float(g.max()), "min": float(g.min()),
        "frac_within_0.1%": float(np.mean(g <= 1e-3)), "frac_within_1%": float(np.mean(g <= 1e-2)),
        "load_avg_start": os.getloadavg()[0]}, indent=2))


if __name__ == "__main__":
    main()
