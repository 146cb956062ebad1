"""A closed-loop counterpart of Fig. 2b: the steady elevation angle against the altitude H.

A sweep (:mod:`uavisac.sweep`) runs the closed loop with the ``proposed`` policy at every
altitude H = 20, 30, ..., 120 m for α in {0, 0.5, 1} (400 trials × 100 slots per point, all
points with the same seed). The simulated steady elevation angle is the mean over trials of
φ_n = arctan(H / x_n) (x_n the true relative position), averaged over the last half of the
slots (51..100). The horizon is the paper's 20 s: over much longer runs the object's speed,
a random walk under q~ = 5 (std √(q~ t) ≈ 17 m/s after 60 s), exceeds the UAV's 30 m/s in
a growing share of trials, the UAV falls behind and the mean angle no longer describes the
tracking geometry. Beside it, the (SP1) angle φ* = arctan(H / x*) of Proposition 1
(:func:`uavisac.design.sp1.optimal_state`) that the paper plots in Fig. 2b. As in Fig. 2b
the QoS constraint is relaxed (``rate_threshold_bps_hz`` = 0), so the two are comparable.

Files written to ``out_dir``:

* ``fig2b-closed-loop.png``, ``fig2b-closed-loop.pdf``;
* ``fig2b-closed-loop.csv``: ``altitude_m`` and, per α, ``phi_sim_deg_alpha_<α>`` (closed
  loop, steady state) and ``phi_sp1_deg_alpha_<α>`` (SP1) at the sweep's altitudes;
* ``fig2b-closed-loop-sp1.csv``: the SP1 curves on a fine altitude grid (the dashed lines);
* ``sweep.zarr``: the sweep's store (a re-run resumes it and recomputes nothing; it is
  replaced when the figure's spec or the engine's sources changed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

ALPHAS = (0.0, 0.5, 1.0)
ALTITUDES_M = tuple(float(h) for h in range(20, 121, 10))


def sweep_spec(altitudes_m: Sequence[float] = ALTITUDES_M, alphas: Sequence[float] = ALPHAS,
               trials: int = 400, slots: int = 100, seed: int = 0):
    """The sweep behind the figure (a :class:`uavisac.sweep.SweepSpec`)."""
    from uavisac.sweep import parse_spec

    return parse_spec({"trials": trials, "slots": slots, "seed": seed, "grid": {
        "altitude_m": [float(h) for h in altitudes_m],
        "alpha": [float(a) for a in alphas],
        "policy": ["proposed"],
        "rate_threshold_bps_hz": [0.0],
    }})


def make_figure(out_dir: Path, *, trials: int = 400, slots: int = 100,
                altitudes_m: Sequence[float] = ALTITUDES_M, alphas: Sequence[float] = ALPHAS,
                workers: int | None = None, **_ignored) -> list[Path]:
    """Run (or resume) the sweep and plot the steady elevation angle against H.

    Parameters
    ----------
    out_dir : Path
        Output directory (created if needed).
    trials, slots : int
        Monte Carlo size per grid point (default 400 × 100).
    altitudes_m, alphas : sequence of float
        The grid (default H = 20..120 m step 10, α in {0, 0.5, 1}).
    workers : int, optional
        Local worker processes (default: the number of cores).

    Returns
    -------
    list of Path
        PNG, PDF and the two CSVs.
    """
    from uavisac import sweep
    from uavisac.experiments.fig2b import compute as sp1_compute
    from uavisac.experiments.output import new_figure, save_figure, write_csv
    from uavisac.params import SystemParams
    from uavisac.sweep import open_sweep
    from uavisac.sweep.views import steady_state

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    spec = sweep_spec(altitudes_m, alphas, trials, slots)
    store = out_dir / "sweep.zarr"
    try:
        sweep.run_sweep(spec, store, workers=workers)
    except sweep.SweepStoreError:  # made by another spec or other code: a figure is redone
        sweep.run_sweep(spec, store, workers=workers, overwrite=True)
    ds = open_sweep(store)
    phi = steady_state(ds.sel(policy="proposed", rate_threshold_bps_hz=0.0),
                       "mean_elev_deg").compute()

    base = SystemParams(rate_threshold_bps_hz=0.0)
    hs = np.asarray(ds["altitude_m"].values, dtype=float)
    h_fine = np.linspace(hs.min(), hs.max(), 201)
    sp1_grid = sp1_compute(hs, alphas, base)
    sp1_fine = sp1_compute(h_fine, alphas, base)

    fig, ax = new_figure(figsize=(6.4, 4.4))
    cols: dict[str, np.ndarray] = {"altitude_m": hs}
    fine_cols: dict[str, np.ndarray] = {"altitude_m": h_fine}
    for i, a in enumerate(alphas):
        color = f"C{i}"
        sim = np.asarray(phi.sel(alpha=float(a)).values, dtype=float)
        ax.plot(h_fine, sp1_fine[float(a)][0], "--", color=color, lw=1.2,
                label=f"SP1 φ*, α = {a:g}")
        ax.plot(hs, sim, "o", color=color, ms=5, label=f"closed loop, α = {a:g}")
        cols[f"phi_sim_deg_alpha_{a:g}"] = sim
        cols[f"phi_sp1_deg_alpha_{a:g}"] = sp1_grid[float(a)][0]
        fine_cols[f"phi_sp1_deg_alpha_{a:g}"] = sp1_fine[float(a)][0]
    ax.set_xlabel("UAV altitude H (m)")
    ax.set_ylabel("elevation angle (deg)")
    ax.set_title(f"Fig. 2b closed loop: steady angle (proposed, {spec.trials} trials × "
                 f"{spec.slots} slots) vs SP1", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    stem = "fig2b-closed-loop"
    paths = save_figure(fig, out_dir, stem)
    import matplotlib.pyplot as plt

    plt.close(fig)
    paths.append(write_csv(out_dir / f"{stem}.csv", cols))
    paths.append(write_csv(out_dir / f"{stem}-sp1.csv", fine_cols))
    return paths
