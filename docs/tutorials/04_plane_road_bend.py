"""
Tracking a vehicle on a road with a bend (plane geometry)
=========================================================

The paper's footnote 1 extension: the object moves anywhere on the ground and the UAV carries
a planar array that measures the elevation *and* the azimuth (:mod:`uavisac.model.plane`).
Here the object follows a road with a 90° bend (:func:`uavisac.simulation.paths.road_bend`:
80 m east at 10 m/s, a quarter circle of 20 m radius, then north), given as a path file; the
UAV starts 20 m behind it. The filter keeps its constant-velocity model
(:mod:`uavisac.estimation.ekf_plane`) and the design solves (P1) in the plane every slot
(the ``proposed`` policy of the plane, :func:`uavisac.design.plane_policies.plane_proposed`).
"""

# %%
# One trial with ``simulate``
# ---------------------------
# The path is written to a CSV with columns ``time_s, x_m, y_m, vx_mps, vy_mps``; the
# scenario names it in ``trajectory_csv`` (``examples/plane_road.toml`` is the same set-up as
# a file).

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from uavisac import SystemParams
from uavisac.engine import run_montecarlo
from uavisac.simulation import Scenario, simulate
from uavisac.simulation.paths import road_bend, write_path_csv

road = write_path_csv(Path(tempfile.mkdtemp()) / "road_bend.csv", road_bend())
scenario = Scenario(geometry="plane", slots=150, trajectory_csv=str(road), uav_x_m=-20.0)
params = SystemParams()
runs = {p: simulate(params, scenario, p, alpha=0.5, seed=2) for p in ("proposed",
                                                                       "right-above")}
for name, r in runs.items():
    m = r.summary()["metrics"]
    print(f"{name:12s} RMSE {m['rmse_pos_m']:.3g} m, {m['rmse_vel_mps']:.3g} m/s, "
          f"mean weighted actual PCRB {m['mean_pcrb_weighted_actual']:.3g}")

fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
for ax, (name, r) in zip(axes, runs.items(), strict=True):
    c = r.column
    ax.plot(c("object_x_m"), c("object_y_m"), "k-", label="object (road)")
    ax.plot(c("uav_x_m"), c("uav_y_m"), "-", lw=0.8, label="UAV")
    ax.plot(c("uav_x_m") + c("est_x_m"), c("uav_y_m") + c("est_y_m"), "r:",
            label="estimated object")
    ax.set_xlim(40, 130)
    ax.set_ylim(-20, 70)
    ax.set_aspect("equal")
    ax.set_title(name)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8, loc="lower right")
fig.tight_layout()

# %%
# The weighted PCRB over time
# ---------------------------
# The velocity bound dominates in the plane: the Doppler measures the radial relative
# velocity only, the tangential one is learned from the track (errata E23). ``proposed``
# moves the UAV sideways every slot to rotate the line of sight.

fig, ax = plt.subplots(figsize=(6, 3.5))
for name, r in runs.items():
    ax.semilogy(r.column("time_s")[1:], r.column("pcrb_weighted_actual")[1:], label=name)
ax.set_xlabel("time t [s]")
ax.set_ylabel("weighted actual PCRB")
ax.legend()
fig.tight_layout()

# %%
# A Monte Carlo over the same road
# --------------------------------
# The path is the same in every trial; the measurement noise is not. The CV filter is
# conservative on this noiseless path (mean NEES below its 4-dof value).

for name in ("proposed", "right-above"):
    mc = run_montecarlo(params, scenario, name, 0.5, trials=256, seed=1)
    m = mc.summary()["metrics"]
    print(f"{name:12s} RMSE {m['rmse_pos_m']:.3g} m, {m['rmse_vel_mps']:.3g} m/s, "
          f"NEES {m['nees_mean']:.3g} (4 dof), weighted PCRB "
          f"{m['mean_pcrb_weighted_actual']:.3g}")
print("object speed at the end:", np.hypot(runs["proposed"].column("object_vx_mps")[-1],
                                           runs["proposed"].column("object_vy_mps")[-1]))
