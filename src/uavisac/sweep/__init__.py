"""Parameter sweeps: a grid of parameters and policies with a Monte Carlo at every point.

* :mod:`~uavisac.sweep.spec` – the TOML spec, validated completely up front;
* :mod:`~uavisac.sweep.runner` – running it on Dask (local processes or a scheduler);
* :mod:`~uavisac.sweep.store` – the resumable, crash-safe Zarr results store;
* :mod:`~uavisac.sweep.views` – steady-state views and plots of a store.
"""

from uavisac.sweep.runner import SweepReport, SweepRunError, run_sweep
from uavisac.sweep.spec import GridPoint, SweepSpec, load_spec, parse_spec
from uavisac.sweep.store import SweepStoreError, open_sweep

__all__ = ["GridPoint", "SweepReport", "SweepRunError", "SweepSpec", "SweepStoreError",
           "load_spec", "open_sweep", "parse_spec", "run_sweep"]
