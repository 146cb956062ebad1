"""Filter consistency with an honest confidence interval for the pooled NEES (run by hand).

The per-slot χ² band of ``stats.csv`` (``nees_lo95``/``nees_hi95``) treats the trials of one
slot as independent, which they are. Pooling over slots as well (the "mean NEES" of the README
tables) is not: within a trial the estimation errors of neighbouring slots are correlated, so
the χ² band of trials × slots independent samples is far too narrow. Trials are independent,
so the standard error of the pooled mean is the standard error of the per-trial means over
slots (a cluster estimate); this script reports that interval beside the naive one.

Usage::

    python benchmarks/nees_consistency.py [--trials 2000] [--slots 150] [--seed 4]
        [--geometry plane] [--policy proposed] [--first-slot 1]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from uavisac.engine.montecarlo import nees_band, run_montecarlo
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.schema import trace_schema


def per_trial_nees(traces: np.ndarray, geometry: str) -> np.ndarray:
    """The trace's ``nees`` column of every trial and slot, shape (trials, slots + 1)."""
    return traces[:, :, trace_schema(geometry).index("nees")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=2000)
    ap.add_argument("--slots", type=int, default=150)
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--geometry", default="plane")
    ap.add_argument("--policy", default="proposed")
    ap.add_argument("--alpha", type=float, default=0.5)
    ap.add_argument("--first-slot", type=int, default=1)
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="a SystemParams override (repeatable)")
    a = ap.parse_args()
    over = {}
    for kv in a.param:
        name, value = kv.split("=", 1)
        over[name] = float(value)
    res = run_montecarlo(SystemParams(**over), Scenario(geometry=a.geometry), a.policy, a.alpha,
                         a.trials, a.slots, a.seed, trace_trials=range(a.trials))
    nees = per_trial_nees(res.traces, a.geometry)[:, a.first_slot:]
    dof = 4 if a.geometry == "plane" else 2
    pooled = nees.mean()
    # the per-slot means must be the engine's own stats (a check of this script)
    eng = res.stats["nees_mean"].values[a.first_slot:]
    assert np.allclose(nees.mean(axis=0), eng, rtol=1e-9), "trace NEES != engine NEES"
    trial_means = nees.mean(axis=1)
    se = trial_means.std(ddof=1) / math.sqrt(a.trials)
    lo, hi = nees_band(nees.size, dof=dof)
    n_eff = 2 * dof / (se**2) if se > 0 else float("inf")
    print(f"{a.geometry} {a.policy} {' '.join(a.param)} alpha={a.alpha} trials={a.trials} "
          f"slots {a.first_slot}..{a.slots} seed={a.seed}")
    print(f"  pooled NEES {pooled:.4f} (dof {dof})")
    print(f"  naive iid band (trials x slots samples)  {lo:.4f} .. {hi:.4f}")
    print(f"  trial-cluster 95 % CI                    {pooled - 1.96 * se:.4f} .. "
          f"{pooled + 1.96 * se:.4f}  (SE {se:.4f}; effective independent samples "
          f"{n_eff:.0f} of {nees.size})")
    band = (res.stats["nees_lo95"].values[a.first_slot:], res.stats["nees_hi95"].values[
        a.first_slot:])
    inside = np.mean((eng >= band[0]) & (eng <= band[1]))
    print(f"  per-slot mean NEES inside the per-slot 95 % chi2 band: {inside:.1%} of slots")


if __name__ == "__main__":
    main()
