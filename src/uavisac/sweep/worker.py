"""The task a Dask worker runs for one grid point: a Monte Carlo run, numba on one thread.

Each worker process runs one task at a time on one numba thread (``threads=1``), so N
workers use N cores. Workers of an external cluster must have the same uavisac installed
(the client refuses results of other engine sources) and should be started with
``--nthreads 1`` (one task per process: numba's default threading layer must not be entered
by two threads of one process at once).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

_STAMP: str | None = None


def _engine_stamp() -> str:
    """This process's engine-source stamp, taken once (before the engine is first run)."""
    global _STAMP
    if _STAMP is None:
        from uavisac.sweep.store import engine_stamp

        _STAMP = engine_stamp()
    return _STAMP


def point_task(point: dict[str, Any]) -> dict[str, Any]:
    """Run the Monte Carlo of one grid point and return its per-slot statistics.

    Parameters
    ----------
    point : dict
        ``index``, ``params`` (SystemParams dict), ``scenario`` (Scenario dict), ``policy``,
        ``alpha``, ``trials``, ``seed``, optional ``objects_stats`` (the sweep has the objects
        geometry: the statistics are the served object's, followed by
        ``spec.OBJECTS_STATS``, NaN for a point of another geometry).

    Returns
    -------
    dict
        ``index``, ``names`` (statistics in ``STATS_UNITS`` order), ``data`` (float64 array
        (len(names), slots + 1)), ``trial_steps``, ``seconds`` (worker wall time) and
        ``engine`` (the worker's engine-source stamp).
    """
    from uavisac.engine.montecarlo import STATS_UNITS, run_montecarlo
    from uavisac.params import SystemParams
    from uavisac.simulation.scenario import Scenario

    t0 = time.perf_counter()
    stamp = _engine_stamp()
    params = SystemParams(**point["params"])
    scenario = Scenario(**point["scenario"])
    result = run_montecarlo(params, scenario, point["policy"], point["alpha"],
                            trials=point["trials"], seed=point["seed"], threads=1)
    names = list(STATS_UNITS)
    stats = result.stats
    extra = np.empty((0, result.slots + 1))
    if point.get("objects_stats", False):
        from uavisac.engine.montecarlo import objects_stats
        from uavisac.sweep.spec import OBJECTS_STATS

        extra = np.full((len(OBJECTS_STATS), result.slots + 1), np.nan)
        if scenario.geometry == "objects":
            os_ = objects_stats(result)
            stats = os_.isel(object=scenario.served_object)
            extra = np.stack([np.asarray(os_[name].values, dtype=np.float64)
                              for name in OBJECTS_STATS])
        names += list(OBJECTS_STATS)
    data = np.concatenate([np.stack([np.asarray(stats[name].values, dtype=np.float64)
                                     for name in STATS_UNITS]), extra])
    return {"index": point["index"], "names": names, "data": data,
            "trial_steps": result.trials * result.slots,
            "seconds": time.perf_counter() - t0, "engine": stamp}


def warm_up() -> float:
    """Load (or compile) the engine in this process; returns the seconds it took."""
    t0 = time.perf_counter()
    from uavisac.engine.montecarlo import run_montecarlo

    _engine_stamp()
    run_montecarlo(trials=1, slots=1, threads=1)
    return time.perf_counter() - t0
