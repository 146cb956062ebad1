"""Plane geometry figure: tracking a vehicle on a road with a 90° bend.

One trial of ``examples/plane_road.toml`` (the object follows the road of
:func:`uavisac.simulation.paths.road_bend`, written beside the figure as ``road_bend.csv``; the
UAV starts 20 m behind it with the same velocity; α = 0.5) under ``proposed`` and the
``right-above`` benchmark with the same random stream, and a third run of ``proposed`` in
which the UAV may climb (``max_climb_mps`` = 5 m/s within 20–150 m). Panels:

- top views (x, y) of the object's path, the UAV's path and the estimated object path
  (UAV position + estimated relative position) with 2σ position ellipses every few slots,
  proposed beside right-above;
- the weighted actual PCRB over time for the three runs;
- the altitude profile of the climbing run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavisac.experiments.output import new_figure, save_figure, write_csv
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate


def road_scenario(path_csv: Path, slots: int = 150) -> Scenario:
    """The scenario of ``examples/plane_road.toml``: the object on ``path_csv`` (the road
    with a 90° bend, :func:`uavisac.simulation.paths.road_bend`), the UAV 20 m behind it."""
    return Scenario(geometry="plane", slots=slots, trajectory_csv=str(path_csv),
                    uav_x_m=-20.0, uav_vx_mps=10.0)


def _ellipse(cov_xx, cov_xy, cov_yy, n_sigma=2.0, n=48):
    """Points of the n_sigma ellipse of a 2 × 2 covariance (centred at 0)."""
    w, v = np.linalg.eigh(np.array([[cov_xx, cov_xy], [cov_xy, cov_yy]]))
    t = np.linspace(0.0, 2.0 * np.pi, n)
    circle = np.stack([np.cos(t), np.sin(t)])
    return (v @ (n_sigma * np.sqrt(np.maximum(w, 0.0))[:, None] * circle))


def make_figure(out_dir: Path, *, slots: int = 150, seed: int = 2, alpha: float = 0.5,
                every: int = 3, ellipse_scale: float = 50.0) -> list[Path]:
    """Write ``figplane.png``, ``figplane.pdf``, ``figplane.csv`` and ``road_bend.csv`` into
    ``out_dir``.

    Parameters
    ----------
    out_dir : Path
    slots : int
        Horizon (default 150 slots = 30 s, the whole road).
    seed : int
        Run seed (the same for every run).
    alpha : float
        Weight α.
    every : int
        Slots between drawn ellipses.
    ellipse_scale : float
        The 2σ ellipses are drawn magnified by this factor (they are centimetres wide).
    """
    from uavisac.simulation.paths import road_bend, write_path_csv

    out_dir = Path(out_dir)
    road = write_path_csv(out_dir / "road_bend.csv", road_bend())
    scen = road_scenario(road, slots)
    base = SystemParams(alpha=alpha)
    climb = base.replace(max_climb_mps=5.0, min_altitude_m=20.0, max_altitude_m=150.0)
    runs = {
        "proposed": simulate(base, scen, "proposed", alpha, seed),
        "right-above": simulate(base, scen, "right-above", alpha, seed),
        "proposed-climbing": simulate(climb, scen, "proposed", alpha, seed),
    }
    data = {"time_s": runs["proposed"].column("time_s"),
            "object_x_m": runs["proposed"].column("object_x_m"),
            "object_y_m": runs["proposed"].column("object_y_m")}
    for name, r in runs.items():
        key = name.replace("-", "_")
        ux, uy = r.column("uav_x_m"), r.column("uav_y_m")
        data[f"uav_x_{key}_m"] = ux
        data[f"uav_y_{key}_m"] = uy
        data[f"est_object_x_{key}_m"] = ux + r.column("est_x_m")
        data[f"est_object_y_{key}_m"] = uy + r.column("est_y_m")
        data[f"altitude_{key}_m"] = r.column("altitude_m")
        data[f"pcrb_weighted_actual_{key}"] = r.column("pcrb_weighted_actual")
        data[f"rmse_pos_{key}_m"] = np.full(slots + 1, r.summary()["metrics"]["rmse_pos_m"])
    paths = [road, write_csv(out_dir / "figplane.csv", data)]

    fig, axes = new_figure(2, 2, figsize=(11, 9))
    for ax, name in zip(axes[0], ("proposed", "right-above"), strict=True):
        r = runs[name]
        key = name.replace("-", "_")
        ax.plot(data["object_x_m"], data["object_y_m"], "k-", lw=1.5, label="object (road)")
        ax.plot(data[f"uav_x_{key}_m"], data[f"uav_y_{key}_m"], "-", color="C0", lw=1.2,
                label="UAV")
        ax.plot(data[f"est_object_x_{key}_m"], data[f"est_object_y_{key}_m"], ":",
                color="C3", lw=1.0, label="estimated object")
        for n in range(every, slots + 1, every):
            e = _ellipse(r.column("cov_x_x")[n], r.column("cov_x_y")[n],
                         r.column("cov_y_y")[n]) * ellipse_scale
            ax.plot(data[f"est_object_x_{key}_m"][n] + e[0],
                    data[f"est_object_y_{key}_m"][n] + e[1], "-", color="C3", lw=0.8)
        m = r.summary()["metrics"]
        ax.set_title(f"{name}: RMSE {m['rmse_pos_m']:.3g} m, {m['rmse_vel_mps']:.3g} m/s\n"
                     f"the bend; 2σ position ellipses ×{ellipse_scale:g} every {every} slots",
                     fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_xlim(40.0, 130.0)  # the bend (the whole road is in the CSV)
        ax.set_ylim(-20.0, 70.0)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    ax = axes[1, 0]
    t = data["time_s"]
    for name, style in (("proposed", "-"), ("right-above", "--"), ("proposed-climbing", ":")):
        ax.semilogy(t[1:], data[f"pcrb_weighted_actual_{name.replace('-', '_')}"][1:], style,
                    label=name)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("weighted actual PCRB [mixed m², m²/s²]")
    ax.set_title(rf"weighted actual PCRB ($\alpha$ = {alpha:g})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(t, data["altitude_proposed_climbing_m"], "-", label="proposed, climbing")
    ax.plot(t, data["altitude_proposed_m"], "--", label="fixed altitude")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("UAV altitude H [m]")
    ax.set_title("altitude profile (max climb 5 m/s, 20–150 m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths += save_figure(fig, out_dir, "figplane")
    return paths
