"""Options and input resolution shared by the run commands (simulate, montecarlo, sweep).

Precedence: command-line flags (``--alpha``, ``--altitude``, ``--slots``, ``--seed``,
``--policy``) and ``--param NAME=VALUE`` override the scenario file (``--config``), which
overrides the defaults. A name given twice with different values on the command line
(``--alpha 0.2 --param alpha=0.9``, or two ``--param`` items) is refused, as is a scenario
file that sets a name both at the top level and in ``[params]``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from uavisac.design.registry import PLANE_POLICIES, POLICIES
from uavisac.params import ParameterError, SystemParams, parse_param_assignments, set_once
from uavisac.simulation.scenario import Scenario, load_scenario_file

#: Help of ``--policy`` (from the registry, so that a new policy shows up by itself).
POLICY_HELP = (f"{', '.join(POLICIES)} (in the plane geometry: {', '.join(PLANE_POLICIES)}), "
               "another registered name (`uavisac policies`), PATH.py:NAME or MODULE:NAME.")


@dataclasses.dataclass(frozen=True)
class RunInputs:
    """Everything a run needs, resolved from a scenario file and flags (flags win)."""

    params: SystemParams
    scenario: Scenario
    policy: str
    alpha: float
    seed: int


def check_seed(seed) -> int:
    """``seed`` as an int in 0..2**64 − 1 (``simulation.random.SEED_MAX``), else refused."""
    from uavisac.simulation.random import run_key

    try:
        run_key(seed)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    return int(seed)


def command_line_params(param: list[str] | None, **flags) -> dict:
    """``--param`` items plus the parameter flags (``alpha=...``, ``altitude_m=...``).

    A flag that is None is not given. A name set twice with different values is refused.
    """
    values = parse_param_assignments(param or [])
    for name, value in flags.items():
        if value is not None:
            set_once(values, name, value, "the command line")
    return values


def resolve_run_inputs(
    config: Path | None,
    param: list[str] | None,
    policy: str | None,
    alpha: float | None,
    slots: int | None,
    seed: int | None,
    geometry: str | None = None,
    altitude: float | None = None,
) -> RunInputs:
    """Combine defaults < scenario file < flags into validated run inputs.

    Raises
    ------
    ParameterError
        For any invalid or unknown name or value (the message names it).
    FileNotFoundError
        For a missing scenario file.
    """
    from uavisac.design.registry import check_policy

    cli = command_line_params(param, alpha=alpha, altitude_m=altitude)
    scenario = Scenario()
    file_params: dict = {}
    run: dict = {}
    if config is not None:
        sf = load_scenario_file(config)
        scenario, file_params, run = sf.scenario, sf.params, sf.run
    values = dict(file_params)
    if "alpha" in run:  # the file's top-level alpha (never also in its [params])
        values["alpha"] = run["alpha"]
    values.update(cli)
    params = SystemParams.from_mapping(values)
    if geometry is not None and geometry != scenario.geometry:
        scenario = scenario.replace(geometry=geometry)
    if slots is not None:
        scenario = scenario.replace(slots=slots)
    if policy is not None:
        policy = check_policy(policy, scenario.geometry)
    else:  # a policy file named in a scenario file is relative to that file
        policy = check_policy(run.get("policy", "proposed"), scenario.geometry,
                              None if config is None else Path(config).resolve().parent)
    seed = check_seed(seed if seed is not None else run.get("seed", 0))
    return RunInputs(params, scenario, policy, params.alpha, seed)
