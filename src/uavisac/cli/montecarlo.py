"""``uavisac montecarlo``: many closed-loop trials with per-slot statistics."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import typer

from uavisac.cli.common import resolve_run_inputs
from uavisac.cli.main import app
from uavisac.cli.progress import ProgressBar
from uavisac.params import ParameterError


class _Progress:
    """Trial-steps done of total, rate and ETA (the engine's progress callback)."""

    def __init__(self, total: int):
        self._bar = ProgressBar("trial-steps", total)
        self._t0 = time.perf_counter()

    def __enter__(self):
        self._bar.__enter__()
        return self

    def __exit__(self, *exc):
        self._bar.__exit__(*exc)

    def __call__(self, done: int, total: int) -> None:
        dt = time.perf_counter() - self._t0
        self._bar.update(done, f"{done / dt:.3g} steps/s" if dt > 0 else "")


#: Checkpoint of the running sums inside the output directory.
CHECKPOINT = ".montecarlo-checkpoint.npz"


@app.command("montecarlo")
def montecarlo_command(
    out: Path = typer.Option(..., "--out", help="Output directory (stats.csv, stats.nc, "
                             "summary.json; traces.nc with --trace-trial)."),
    config: Path | None = typer.Option(None, "--config", help="Scenario TOML file."),
    policy: str | None = typer.Option(
        None, "--policy", help="proposed, paper-sca, fixed-angle or right-above."),
    alpha: float | None = typer.Option(None, "--alpha", help="Weight α in [0, 1]."),
    trials: int = typer.Option(1000, "--trials", help="Number of trials (>= 1)."),
    slots: int | None = typer.Option(None, "--slots", help="Number of slots N."),
    seed: int | None = typer.Option(None, "--seed", help="Run seed (>= 0)."),
    param: list[str] | None = typer.Option(
        None, "--param", help="NAME=VALUE, repeatable (see `uavisac params`)."),
    geometry: str | None = typer.Option(
        None, "--geometry", help="line (default) or plane (overrides the scenario file)."),
    trace_trial: list[int] | None = typer.Option(
        None, "--trace-trial", help="Keep the full trace of this trial (repeatable)."),
    threads: int | None = typer.Option(None, "--threads", help="numba threads (default: "
                                       "all cores)."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Discard a checkpoint of a "
                                   "different run in OUT instead of refusing."),
) -> None:
    """Monte Carlo over many trials of the closed loop: RMSE, PCRBs, NEES, QoS per slot.

    The running sums are checkpointed in OUT after every chunk: an interrupted run resumes
    where it stopped when the same command is run again, with bit-identical results.
    """
    t_start = time.perf_counter()
    if isinstance(trials, bool) or trials < 1:
        raise ParameterError(f"trials={trials!r} is not allowed; allowed: an integer >= 1")
    inputs = resolve_run_inputs(config, param, policy, alpha, slots, seed, geometry)

    from uavisac.engine.montecarlo import run_montecarlo, write_outputs

    total = trials * inputs.scenario.slots
    show = not quiet and sys.stderr.isatty()
    out.mkdir(parents=True, exist_ok=True)
    ckpt = out / CHECKPOINT
    if overwrite and ckpt.exists():
        ckpt.unlink()
    kwargs = dict(params=inputs.params, scenario=inputs.scenario, policy=inputs.policy,
                  alpha=inputs.alpha, trials=trials, seed=inputs.seed,
                  trace_trials=tuple(trace_trial or ()), threads=threads, checkpoint=ckpt)
    if show:
        with _Progress(total) as bar:
            result = run_montecarlo(progress=bar, **kwargs)
    else:
        result = run_montecarlo(**kwargs)
    result = _with_process_wall(result, time.perf_counter() - t_start)
    for p in write_outputs(result, out):
        typer.echo(str(p))
    ckpt.unlink(missing_ok=True)  # the results are written: the checkpoint is spent
    m = result.summary()["metrics"]
    if m["max_outrun_rate"] > 0:
        typer.echo(
            f"uavisac: warning: the object is faster than the UAV (max_speed_mps="
            f"{result.params.max_speed_mps:g}) in up to {100 * m['max_outrun_rate']:.3g} % of "
            "the trials at some slot: the CV random walk's speed grows as sqrt(q~ t); set the "
            "scenario's object_speed_tau_s for a bounded speed", err=True)
    typer.echo(
        f"trials={result.trials} slots={result.slots} "
        f"trial_steps_per_s={result.trial_steps_per_s:.4g} "
        f"rmse_pos_m={m['rmse_pos_m']:.4g} rmse_vel_mps={m['rmse_vel_mps']:.4g} "
        f"nees_mean={m['nees_mean']:.4g} qos_violation_rate={m['qos_violation_rate']:.4g}"
    )


def _with_process_wall(result, wall_s: float):
    """The result with ``wall_s`` = the command's time so far (inputs, engine, statistics)."""
    import dataclasses

    return dataclasses.replace(result, wall_s=wall_s)
