"""Monte Carlo engine (many trials at once, streamed statistics) and the real-time tracker."""

import os

# GNU OpenMP (numba's usual threading layer) lets its worker threads spin after a parallel
# region; on a busy machine they take the cores from the Python thread between the short
# regions of the stepped engine (one per slot): ~8 ms a slot instead of ~0.1 ms, measured
# (docs/benchmarks.md, 2026-12-20 stepped engine). Passive waiting costs the Monte Carlo
# loops nothing (one region per chunk of seconds). Read when numba loads the layer; a value
# set by the user wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from uavisac.engine.montecarlo import (  # noqa: E402
    MonteCarloResult,
    nees_band,
    run_montecarlo,
)
from uavisac.engine.realtime import PlaneRealTimeTracker, RealTimeTracker  # noqa: E402


def code_stamp() -> str:
    """Hex digest of every kernel source the compiled engine can inline (what stores and
    checkpoints record so that results of other code are not mixed in)."""
    from uavisac.engine._cache import package_stamp

    return package_stamp().hex()


__all__ = ["MonteCarloResult", "PlaneRealTimeTracker", "RealTimeTracker", "code_stamp",
           "nees_band", "run_montecarlo"]
