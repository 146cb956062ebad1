"""
Reproduce Fig. 2 of the paper
=============================

Fig. 2 of the paper has three panels: (a) the UAV and object trajectories and the weighted
actual PCRB of one closed-loop run, proposed design against the right-above benchmark;
(b) the fixed elevation angle φ* of the optimal relative motion state (SP1) against the
altitude H; (c) the sensing–communication bound. Each panel is one function of
:mod:`uavisac.experiments`, which writes the figure (PNG, PDF) and its data (CSV) into a
folder, exactly what ``uavisac figure 2a --out figs/`` does.
"""

# %%
# The three figure functions
# --------------------------
# :data:`uavisac.experiments.FIGURES` maps the names accepted by ``uavisac figure`` to the
# functions. Each returns the list of files it wrote.

import tempfile
from pathlib import Path

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np

from uavisac import SystemParams
from uavisac.design.sp1 import critical_altitude_m
from uavisac.experiments import FIGURES, fig2a, fig2b, fig2c

print(FIGURES)
out = Path(tempfile.mkdtemp(prefix="uavisac-fig2-"))


def show(png: Path) -> None:
    """Display a PNG written by a figure function (and nothing else)."""
    plt.close("all")  # a figure function may leave its own figure open
    fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
    ax.imshow(mpimg.imread(png))
    ax.set_axis_off()
    fig.tight_layout()


# %%
# Fig. 2a: one closed-loop run, proposed against right-above
# ----------------------------------------------------------
# The reference scenario: the UAV starts 20 m behind an object moving at 10 m/s, α = 0.5,
# 100 slots of 0.2 s, the same random stream for both policies (so the object's trajectory
# is the same). The proposed design settles at the (SP1) elevation; right-above sits where
# the Doppler carries no velocity information, and its weighted PCRB stays orders of
# magnitude higher.

files = fig2a.make_figure(out, slots=100, seed=1)
print([f.name for f in files])
show(out / "fig2a.png")

# %%
# The CSV holds the plotted data (every third slot, as in the paper):

data = np.genfromtxt(out / "fig2a.csv", delimiter=",", names=True)
print(data.dtype.names)
print("final UAV-object distance, proposed: "
      f"{data['object_pos_m'][-1] - data['uav_pos_proposed_m'][-1]:.2f} m")

# %%
# Fig. 2b: φ* against the altitude
# --------------------------------
# φ* = arctan(H / x*) with x* of Proposition 1 (:func:`uavisac.design.sp1.optimal_state`).
# For α = 0 it is arctan √2 = 54.74° at every altitude; for α = 1 it is 90° up to
# H~ = √5 c a_2 / (2 a_1) ≈ 40.25 m (with the corrected ξ(H), erratum E2) and drops right
# after it.

fig2b.make_figure(out, n_points=200)
show(out / "fig2b.png")

print(f"H~ = {critical_altitude_m(SystemParams()):.3f} m")

# %%
# Fig. 2c: the sensing–communication bound
# ----------------------------------------
# With a_1 = 0.15, the sensing performance 1/g(x, 0) of (SP1) against the achievable rate
# R(x), traced over the relative position x, one curve per α; the (SP1) optimum is marked.

fig2c.make_figure(out, a1=0.15, n_points=400)
show(out / "fig2c.png")
optima = np.genfromtxt(out / "fig2c_optima.csv", delimiter=",", names=True)
for row in optima:
    print(f"alpha = {row['alpha']:.2f}: x* = {row['x_star_m']:7.3f} m, "
          f"R = {row['rate_bps_hz']:.3f} bps/Hz")
