"""How far below any causal policy the steady-state bound lies at low altitude (run by hand).

The steady-state bound b(x_ss) (:func:`uavisac.bounds.steady_state.steady_state`) holds the
relative velocity at exactly v = 0. No causal policy can: the object's velocity is a random
walk whose increment over one slot, w ~ N(0, q̃ ΔT) (1 m/s at the reference q̃ = 5, ΔT =
0.2 s), is only seen after the slot, so even a UAV that holds x perfectly sees a relative
velocity v_n ≈ w_n in slot n. Through the Doppler row of eq. ``formu::Hne`` (ζ ∝ v H²/d³ and
the position-velocity cross information it creates) this changes J(x, v) every slot.

This script computes the *held-position bound under the one-slot velocity innovation*:
the mean over the stationary part of the PCRB recursion M ← ((G M Gᵀ + Q_s)⁻¹ + J(x, v_n))⁻¹
(:func:`uavisac.bounds.pcrb.pcrb_recursion_step`, :func:`uavisac.bounds.pcrb.fisher_information`)
with v_n ~ N(0, q̃ ΔT) i.i.d., by Monte Carlo over paths (common random numbers for every x),
at x_ss and minimised over a grid of held x. Divided by b(x_ss) it says how much of the
policies' distance from b(x_ss) at low H is forced by the velocity innovation alone.

Usage: ``.venv/bin/python benchmarks/reachable_bound.py [--paths 4000] [--goals
results/receding_goals/goals.csv]``: prints a table (and the policies' end/bound ratios from
``goals.csv`` of ``benchmarks/receding_goals.py`` when given).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from uavisac.bounds.pcrb import fisher_information, pcrb_recursion_step
from uavisac.bounds.steady_state import steady_state
from uavisac.params import SystemParams

ALTITUDES_M = (20.0, 40.0, 60.0, 100.0)
ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)


def held_bound_random_velocity(x_m: float, alpha: float, params: SystemParams,
                               velocity_std_mps: float, paths: int = 4000, burn: int = 100,
                               keep: int = 300, seed: int = 0) -> tuple[float, float]:
    """Stationary mean of α M_11 + (1 − α) M_22 at held x with v_n ~ N(0, s²) i.i.d.

    Returns the mean and its standard error (over paths).
    """
    k = params.constants()
    rng = np.random.default_rng(seed)
    m11 = np.ones(paths)
    m12 = np.zeros(paths)
    m22 = np.ones(paths)
    x = np.full(paths, float(x_m))
    acc = np.zeros(paths)
    for n in range(burn + keep):
        v = velocity_std_mps * rng.standard_normal(paths)
        m11, m12, m22 = pcrb_recursion_step(m11, m12, m22, *fisher_information(x, v, k), k)
        if n >= burn:
            acc += alpha * m11 + (1.0 - alpha) * m22
    per_path = acc / keep
    return float(per_path.mean()), float(per_path.std(ddof=1) / math.sqrt(paths))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=4000)
    ap.add_argument("--goals", type=Path, action="append", default=[],
                    help="goals.csv of benchmarks/receding_goals.py (repeatable)")
    a = ap.parse_args()
    ends = {}
    for g in a.goals:
        with open(g) as fh:
            for r in csv.DictReader(fh):
                ends[(float(r["altitude_m"]), float(r["alpha"]))] = r
    print(f"{'H':>5} {'α':>5} {'b(x_ss)':>10} {'rv@x_ss/b':>10} {'min_x rv/b':>10} "
          f"{'at x':>6} {'x_ss':>6} | policies end/b: rh fa prop (end/min rv)")
    for h in ALTITUDES_M:
        p = SystemParams(altitude_m=h, rate_threshold_bps_hz=0.0)
        s = math.sqrt(p.process_noise * p.slot_s)
        for al in ALPHAS:
            ss = steady_state(p, al)
            b0 = ss.pcrb_weighted
            at_ss, _ = held_bound_random_velocity(ss.x_ss_m, al, p, s, a.paths)
            xs = np.unique(np.concatenate([np.linspace(0.0, 2.5 * h, 51), [ss.x_ss_m]]))
            vals = [held_bound_random_velocity(x, al, p, s, a.paths // 4)[0] for x in xs]
            i = int(np.argmin(vals))
            lo, lo_se = held_bound_random_velocity(xs[i], al, p, s, a.paths)
            line = (f"{h:5.0f} {al:5.2f} {b0:10.4e} {at_ss / b0:10.4f} {lo / b0:10.4f} "
                    f"{xs[i]:6.1f} {ss.x_ss_m:6.1f} |")
            r = ends.get((h, al))
            if r:
                e = [float(r[f"{q}_end_over_bound"]) for q in
                     ("receding-horizon", "fixed-angle", "proposed")]
                best_rv = min(lo, at_ss) / b0
                line += " " + " ".join(f"{v:.4f}" for v in e) + f" ({min(e) / best_rv:.4f})"
            print(line + f"  [SE {lo_se / lo:.2%}]", flush=True)


if __name__ == "__main__":
    main()
