"""
A parameter sweep on a Dask cluster
===================================

A sweep is a grid of system parameters, weights and policies with a Monte Carlo at every
point (:mod:`uavisac.sweep`). It runs on any ``dask.distributed`` cluster: local worker
processes (``uavisac sweep spec.toml --workers 2``), an existing scheduler
(``--scheduler tcp://host:8786``) or, from Python, a client you made yourself, as here. The
results go to a Zarr store that a later run resumes where an interrupted one stopped.

This tutorial starts a Dask ``LocalCluster`` with two worker processes, runs a tiny grid
(2 altitudes × 2 policies, 256 trials × 100 slots a point) and plots a steady-state view.
"""

# %%
# The spec
# --------
# The same keys as a sweep TOML file (``examples/sweep.toml``), validated completely before
# any work starts by :func:`uavisac.sweep.spec.parse_spec` (a file:
# :func:`uavisac.sweep.spec.load_spec`). Every point uses the same seed: common random
# numbers make differences between points sharper.

import logging
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
from distributed import Client

from uavisac.sweep import open_sweep, parse_spec, run_sweep
from uavisac.sweep.runner import local_cluster
from uavisac.sweep.views import select_view

spec = parse_spec({
    "trials": 256,
    "slots": 100,
    "seed": 7,
    "grid": {"altitude_m": [30.0, 60.0], "alpha": [0.5], "policy": ["proposed", "right-above"]},
})
print(spec.axes, spec.shape, f"{spec.n_points} points")
for point in spec.points():
    print(point.label())

# %%
# The cluster and the run
# -----------------------
# :func:`uavisac.sweep.runner.local_cluster` is a ``distributed.LocalCluster`` of worker
# processes with one thread each (each point runs the numba engine on one thread), tuned
# to keep the scheduler's own CPU use low; any other cluster works the same way, e.g.
# ``Client("tcp://scheduler:8786")``. :func:`uavisac.sweep.runner.run_sweep` sends the
# missing points to the workers and writes each result to the store as soon as it arrives.

logging.getLogger("distributed").setLevel(logging.ERROR)  # quiet cluster start and close
store = Path(tempfile.mkdtemp(prefix="uavisac-sweep-")) / "sweep.zarr"
with local_cluster(2) as cluster, Client(cluster) as client:
    print(type(cluster).__name__, f"with {len(client.scheduler_info()['workers'])} workers")
    report = run_sweep(spec, store, client=client)
print(f"computed {report.computed} of {report.total} points, "
      f"{report.trial_steps:.3g} trial-steps in {report.compute_s:.1f} s on "
      f"{report.workers} workers")

# %%
# Running it again finds every point done and needs no cluster at all:

again = run_sweep(spec, store, workers=2)
print(f"already done: {again.already_done}, computed: {again.computed}")

# %%
# Reading the store
# -----------------
# :func:`uavisac.sweep.store.open_sweep` gives a lazy :class:`xarray.Dataset` over the grid
# axes and the slot; :func:`uavisac.sweep.views.select_view` reduces a statistic to its
# steady-state value (mean over the last half of the slots), as ``uavisac plot`` does.

ds = open_sweep(store)
print(ds["rmse_vel_mps"].dims, dict(ds["rmse_vel_mps"].sizes))
view = select_view(ds, x="altitude_m", y="rmse_vel_mps", hue="policy", sel={"alpha": "0.5"})
print(view.to_pandas())

fig, ax = plt.subplots(figsize=(6, 3.5))
for policy in view["policy"].values:
    ax.semilogy(view["altitude_m"].values, view.sel(policy=policy).values, "o-", label=policy)
ax.set(xlabel="altitude H (m)", ylabel="steady RMSE of velocity (m/s)", title="α = 0.5")
ax.legend()
fig.tight_layout()
