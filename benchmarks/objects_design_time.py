"""Time per joint design of the objects geometry on closed-loop states (issue 18).

The states: every slot's input of ``design.objects.solve_objects`` in ``simulate`` runs of
``proposed`` (the default layout of ``--objects 3``, 40 slots, seeds 1 and 2, objectives
``sum`` and ``max``; 160 states), captured once by a run of this script with numba
disabled (a subprocess) into ``--states`` (default ``/tmp/uavisac_objects_states.pkl``).
Then each state's design, compiled, repeated ``--reps`` times: the median and mean µs per
design and the mean and largest number of exact allocations, per objective. Run it with
``PYTHONPATH=<another checkout>/src`` to compare two versions on the same states (the
states file is plain data).

Usage: ``.venv/bin/python benchmarks/objects_design_time.py [--states FILE] [--reps 20]``.
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def capture(path: str) -> None:
    """Record solve_objects' inputs of the joint designs of four ``simulate`` runs."""
    import uavisac.design.objects_policies as op
    from uavisac.design import objects as ob
    from uavisac.simulation import objects_loop as ol
    from uavisac.simulation.scenario import Scenario
    from uavisac.simulation.simulator import simulate

    rec = []
    solve = ob.solve_objects

    def spy(h_prev, infos, alpha, served, objective, m, sl, prev_dx, prev_dy, k, fixed):
        if not fixed:
            rec.append((h_prev, np.array(infos[:m]), alpha, served, objective,
                        *(np.array(a[:m]) for a in (sl.eta_x, sl.eta_y, sl.xhat, sl.yhat,
                                                     sl.w)), prev_dx, prev_dy))
        return solve(h_prev, infos, alpha, served, objective, m, sl, prev_dx, prev_dy, k,
                     fixed)

    op.solve_objects = spy
    for objective in ("sum", "max"):
        for seed in (1, 2):
            sc = Scenario(geometry="objects", slots=40, objects=ol.layout("default", 3),
                          objective=objective)
            simulate(None, sc, "proposed", seed=seed)
    Path(path).write_bytes(pickle.dumps(rec))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", default="/tmp/uavisac_objects_states.pkl")
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--capture", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.capture:
        capture(a.states)
        return
    if not Path(a.states).exists():
        env = dict(os.environ, NUMBA_DISABLE_JIT="1")
        subprocess.run([sys.executable, __file__, "--capture", "--states", a.states],
                       env=env, check=True)
    import numba

    from uavisac.design import objects as ob
    from uavisac.params import SystemParams

    k = SystemParams().constants()

    @numba.njit(error_model="numpy")
    def design(h_prev, infos, alpha, served, objective, ex, ey, xh, yh, w, pdx, pdy, k,
               reps):
        m = ex.size
        e = 0
        for _ in range(reps):
            sl = ob.ObjectsSlot(ex, ey, xh, yh, w, np.zeros((m, 4)), np.zeros((m, 4)),
                                np.zeros(m), np.zeros(m), np.zeros(m))
            d = ob.solve_objects(h_prev, infos, alpha, served, objective, m, sl, pdx, pdy,
                                 k, False)
            e += d.evaluations
        return e / reps

    rec = pickle.loads(Path(a.states).read_bytes())
    print(f"load average before {os.getloadavg()}")
    res: dict[int, list] = {0: [], 1: []}
    for st in rec:
        design(*st, k, 1)
        t0 = time.perf_counter()
        e = design(*st, k, a.reps)
        res[st[4]].append(((time.perf_counter() - t0) / a.reps * 1e6, e))
    for o, name in ((0, "sum"), (1, "max")):
        x = np.array(res[o])
        print(f"{name}: {len(x)} states, median {np.median(x[:, 0]):.1f} µs, mean "
              f"{x[:, 0].mean():.1f} µs per design; allocations mean {x[:, 1].mean():.2f}, "
              f"largest {x[:, 1].max():.0f}")
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
