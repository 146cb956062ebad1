"""
Compare the policies with a Monte Carlo
=======================================

The trajectory-design policies of :mod:`uavisac.design.policies` flown in the
reference scenario (α = 0.5, 100 slots of 0.2 s), many trials each, with the numba engine
:func:`uavisac.engine.montecarlo.run_montecarlo` (also ``uavisac.engine.run_montecarlo``
and ``uavisac montecarlo``):

- ``proposed``: (P1) solved globally every slot;
- ``paper-sca``: the paper's SCA iteration of (P1.k), verbatim;
- ``fixed-angle``: steer to the (SP1) optimum x*;
- ``right-above``: the paper's benchmark, the UAV right above the object;
- ``receding-horizon``: plans several slots ahead through the PCRB recursion
  (:mod:`uavisac.design.receding`).

Every trial uses its own counter-based random stream, so the statistics are bit-for-bit the
same whatever the number of threads or chunk size; the same seed gives every policy the
same object motion and noise.
"""

# %%
# Run the engine
# --------------
# The first call compiles the engine (once per geometry; the time is measured on the
# :doc:`/benchmarks` page) or loads it from numba's on-disk cache; the rest is fast
# (millions of trial-steps per second).

import matplotlib.pyplot as plt
import numpy as np

from uavisac import SystemParams
from uavisac.design.policies import POLICIES
from uavisac.design.sp1 import optimal_state
from uavisac.engine import run_montecarlo
from uavisac.simulation import Scenario

params = SystemParams()
scenario = Scenario(slots=100)
TRIALS = 1000  # small for the documentation build; 10^4 to 10^5 in studies

results = {policy: run_montecarlo(params, scenario, policy, alpha=0.5, trials=TRIALS, seed=11)
           for policy in POLICIES}
for policy, res in results.items():
    print(f"{policy:12s} {res.trial_steps_per_s / 1e6:5.2f}e6 trial-steps/s "
          f"(compile or cache load {res.compile_s:.1f} s)")

# %%
# Slot-averaged metrics
# ---------------------
# :meth:`~uavisac.engine.montecarlo.MonteCarloResult.summary` averages over slots 1..N.
# The NEES of a consistent filter has mean 2 (two state components) and stays in the χ²
# band of the run's size.

print(f"{'policy':12s} {'RMSE pos':>9s} {'RMSE vel':>9s} {'w. PCRB':>9s} {'NEES':>6s} "
      f"{'band 95 %':>13s} {'R < γ_C':>8s}")
for policy, res in results.items():
    m = res.summary()["metrics"]
    lo, hi = m["nees_band95_all_slots"]
    print(f"{policy:12s} {m['rmse_pos_m']:9.4g} {m['rmse_vel_mps']:9.4g} "
          f"{m['mean_pcrb_weighted_actual']:9.3e} {m['nees_mean']:6.3f} "
          f"{lo:6.3f}–{hi:6.3f} {m['qos_violation_rate']:8.2%}")

# %%
# RMSE against the bound, slot by slot
# ------------------------------------
# ``stats`` is an :class:`xarray.Dataset` over slots. The RMSE of a consistent, efficient
# filter follows the square root of the actual PCRB (the bound evaluated at the true
# state). Right-above has a velocity error two orders of magnitude larger.

fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
for i, (policy, res) in enumerate(results.items()):
    color = f"C{i}"
    st = res.stats.isel(slot=slice(1, None))
    t = st["time_s"].values
    for ax, rmse, pcrb in ((axes[0], "rmse_pos_m", "mean_pcrb_pos_actual"),
                           (axes[1], "rmse_vel_mps", "mean_pcrb_vel_actual")):
        ax.semilogy(t, st[rmse].values, color=color, label=f"{policy} RMSE")
        ax.semilogy(t, np.sqrt(st[pcrb].values), color=color, ls="--", lw=1)
axes[0].set(xlabel="time (s)", ylabel="position error (m)",
            title="RMSE (solid) and √PCRB (dashed)")
axes[1].set(xlabel="time (s)", ylabel="velocity error (m/s)")
axes[0].legend(fontsize=8)
fig.tight_layout()

# %%
# Where the UAV flies
# -------------------
# The mean elevation angle over the trials: the proposed and SCA designs settle near the
# (SP1) angle φ* (dotted), right-above at 90°.

phi_star = optimal_state(params, alpha=0.5).phi_star_deg
fig, ax = plt.subplots(figsize=(6, 3.5))
for policy, res in results.items():
    st = res.stats.isel(slot=slice(1, None))
    ax.plot(st["time_s"].values, np.degrees(st["mean_elev_rad"].values), label=policy)
ax.axhline(phi_star, color="k", ls=":", label=f"φ* = {phi_star:.2f}°")
ax.set(xlabel="time (s)", ylabel="mean elevation (deg)")
ax.legend(fontsize=8)
fig.tight_layout()
