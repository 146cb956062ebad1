"""Several objects (issue 18): one UAV tracks three objects and splits its power.

One trial (the engine's trace; equal to ``simulate``'s) of three objects in the default
layout of ``--objects 3`` (:func:`uavisac.simulation.objects_loop.default_layout`: object 0
the plane's default, 10 m/s along x with the UAV 20 m behind it; objects 1 and 2 start on a
40 m circle, moving at 8 m/s), the served device on object 0, objective ``sum``, α = 0.5,
under ``proposed`` (the joint design of the UAV's displacement and the shares) and
``uniform`` (β = 1/3, the displacement designed), with the same random stream. Panels:

- top view (x, y) of the three objects' paths and the UAV's path under both policies;
- the power shares β_k over time under ``proposed`` (``uniform``: 1/3);
- each object's weighted actual PCRB over time, ``proposed`` against ``uniform``;
- the objective Σ_k w_k f_k (the weighted actual PCRBs) over time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavisac.experiments.output import new_figure, save_figure, write_csv
from uavisac.params import SystemParams
from uavisac.simulation import objects_loop as ol
from uavisac.simulation.scenario import Scenario

POLICIES = ("proposed", "uniform")


def make_figure(out_dir: Path, *, slots: int = 40, seed: int = 3, alpha: float = 0.5,
                n_objects: int = 3) -> list[Path]:
    """Write ``figobjects.png``, ``figobjects.pdf`` and ``figobjects.csv`` into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
    slots : int
        Horizon (default 40 slots = 8 s).
    seed : int
        Run seed (the same for both policies).
    alpha : float
        Weight α.
    n_objects : int
        Objects in the default layout (3).
    """
    from uavisac.engine.montecarlo import run_montecarlo

    out_dir = Path(out_dir)
    params = SystemParams(alpha=alpha)
    scen = Scenario(geometry="objects", slots=slots, objects=ol.default_layout(n_objects))
    m = n_objects
    names = ol.LONG_TRACE.names
    runs = {}
    for pol in POLICIES:
        r = run_montecarlo(params, scen, pol, alpha, trials=1, seed=seed, trace_trials=(0,))
        runs[pol] = ol.long_trace(r.trace(0)).reshape(slots + 1, m, len(names))

    def col(pol, name):
        return runs[pol][:, :, names.index(name)]

    t = col("proposed", "time_s")[:, 0]
    data = {"time_s": t}
    for pol in POLICIES:
        key = pol.replace("-", "_")
        data[f"uav_x_{key}_m"] = col(pol, "uav_x_m")[:, 0]
        data[f"uav_y_{key}_m"] = col(pol, "uav_y_m")[:, 0]
        for k in range(m):
            data[f"share_{k}_{key}"] = col(pol, "power_share")[:, k]
            data[f"pcrb_weighted_actual_{k}_{key}"] = col(pol, "pcrb_weighted_actual")[:, k]
        data[f"objective_actual_{key}"] = col(pol, "pcrb_weighted_actual").sum(axis=1)
    for k in range(m):
        data[f"object_{k}_x_m"] = col("proposed", "object_x_m")[:, k]
        data[f"object_{k}_y_m"] = col("proposed", "object_y_m")[:, k]
    paths = [write_csv(out_dir / "figobjects.csv", data)]

    fig, axes = new_figure(2, 2, figsize=(11, 9))
    ax = axes[0, 0]
    for k in range(m):
        ax.plot(data[f"object_{k}_x_m"], data[f"object_{k}_y_m"], "-", color=f"C{k + 2}",
                lw=1.5, label=f"object {k}" + (" (served)" if k == scen.served_object else ""))
        ax.plot(data[f"object_{k}_x_m"][0], data[f"object_{k}_y_m"][0], "o",
                color=f"C{k + 2}", ms=4)
    for pol, style in zip(POLICIES, ("-", "--"), strict=True):
        key = pol.replace("-", "_")
        ax.plot(data[f"uav_x_{key}_m"], data[f"uav_y_{key}_m"], style, color="k", lw=1.2,
                label=f"UAV, {pol}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title(f"top view: {m} objects and the UAV ({slots} slots)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    for k in range(m):
        ax.plot(t[1:], data[f"share_{k}_proposed"][1:], "-", color=f"C{k + 2}",
                label=f"object {k}")
    ax.axhline(1.0 / m, color="k", ls="--", lw=1.0, label="uniform (1/M)")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"power share $\beta_k$")
    ax.set_title("power shares of proposed", fontsize=10)
    ax.set_ylim(0.0, 1.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    for k in range(m):
        for pol, style in zip(POLICIES, ("-", "--"), strict=True):
            ax.semilogy(t[1:], data[f"pcrb_weighted_actual_{k}_{pol}"][1:], style,
                        color=f"C{k + 2}", label=f"object {k}, {pol}")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("weighted actual PCRB [mixed m², m²/s²]")
    ax.set_title(rf"each object's PCRB ($\alpha$ = {alpha:g})", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax = axes[1, 1]
    for pol, style in zip(POLICIES, ("-", "--"), strict=True):
        v = data[f"objective_actual_{pol}"]
        ax.plot(t[1:], v[1:], style, color="k",
                label=f"{pol}: mean {np.mean(v[1:]):.4g}")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"$\Sigma_k w_k f_k$ (actual)")
    ax.set_title("the objective (sum over the objects)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths += save_figure(fig, out_dir, "figobjects")
    return paths


__all__ = ["make_figure"]
