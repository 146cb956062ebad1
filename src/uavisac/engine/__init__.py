"""Monte Carlo engine (many trials at once, streamed statistics) and the real-time tracker."""

from uavisac.engine.montecarlo import MonteCarloResult, nees_band, run_montecarlo
from uavisac.engine.realtime import RealTimeTracker

__all__ = ["MonteCarloResult", "RealTimeTracker", "nees_band", "run_montecarlo"]
