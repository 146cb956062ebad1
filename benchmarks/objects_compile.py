"""Cold compile time of the objects geometry's real-time tracker (issue 18): the first
``plan()`` and the first ``step()`` after it of ``ObjectsRealTimeTracker`` (two objects,
the policy given), in seconds. Run it in a fresh clone (nothing in numba's cache) and in a
fresh process per policy; the numbers are the compile, the slot itself takes microseconds.

Usage: ``.venv/bin/python benchmarks/objects_compile.py [--policy uniform]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="uniform")
    a = ap.parse_args(argv)
    from uavisac.engine.realtime import ObjectsRealTimeTracker
    from uavisac.params import SystemParams

    print(f"load average before {os.getloadavg()}")
    priors = [([0.0, 0.0, 10.0, 0.0], np.eye(4)), ([30.0, 5.0, -5.0, 2.0], np.eye(4))]
    trk = ObjectsRealTimeTracker(SystemParams(), a.policy, 0.5, priors, (0.0, 0.0),
                                 (0.0, 0.0))
    t = time.perf_counter()
    trk.plan()
    t_plan = time.perf_counter() - t
    t = time.perf_counter()
    trk.step(np.full(8, 0.1))
    t_step = time.perf_counter() - t
    print(f"{a.policy}: first plan {t_plan:.1f} s, first step {t_step:.1f} s")
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
