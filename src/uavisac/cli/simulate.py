"""``uavisac simulate``: one closed-loop trial with its trace and summary."""

from __future__ import annotations

from pathlib import Path

import typer

from uavisac.cli.common import resolve_run_inputs
from uavisac.cli.main import app


@app.command("simulate")
def simulate_command(
    out: Path = typer.Option(..., "--out", help="Output directory (trace.csv, trace.nc, "
                             "summary.json)."),
    config: Path | None = typer.Option(None, "--config", help="Scenario TOML file."),
    policy: str | None = typer.Option(
        None, "--policy", help="proposed, paper-sca, fixed-angle or right-above."),
    alpha: float | None = typer.Option(None, "--alpha", help="Weight α in [0, 1]."),
    slots: int | None = typer.Option(None, "--slots", help="Number of slots N."),
    seed: int | None = typer.Option(None, "--seed", help="Run seed (>= 0)."),
    param: list[str] | None = typer.Option(
        None, "--param", help="NAME=VALUE, repeatable (see `uavisac params`)."),
    geometry: str | None = typer.Option(
        None, "--geometry", help="line (default) or plane (overrides the scenario file)."),
) -> None:
    """Simulate one trial of the closed loop: design, fly, measure, EKF (Sec. II-A, III-A)."""
    from uavisac.simulation.simulator import simulate, write_outputs

    inputs = resolve_run_inputs(config, param, policy, alpha, slots, seed, geometry)
    result = simulate(inputs.params, inputs.scenario, inputs.policy, inputs.alpha, inputs.seed)
    for p in write_outputs(result, out):
        typer.echo(str(p))
    m = result.summary()["metrics"]
    if m["outrun_slots"] > 0:
        typer.echo(
            f"uavisac: warning: the object is faster than the UAV (max_speed_mps="
            f"{result.params.max_speed_mps:g}) in {m['outrun_slots']} slots; set the "
            "scenario's object_speed_tau_s for a bounded speed", err=True)
    typer.echo(
        f"rmse_pos_m={m['rmse_pos_m']:.4g} rmse_vel_mps={m['rmse_vel_mps']:.4g} "
        f"mean_pcrb_weighted_actual={m['mean_pcrb_weighted_actual']:.4g} "
        f"qos_infeasible_slots={m['qos_infeasible_slots']}"
    )
