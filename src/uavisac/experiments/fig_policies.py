"""Every policy against the steady-state bound, over the altitude (issue 9).

A sweep (:mod:`uavisac.sweep`) runs the reference scenario (100 slots, the QoS constraint
relaxed: ``rate_threshold_bps_hz`` = 0, so that every altitude is valid) for every policy at
H = 20, 50, 80, 110, 140, 170, 200 m and α in {0, 0.25, 0.5, 0.75, 1}. For each point the
mean weighted actual PCRB α PCRB_x + (1 − α) PCRB_v is divided by the steady-state bound
b(x_ss) of a held relative position (:func:`uavisac.bounds.steady_state.steady_state`):
top row over the whole run (slots 1..100: the transient counts), bottom row over the last
half (slots 51..100, :func:`uavisac.sweep.views.steady_state`). One column per α, log scale.

Files written to ``out_dir``: ``figpolicies.png``, ``figpolicies.pdf``, ``figpolicies.csv``
(``altitude_m``, ``alpha``, ``bound`` and per policy ``<policy>_all`` and
``<policy>_steady``: the two ratios) and ``sweep.zarr`` (resumed by a re-run).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
ALTITUDES_M = (20.0, 50.0, 80.0, 110.0, 140.0, 170.0, 200.0)
POLICY_ORDER = ("proposed", "paper-sca", "fixed-angle", "right-above", "receding-horizon")


def sweep_spec(altitudes_m: Sequence[float] = ALTITUDES_M, alphas: Sequence[float] = ALPHAS,
               policies: Sequence[str] = POLICY_ORDER, trials: int = 256, slots: int = 100,
               seed: int = 0):
    """The sweep behind the figure (a :class:`uavisac.sweep.SweepSpec`)."""
    from uavisac.sweep import parse_spec

    return parse_spec({"trials": trials, "slots": slots, "seed": seed, "grid": {
        "altitude_m": [float(h) for h in altitudes_m],
        "alpha": [float(a) for a in alphas],
        "policy": list(policies),
        "rate_threshold_bps_hz": [0.0],
    }})


def bounds(altitudes_m: Sequence[float], alphas: Sequence[float], base=None,
           geometry: str = "line") -> np.ndarray:
    """Steady-state bounds b(x_ss) (plane: of a held ring), shape (len(altitudes_m),
    len(alphas))."""
    from uavisac.bounds.steady_state import steady_state
    from uavisac.params import SystemParams

    base = base if base is not None else SystemParams(rate_threshold_bps_hz=0.0)
    return np.array([[steady_state(base.replace(altitude_m=float(h)), float(a),
                                   geometry).pcrb_weighted
                      for a in alphas] for h in altitudes_m])


def make_figure(out_dir: Path, *, trials: int = 256, slots: int = 100,
                altitudes_m: Sequence[float] = ALTITUDES_M, alphas: Sequence[float] = ALPHAS,
                policies: Sequence[str] = POLICY_ORDER, workers: int | None = None,
                **_ignored) -> list[Path]:
    """Run (or resume) the sweep and plot each policy's PCRB over the steady-state bound.

    Parameters
    ----------
    out_dir : Path
        Output directory (created if needed).
    trials, slots : int
        Monte Carlo size per grid point (default 256 × 100).
    altitudes_m, alphas : sequence of float
        The grid.
    policies : sequence of str
        Policies to compare.
    workers : int, optional
        Local worker processes (default: the number of cores).

    Returns
    -------
    list of Path
        PNG, PDF and CSV.
    """
    from uavisac.experiments.fig_sweep import figure_sweep
    from uavisac.experiments.output import new_figure, save_figure, write_csv
    from uavisac.sweep.views import steady_state

    out_dir = Path(out_dir)
    spec = sweep_spec(altitudes_m, alphas, policies, trials, slots)
    ds = figure_sweep(spec, out_dir, workers).sel(rate_threshold_bps_hz=0.0)
    metric = "mean_pcrb_weighted_actual"
    whole = ds[metric].isel(slot=slice(1, None)).mean("slot").compute()
    steady = steady_state(ds, metric).compute()
    hs = np.asarray(ds["altitude_m"].values, dtype=float)
    al = [float(a) for a in ds["alpha"].values]
    b = bounds(hs, al)

    fig, axes = new_figure(2, len(al), figsize=(2.6 * len(al), 5.6), sharex=True,
                           squeeze=False)
    rows_h = np.repeat(hs, len(al))
    rows_a = np.tile(al, len(hs))
    cols: dict[str, np.ndarray] = {"altitude_m": rows_h, "alpha": rows_a,
                                   "bound": b.reshape(-1)}
    for p_i, pol in enumerate(policies):
        w_all = np.asarray(whole.sel(policy=pol).transpose("altitude_m", "alpha").values,
                           dtype=float)
        w_st = np.asarray(steady.sel(policy=pol).transpose("altitude_m", "alpha").values,
                          dtype=float)
        cols[f"{pol}_all"] = (w_all / b).reshape(-1)
        cols[f"{pol}_steady"] = (w_st / b).reshape(-1)
        for j in range(len(al)):
            style = dict(color=f"C{p_i}", marker="o", ms=3, lw=1.2, label=pol)
            axes[0, j].plot(hs, w_all[:, j] / b[:, j], **style)
            axes[1, j].plot(hs, w_st[:, j] / b[:, j], **style)
    for j, a in enumerate(al):
        axes[0, j].set_title(f"α = {a:g}", fontsize=9)
        axes[1, j].set_xlabel("altitude H [m]")
        for i in range(2):
            axes[i, j].set_yscale("log")
            axes[i, j].axhline(1.0, color="k", lw=0.8, ls="--")
            axes[i, j].grid(True, alpha=0.3, which="both")
    axes[0, 0].set_ylabel(f"slots 1..{spec.slots}: mean PCRB / bound")
    axes[1, 0].set_ylabel("last half: mean PCRB / bound")
    axes[0, 0].legend(fontsize=6)
    fig.suptitle(f"weighted actual PCRB over the steady-state bound ({spec.trials} trials × "
                 f"{spec.slots} slots, γ_C = 0)", fontsize=9)
    stem = "figpolicies"
    paths = save_figure(fig, out_dir, stem)
    import matplotlib.pyplot as plt

    plt.close(fig)
    paths.append(write_csv(out_dir / f"{stem}.csv", cols))
    return paths
