"""Closed-loop simulation: slot kernels, per-trial random streams, scenarios, simulator."""

from uavisac.simulation.scenario import Scenario, load_scenario_file
from uavisac.simulation.simulator import SimulationResult, simulate, write_outputs

__all__ = ["Scenario", "SimulationResult", "load_scenario_file", "simulate", "write_outputs"]
