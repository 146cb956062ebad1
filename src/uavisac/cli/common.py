"""Options and input resolution shared by the run commands (simulate, montecarlo, sweep).

Precedence (one rule, :func:`uavisac.params.merge_sources`): command-line flags
(``--alpha``, ``--altitude``, ``--slots``, ``--seed``, ``--policy``), ``--param NAME=VALUE``
and ``--scenario-param NAME=VALUE`` override the scenario file (``--config``), which
overrides the defaults. Within one level a name given twice with different values
(``--alpha 0.2 --param alpha=0.9``, two ``--param`` items, a scenario file's top level and
its ``[params]``) is refused naming both places; the same value twice is accepted. A
repeated option (``--alpha 0.2 --alpha 0.9``) is refused by the command group
(:func:`uavisac.cli.main.check_repeated_options`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from uavisac.design.registry import PLANE_POLICIES, POLICIES
from uavisac.params import (
    ParameterError,
    SystemParams,
    check_geometry_params,
    merge_sources,
    param_sources,
)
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

    A flag that is None is not given. A name set twice with different values is refused
    (:func:`uavisac.params.merge_sources`, naming both places).
    """
    return merge_sources(command_line_sources(param, **flags))


def command_line_sources(param: list[str] | None, **flags) -> list:
    """The command line's parameter sources (``--param`` items, then the flags)."""
    sources = param_sources(param or [])
    for name, value in flags.items():
        if value is not None:
            sources.append((FLAG_NAMES.get(name, f"--{name}"), {name: value}))
    return sources


#: The option of each parameter flag.
FLAG_NAMES = {"alpha": "--alpha", "altitude_m": "--altitude"}

#: Help of ``--scenario-param``.
SCENARIO_PARAM_HELP = ("NAME=VALUE: a scenario key, e.g. object_speed_tau_s=5 (repeatable; "
                       "see `uavisac params`, table 'scenario keys').")


def resolve_run_inputs(
    config: Path | None,
    param: list[str] | None,
    policy: str | None,
    alpha: float | None,
    slots: int | None,
    seed: int | None,
    geometry: str | None = None,
    altitude: float | None = None,
    scenario_param: list[str] | None = None,
    objects: int | None = None,
) -> RunInputs:
    """Combine defaults < scenario file < flags into validated run inputs.

    Raises
    ------
    ParameterError
        For any invalid or unknown name or value (the message names it), ``objects`` (the
        ``--objects N`` flag: N objects in the default layout of
        ``simulation.objects_loop.default_layout``) outside 1..16 or with another geometry,
        a name given twice
        with different values in one level, and a plane-only parameter other than its
        default in the line geometry.
    FileNotFoundError
        For a missing scenario file.
    """
    from uavisac.design.registry import check_policy
    from uavisac.simulation.scenario import scenario_param_sources

    cli = command_line_sources(param, alpha=alpha, altitude_m=altitude)
    scenario = Scenario()
    file_level: list = []
    run: dict = {}
    if config is not None:
        sf = load_scenario_file(config)
        scenario, run = sf.scenario, sf.run
        where = f"scenario file {str(config)!r}"
        file_level = [(f"the top level of {where}",
                       {"alpha": run["alpha"]} if "alpha" in run else {}),
                      (f"[params] of {where}", sf.params)]
    params = SystemParams.from_mapping(merge_sources(file_level, cli))
    changes = merge_sources(scenario_param_sources(scenario_param), what="scenario key")
    if geometry is not None and geometry != scenario.geometry:
        changes["geometry"] = geometry
    if slots is not None:
        changes["slots"] = slots
    if objects is not None:  # issue 18: N objects in the default layout
        from uavisac.simulation.objects_loop import default_layout

        changes["objects"] = default_layout(objects)
        if geometry is None:
            changes["geometry"] = "objects"
    if changes:
        scenario = scenario.replace(**changes)
    check_geometry_params(params, scenario.geometry)
    if policy is not None:
        policy = check_policy(policy, scenario.geometry)
    else:  # a policy file named in a scenario file is relative to that file
        policy = check_policy(run.get("policy", "proposed"), scenario.geometry,
                              None if config is None else Path(config).resolve().parent)
    seed = check_seed(seed if seed is not None else run.get("seed", 0))
    return RunInputs(params, scenario, policy, params.alpha, seed)
