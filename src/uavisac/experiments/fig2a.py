"""Fig. 2a: UAV and object motion and the weighted actual PCRB, proposed vs right-above.

One trial of the reference scenario (the UAV 20 m behind an object moving at 10 m/s, zero
relative velocity, α = 0.5, max_speed_mps = 30) under the ``proposed`` policy and the paper's
``right-above`` benchmark, with the same random stream (the object's trajectory is identical
for both). As in the paper, points are shown every 0.6 s (every third slot of 0.2 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavisac.experiments.output import new_figure, save_figure, write_csv
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate


def make_figure(out_dir: Path, *, slots: int = 100, seed: int = 1, alpha: float = 0.5,
                every_s: float = 0.6) -> list[Path]:
    """Write ``fig2a.png``, ``fig2a.pdf`` and ``fig2a.csv`` into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        Output directory.
    slots : int
        Horizon in slots (default 100 = 20 s).
    seed : int
        Run seed (the same for both policies).
    alpha : float
        Weight α (paper: 0.5).
    every_s : float
        Spacing of the plotted points, s (paper: 0.6 s).
    """
    out_dir = Path(out_dir)
    params = SystemParams(alpha=alpha)
    scenario = Scenario(slots=slots)
    runs = {p: simulate(params, scenario, p, alpha, seed) for p in ("proposed", "right-above")}
    step = max(1, round(every_s / params.slot_s))
    idx = np.arange(0, slots + 1, step)
    prop, ra = runs["proposed"], runs["right-above"]
    t = prop.column("time_s")[idx]
    data = {
        "time_s": t,
        "object_pos_m": prop.column("object_pos_m")[idx],
        "uav_pos_proposed_m": prop.column("uav_pos_m")[idx],
        "uav_pos_right_above_m": ra.column("uav_pos_m")[idx],
        "elev_proposed_deg": np.degrees(prop.column("elev_rad")[idx]),
        "elev_right_above_deg": np.degrees(ra.column("elev_rad")[idx]),
        "pcrb_weighted_actual_proposed": prop.column("pcrb_weighted_actual")[idx],
        "pcrb_weighted_actual_right_above": ra.column("pcrb_weighted_actual")[idx],
    }
    paths = [write_csv(out_dir / "fig2a.csv", data)]

    fig, (ax1, ax2) = new_figure(1, 2, figsize=(10, 4))
    ax1.plot(t, data["object_pos_m"], "k-", lw=1.5, label="object")
    ax1.plot(t, data["uav_pos_proposed_m"], "o-", ms=3, label="UAV, proposed")
    ax1.plot(t, data["uav_pos_right_above_m"], "s--", ms=3, label="UAV, right-above")
    ax1.set_xlabel("time t (s)")
    ax1.set_ylabel("position along the path (m)")
    ax1.set_title("UAV and object trajectories")
    ax1.grid(True, alpha=0.3)
    ax1.legend()
    sl = slice(1, None)  # slot 0 has no measurement yet
    ax2.semilogy(t[sl], data["pcrb_weighted_actual_proposed"][sl], "o-", ms=3,
                 label="proposed")
    ax2.semilogy(t[sl], data["pcrb_weighted_actual_right_above"][sl], "s--", ms=3,
                 label="right-above")
    ax2.set_xlabel("time t (s)")
    ax2.set_ylabel(r"weighted actual PCRB $\alpha$PCRB$_x$+(1-$\alpha$)PCRB$_v$")
    ax2.set_title(rf"weighted actual PCRB ($\alpha$ = {alpha:g})")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend()
    fig.tight_layout()
    paths += save_figure(fig, out_dir, "fig2a")
    return paths
