"""Gains of the objects geometry's ``proposed`` over ``uniform`` (issue 18), NEES per object
and the engine's throughput at M = 3.

Three layouts of three objects (the UAV starts at (−20, 0) m with 10 m/s along x; served
object 0; weights 1; α = 0.5): ``default`` (``--objects 3``: object 0 at the origin, 10 m/s
along x; objects 1, 2 on a 40 m circle, 8 m/s), ``ranges`` (objects at unequal ranges:
20, 45 and 70 m ahead of or beside the UAV, moving with it), ``crossing`` (object 2 crosses
under the UAV's path at 12 m/s along y). For each layout and objective (sum, max) a Monte
Carlo run of each policy (same seed): the slot-mean of the objective's aggregate (Σ_k w_k
f_k or max_k w_k f_k of the weighted actual PCRBs), the worst object's slot-mean weighted
actual PCRB, and each object's mean NEES (4 dof; 95 % band of the run printed). The gain is
uniform / proposed − 1. Throughput: trial-steps/s of the compiled loops (engine's
``trial_steps_per_s``, compilation excluded) at M = 3, each step all three objects.

Usage: ``.venv/bin/python benchmarks/objects_gains.py [--trials 128] [--slots 40]``.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from uavisac.engine.montecarlo import nees_band, objects_stats, run_montecarlo
from uavisac.simulation import objects_loop as ol
from uavisac.simulation.scenario import Scenario

#: The three layouts of three objects (``simulation.objects_loop.LAYOUTS``, the sweep axis
#: ``layout``'s registry).
LAYOUTS = {name: ol.layout(name, 3) for name in ("default", "ranges", "crossing")}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=128)
    ap.add_argument("--slots", type=int, default=40)
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args(argv)
    print(f"load average {os.getloadavg()}")
    lo, hi = nees_band(a.trials, dof=4)
    print(f"NEES 95 % band per slot and object: [{lo:.2f}, {hi:.2f}]")
    for layout, objs in LAYOUTS.items():
        for objective in ("sum", "max"):
            sc = Scenario(geometry="objects", slots=a.slots, objects=objs, objective=objective)
            res = {}
            for pol in ("proposed", "uniform"):
                r = run_montecarlo(None, sc, pol, trials=a.trials, seed=a.seed)
                st = objects_stats(r).isel(slot=slice(1, None))
                per = st["mean_pcrb_weighted_actual"].mean("slot").values
                res[pol] = (float(st["objective_actual"].mean()), float(per.max()),
                            st["nees_mean"].mean("slot").values, r.trial_steps_per_s)
            p, u = res["proposed"], res["uniform"]
            print(f"{layout:9s} {objective}: objective proposed {p[0]:.4g} uniform {u[0]:.4g} "
                  f"gain {u[0] / p[0] - 1:+.1%}; worst object {p[1]:.4g} / {u[1]:.4g} gain "
                  f"{u[1] / p[1] - 1:+.1%}; NEES proposed {np.round(p[2], 2)} uniform "
                  f"{np.round(u[2], 2)}; trial-steps/s proposed {p[3]:.3g} uniform "
                  f"{u[3]:.3g}")
    sc = Scenario(geometry="objects", slots=a.slots, objects=LAYOUTS["default"])
    for pol in ("fixed-angle", "right-above"):
        r = run_montecarlo(None, sc, pol, trials=max(a.trials, 2048), seed=a.seed)
        print(f"throughput M = 3 {pol}: {r.trial_steps_per_s:.3g} trial-steps/s "
              f"({r.threads} threads)")
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
