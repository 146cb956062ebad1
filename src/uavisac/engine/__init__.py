"""Monte Carlo engine (many trials at once, streamed statistics) and the real-time tracker."""

from uavisac.engine.montecarlo import MonteCarloResult, nees_band, run_montecarlo
from uavisac.engine.realtime import PlaneRealTimeTracker, RealTimeTracker


def code_stamp() -> str:
    """Hex digest of every kernel source the compiled engine can inline (what stores and
    checkpoints record so that results of other code are not mixed in)."""
    from uavisac.engine._cache import package_stamp

    return package_stamp().hex()


__all__ = ["MonteCarloResult", "PlaneRealTimeTracker", "RealTimeTracker", "code_stamp",
           "nees_band", "run_montecarlo"]
