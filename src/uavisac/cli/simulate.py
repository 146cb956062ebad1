"""``uavisac simulate``: one closed-loop trial with its trace and summary."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import typer

from uavisac.cli.common import POLICY_HELP, SCENARIO_PARAM_HELP, resolve_run_inputs
from uavisac.cli.main import app

#: Files a simulate run writes into its output directory.
RESULT_FILES = ("trace.csv", "trace.nc", "summary.json")


@app.command("simulate")
def simulate_command(
    out: str = typer.Option(..., "--out", help="Output directory (trace.csv, trace.nc, "
                            "summary.json)."),
    config: Path | None = typer.Option(None, "--config", help="Scenario TOML file."),
    policy: str | None = typer.Option(
        None, "--policy", help=POLICY_HELP),
    alpha: float | None = typer.Option(None, "--alpha", help="Weight α in [0, 1] "
                                       "(= --param alpha=...)."),
    altitude: float | None = typer.Option(None, "--altitude", help="UAV altitude H, m "
                                          "(= --param altitude_m=...)."),
    slots: int | None = typer.Option(None, "--slots", help="Number of slots N."),
    seed: int | None = typer.Option(None, "--seed", help="Run seed in [0, 2**64 - 1]."),
    param: list[str] | None = typer.Option(
        None, "--param", help="NAME=VALUE, repeatable (see `uavisac params`)."),
    scenario_param: list[str] | None = typer.Option(
        None, "--scenario-param", help=SCENARIO_PARAM_HELP),
    geometry: str | None = typer.Option(
        None, "--geometry", help="line (default), plane or objects (overrides the scenario "
        "file)."),
    objects: int | None = typer.Option(
        None, "--objects", help="N objects (1..16) in the default layout (object 0 the "
        "plane's default, the others on a 40 m circle; docs/objects.md); sets "
        "--geometry objects."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the results of "
                                   "another run in OUT instead of refusing."),
    quiet: bool = typer.Option(False, "--quiet", help="No notes on stderr (as montecarlo "
                               "--quiet; warnings and errors are still printed)."),
) -> None:
    """Simulate one trial of the closed loop: design, fly, measure, EKF (Sec. II-A, III-A)."""
    from uavisac import checks
    from uavisac import io as output
    from uavisac.cli.main import RunFailure
    from uavisac.simulation.simulator import simulate, write_outputs

    inputs = resolve_run_inputs(config, param, policy, alpha, slots, seed, geometry=geometry,
                                altitude=altitude, scenario_param=scenario_param,
                                objects=objects)
    n_slots = inputs.scenario.slots
    checks.check_memory(checks.simulate_memory_bytes(n_slots, inputs.scenario.geometry),
                        f"simulate with slots={n_slots}")
    note = checks.duration_note(n_slots, 1.0 / checks.SIMULATE_S_PER_SLOT, "this trial",
                                resumes=False)
    if inputs.scenario.trajectory_csv is not None:
        inputs.scenario.path(inputs.params)  # a bad trajectory file fails up front
    out_dir = output.check_out_dir(out)
    ident = output.run_identity("simulate", {
        "params": inputs.params.to_dict(), "scenario": dataclasses.asdict(inputs.scenario),
        "policy": inputs.policy, "alpha": inputs.alpha, "seed": inputs.seed})
    with output.guarded_writes(overwrite):
        output.claim_out_dir(out_dir, "simulate", ident, overwrite, RESULT_FILES)
        if note and not quiet:
            print(f"uavisac: {note}", file=sys.stderr, flush=True)
        result = simulate(inputs.params, inputs.scenario, inputs.policy, inputs.alpha,
                          inputs.seed)
        health = checks.assess_simulation(result)
        paths = write_outputs(result, out_dir)
        output.update_json(out_dir / "summary.json", {
            "warnings": health.warnings, "nonfinite": health.nonfinite,
            "status": "ok" if health.ok else "failed: results not finite"})
        for w in health.warnings:
            print(f"uavisac: warning: {w}", file=sys.stderr, flush=True)
        if not health.ok:
            output.finish_out_dir(out_dir, "failed")
            raise RunFailure(f"the results are not finite ({health.nonfinite[0]}); results "
                             f"in {output.shown(out_dir)} are marked failed")
        output.finish_out_dir(out_dir)
    for p in paths:
        typer.echo(str(p))
    m = result.summary()["metrics"]
    typer.echo(
        f"rmse_pos_m={m['rmse_pos_m']:.4g} rmse_vel_mps={m['rmse_vel_mps']:.4g} "
        f"mean_pcrb_weighted_actual={m['mean_pcrb_weighted_actual']:.4g} "
        f"qos_infeasible_slots={m['qos_infeasible_slots']}"
    )
