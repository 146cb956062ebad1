"""Monte Carlo figure: RMSE against √PCRB (actual) over time for the four policies.

One Monte Carlo run per policy (``proposed``, ``paper-sca``, ``fixed-angle``,
``right-above``) of the reference scenario with the same seed, hence the same random
streams. Panels: the RMSE of the relative position estimate with √(mean actual PCRB_x), and
the same for the velocity, against time. The RMSE of a consistent, efficient tracker sits on
its √PCRB line; the gap shows the EKF's loss against the bound.

The right-above position RMSE (and its √PCRB) dips at t = 1 s: the slot in which the UAV,
still at full relative speed, passes over the object, where the Doppler is a pure position
measurement (docs/errata.md, N1). Files: ``figmc.png``, ``figmc.pdf``, ``figmc.csv``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavisac.experiments.output import new_figure, save_figure, write_csv
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario

POLICY_ORDER = ("proposed", "paper-sca", "fixed-angle", "right-above")


def make_figure(out_dir: Path, *, trials: int = 2000, slots: int = 200, seed: int = 1,
                alpha: float = 0.5) -> list[Path]:
    """Write ``figmc.png``, ``figmc.pdf`` and ``figmc.csv`` into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
    trials, slots : int
        Monte Carlo size per policy (default 2000 × 200, about a minute in total).
    seed : int
        Run seed, the same for every policy.
    alpha : float
        Weight α.
    """
    from uavisac.engine.montecarlo import run_montecarlo

    out_dir = Path(out_dir)
    params = SystemParams(alpha=alpha)
    scenario = Scenario(slots=slots)
    runs = {p: run_montecarlo(params, scenario, p, alpha, trials=trials, seed=seed)
            for p in POLICY_ORDER}
    t = runs["proposed"].stats["time_s"].values
    data: dict[str, np.ndarray] = {"time_s": t}
    for p, r in runs.items():
        s = r.stats
        key = p.replace("-", "_")
        data[f"rmse_pos_m_{key}"] = s["rmse_pos_m"].values
        data[f"sqrt_pcrb_pos_actual_m_{key}"] = np.sqrt(s["mean_pcrb_pos_actual"].values)
        data[f"rmse_vel_mps_{key}"] = s["rmse_vel_mps"].values
        data[f"sqrt_pcrb_vel_actual_mps_{key}"] = np.sqrt(s["mean_pcrb_vel_actual"].values)
        data[f"nees_mean_{key}"] = s["nees_mean"].values
    paths = [write_csv(out_dir / "figmc.csv", data)]

    fig, axes = new_figure(1, 2, figsize=(11, 4.2))
    sl = slice(1, None)  # slot 0 is the prior
    # proposed drawn wide and translucent: it often coincides with fixed-angle
    styles = {"proposed": (3.5, 0.45), "paper-sca": (1.2, 1.0), "fixed-angle": (1.0, 1.0),
              "right-above": (1.2, 1.0)}
    for p, color in zip(POLICY_ORDER, ("C0", "C1", "C2", "C3"), strict=True):
        key = p.replace("-", "_")
        lw, al = styles[p]
        for ax, q, unit in ((axes[0], "pos", "m"), (axes[1], "vel", "mps")):
            ax.semilogy(t[sl], data[f"rmse_{q}_{unit}_{key}"][sl], "-", color=color, lw=lw,
                        alpha=al, label=f"RMSE, {p}")
            ax.semilogy(t[sl], data[f"sqrt_pcrb_{q}_actual_{unit}_{key}"][sl], "--",
                        color=color, lw=1.0, label=f"√PCRB, {p}")
    axes[0].set_ylabel("relative position error (m)")
    axes[0].set_title("position: RMSE (solid) and √PCRB$_x$ actual (dashed)")
    axes[1].set_ylabel("relative velocity error (m/s)")
    axes[1].set_title("velocity: RMSE (solid) and √PCRB$_v$ actual (dashed)")
    for ax in axes:
        ax.set_xlabel("time t (s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=7, ncol=2, loc="best")
    fig.suptitle(f"Monte Carlo, {trials} trials per policy, seed {seed}, α = {alpha:g}",
                 fontsize=10)
    fig.tight_layout()
    paths += save_figure(fig, out_dir, "figmc")
    return paths
