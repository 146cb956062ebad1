"""The goals of issue 9, measured by Monte Carlo sweeps (run by hand, not a test).

Grid: H in {20, 40, 60, 80, 100, 125, 150, 175, 200} m × α in {0, 0.25, 0.5, 0.75, 1} ×
policy in {proposed, fixed-angle, receding-horizon}, the reference scenario (100 slots) with
the QoS constraint relaxed (``rate_threshold_bps_hz`` = 0: γ_C = 11 cannot be met above
H ≈ 99 m). The trials are split into B sweeps with seeds 0..B−1 (batch means): each metric
is the mean of the B batch means, its standard error the standard deviation of the batch
means over √B.

Metrics per point (weighted actual PCRB α PCRB_x + (1 − α) PCRB_v, mean over trials):

* ``all``: mean over slots 1..100 (the transient counts);
* ``end``: mean over slots 51..100 (:func:`uavisac.sweep.views.steady_state`), divided by
  the steady-state bound b(x_ss) (:func:`uavisac.bounds.steady_state.steady_state`).

Goals: receding-horizon ``all`` <= 1.01 × min(proposed, fixed-angle) everywhere; ``end``
within 2 % of the bound where the bound is reachable; SE of each mean < 0.5 %.

Usage: ``.venv/bin/python benchmarks/receding_goals.py [--trials 4096] [--batches 8]
[--workers 2] [--out results/receding_goals] [--aggregate-only]``; writes ``goals.csv`` and
prints a table.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import time
from pathlib import Path

import numpy as np

from uavisac.experiments.fig_policies import bounds
from uavisac.sweep import open_sweep, parse_spec, run_sweep
from uavisac.sweep.views import steady_state

ALTITUDES_M = (20.0, 40.0, 60.0, 80.0, 100.0, 125.0, 150.0, 175.0, 200.0)
ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
POLICIES = ("proposed", "fixed-angle", "receding-horizon")
METRIC = "mean_pcrb_weighted_actual"


def run(trials: int, batches: int, workers: int, out: Path, aggregate_only: bool = False,
        altitudes_m: tuple[float, ...] = ALTITUDES_M, scenario: Path | None = None,
        geometry: str = "line", alphas: tuple[float, ...] = ALPHAS) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    per = trials // batches
    whole, end = [], []
    t0 = time.perf_counter()
    for b in range(batches):
        extra = {"scenario": str(scenario.resolve())} if scenario else {}
        spec = parse_spec({"trials": per, "slots": 100, "seed": b, **extra,
                           "geometry": geometry, "grid": {
            "altitude_m": list(altitudes_m), "alpha": list(alphas), "policy": list(POLICIES),
            "rate_threshold_bps_hz": [0.0]}})
        store = out / f"batch{b}.zarr"
        if not aggregate_only:
            run_sweep(spec, store, workers=workers, overwrite=True)
        ds = open_sweep(store).sel(rate_threshold_bps_hz=0.0)
        if int(ds.attrs.get("trials", per)) != per:  # pragma: no cover - a mixed-up store
            raise SystemExit(f"{store} has {ds.attrs.get('trials')} trials, expected {per}")
        order = ("policy", "altitude_m", "alpha")
        whole.append(ds[METRIC].isel(slot=slice(1, None)).mean("slot").transpose(*order)
                     .values)
        end.append(steady_state(ds, METRIC).transpose(*order).values)
        print(f"batch {b + 1}/{batches} done, {time.perf_counter() - t0:.0f} s", flush=True)
    whole = np.array(whole)  # (batch, policy, H, α)
    end = np.array(end)
    bnd = bounds(altitudes_m, alphas, geometry=geometry)
    m_all, se_all = whole.mean(0), whole.std(0, ddof=1) / np.sqrt(batches)
    m_end, se_end = end.mean(0), end.std(0, ddof=1) / np.sqrt(batches)
    pi = {p: i for i, p in enumerate(POLICIES)}
    env = np.minimum(m_all[pi["proposed"]], m_all[pi["fixed-angle"]])
    rh = pi["receding-horizon"]
    rows = []
    for i, h in enumerate(altitudes_m):
        for j, a in enumerate(alphas):
            row = {"altitude_m": h, "alpha": a, "bound": bnd[i, j]}
            for p, k in pi.items():
                row[f"{p}_all"] = m_all[k, i, j]
                row[f"{p}_all_rel_se"] = se_all[k, i, j] / m_all[k, i, j]
                row[f"{p}_end_over_bound"] = m_end[k, i, j] / bnd[i, j]
                row[f"{p}_end_rel_se"] = se_end[k, i, j] / m_end[k, i, j]
            row["rh_over_envelope"] = m_all[rh, i, j] / env[i, j]
            rows.append(row)
    with open(out / "goals.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"{'H':>5} {'α':>5} {'rh/env':>7} {'prop/env':>8} {'fa/env':>7} | end/bound: "
          f"{'rh':>6} {'fa':>6} {'prop':>6} | max rel SE")
    for r in rows:
        env_ij = min(r["proposed_all"], r["fixed-angle_all"])
        se = max(r[f"{p}_{m}_rel_se"] for p in POLICIES for m in ("all", "end"))
        print(f"{r['altitude_m']:5.0f} {r['alpha']:5.2f} {r['rh_over_envelope']:7.4f} "
              f"{r['proposed_all'] / env_ij:8.3f} {r['fixed-angle_all'] / env_ij:7.3f} | "
              f"{r['receding-horizon_end_over_bound']:17.4f} "
              f"{r['fixed-angle_end_over_bound']:6.4f} {r['proposed_end_over_bound']:6.4f} | "
              f"{se:.2%}")
    summary = {
        "trials": per * batches, "batches": batches, "seconds": time.perf_counter() - t0,
        "machine": f"{platform.processor() or platform.machine()}, {workers} workers",
        "max_rh_over_envelope": max(r["rh_over_envelope"] for r in rows),
        "max_rel_se": max(r[f"{p}_{m}_rel_se"] for r in rows for p in POLICIES
                          for m in ("all", "end")),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4096)
    ap.add_argument("--batches", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("results/receding_goals"))
    ap.add_argument("--aggregate-only", action="store_true",
                    help="only read the batch stores already in --out (e.g. after a stop)")
    ap.add_argument("--altitudes", type=float, nargs="+", default=list(ALTITUDES_M),
                    metavar="H_M", help="altitudes of the grid, m (default: all nine)")
    ap.add_argument("--scenario", type=Path, default=None,
                    help="scenario file (e.g. examples/bounded_speed.toml: the object's speed "
                    "reverts to 10 m/s and never outruns the UAV); slots, seed, policy and "
                    "alpha come from the sweep")
    ap.add_argument("--alphas", type=float, nargs="+", default=list(ALPHAS), metavar="A")
    ap.add_argument("--geometry", default="line",
                    help="line (default) or plane (bound: a held ring, `steady-state "
                    "--geometry plane`)")
    a = ap.parse_args()
    run(a.trials, a.batches, a.workers, a.out, a.aggregate_only, tuple(a.altitudes),
        a.scenario, a.geometry, tuple(a.alphas))


if __name__ == "__main__":
    main()
