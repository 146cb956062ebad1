"""Options and input resolution shared by the run commands (simulate, montecarlo, sweep)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from uavisac.params import ParameterError, SystemParams, parse_param_assignments
from uavisac.simulation.scenario import Scenario, load_scenario_file


@dataclasses.dataclass(frozen=True)
class RunInputs:
    """Everything a run needs, resolved from a scenario file and flags (flags win)."""

    params: SystemParams
    scenario: Scenario
    policy: str
    alpha: float
    seed: int


def resolve_run_inputs(
    config: Path | None,
    param: list[str] | None,
    policy: str | None,
    alpha: float | None,
    slots: int | None,
    seed: int | None,
    geometry: str | None = None,
) -> RunInputs:
    """Combine defaults < scenario file < flags into validated run inputs.

    Raises
    ------
    ParameterError
        For any invalid or unknown name or value (the message names it).
    FileNotFoundError
        For a missing scenario file.
    """
    from uavisac.design.policies import policy_code

    scenario = Scenario()
    file_params: dict = {}
    run: dict = {}
    if config is not None:
        sf = load_scenario_file(config)
        scenario, file_params, run = sf.scenario, sf.params, sf.run
    values = dict(file_params)
    values.update(parse_param_assignments(param or []))
    params = SystemParams.from_mapping(values)
    if geometry is not None and geometry != scenario.geometry:
        scenario = scenario.replace(geometry=geometry)
    if slots is not None:
        scenario = scenario.replace(slots=slots)
    policy = policy if policy is not None else run.get("policy", "proposed")
    policy_code(policy)
    alpha = alpha if alpha is not None else run.get("alpha", params.alpha)
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not 0.0 <= alpha <= 1.0:
        raise ParameterError(f"parameter alpha={alpha!r} out of range; allowed: [0, 1]")
    params = params.replace(alpha=float(alpha))
    seed = seed if seed is not None else run.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"seed={seed!r} is not allowed; allowed: an integer >= 0")
    return RunInputs(params, scenario, policy, float(alpha), int(seed))
