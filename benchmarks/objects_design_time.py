"""Time per joint design of the objects geometry on closed-loop states (issue 18).

The states: every slot's input of ``design.objects.solve_objects`` in ``simulate`` runs of
``proposed`` (the default layout of ``--objects 3``, 40 slots, seeds 1 and 2, objectives
``sum`` and ``max``; 160 states), captured once by a run of this script with numba
disabled (a subprocess) into ``--states`` (default ``/tmp/uavisac_objects_states.pkl``).
Then each state's design, compiled, repeated ``--reps`` times: the median and mean µs per
design and the mean and largest number of exact allocations, per objective. Beside it, on
the same states, the position's design for the served object alone at full power (M = 1):
by the objects design (``solve_objects_fixed``, its jets) and by the plane's own solver
(``p1_plane.solve_p1_plane``, its iterations), the same problem and optimum. Run it with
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
    from uavisac.design.objects import OBJ_SUM
    from uavisac.design.p1_plane import DEFAULT_N_DIR, DEFAULT_N_RING, solve_p1_plane
    from uavisac.params import SystemParams

    k = SystemParams().constants()

    @numba.njit(error_model="numpy")
    def design(h_prev, infos, alpha, served, objective, ex, ey, xh, yh, w, pdx, pdy, k,
               reps, variant):
        # variant 0: the joint design; the served object alone at full power (M = 1):
        # 1 by the objects design, 2 by the plane's solver
        m = ex.size
        e = 0
        if variant == 2:
            info = ob.row_sym4(infos, served)
            for _ in range(reps):
                r = solve_p1_plane(ex[served], ey[served], xh[served], yh[served], h_prev,
                                   info, alpha, 0.0, np.nan, np.nan, DEFAULT_N_DIR,
                                   DEFAULT_N_RING, ob.OBJ_TOL_M, ob.OBJ_MAX_JETS, k)
                e += r.iterations
            return e / reps
        if variant == 1:
            ex, ey, xh, yh = ex[served:served + 1], ey[served:served + 1], \
                xh[served:served + 1], yh[served:served + 1]
            w = np.ones(1)
            infos = infos[served:served + 1]
            served = 0
            m = 1
        for _ in range(reps):
            sl = ob.ObjectsSlot(ex, ey, xh, yh, w, np.zeros((m, 4)), np.zeros((m, 4)),
                                np.zeros(m), np.zeros(m), np.zeros(m))
            if variant == 1:
                d = ob.solve_objects_fixed(h_prev, infos, alpha, served, OBJ_SUM, m, sl,
                                           np.nan, np.nan, k)
            else:
                d = ob.solve_objects_joint(h_prev, infos, alpha, served, objective, m, sl,
                                           pdx, pdy, k)
            e += d.evaluations
        return e / reps

    rec = pickle.loads(Path(a.states).read_bytes())
    print(f"load average before {os.getloadavg()}")
    res: dict[tuple, list] = {(o, v): [] for o in (0, 1) for v in (0, 1, 2)}
    for st in rec:
        for v in (0, 1, 2):
            design(*st, k, 1, v)
            t0 = time.perf_counter()
            e = design(*st, k, a.reps, v)
            res[st[4], v].append(((time.perf_counter() - t0) / a.reps * 1e6, e))
    what = ("joint design", "served object alone, objects design",
            "served object alone, plane solver")
    count = ("allocations", "jets", "iterations")
    for o, name in ((0, "sum"), (1, "max")):
        for v in (0, 1, 2):
            x = np.array(res[o, v])
            print(f"{name} states, {what[v]}: {len(x)}, median {np.median(x[:, 0]):.1f} µs, "
                  f"mean {x[:, 0].mean():.1f} µs per design; {count[v]} mean "
                  f"{x[:, 1].mean():.2f}, largest {x[:, 1].max():.0f}")
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
