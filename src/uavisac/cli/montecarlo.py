"""``uavisac montecarlo``: many closed-loop trials with per-slot statistics."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import typer

from uavisac.cli.common import POLICY_HELP, resolve_run_inputs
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
#: Files a montecarlo run writes into its output directory.
RESULT_FILES = ("stats.csv", "stats.nc", "summary.json", "traces.nc", CHECKPOINT)


@app.command("montecarlo")
def montecarlo_command(
    out: str = typer.Option(..., "--out", help="Output directory (stats.csv, stats.nc, "
                            "summary.json; traces.nc with --trace-trial)."),
    config: Path | None = typer.Option(None, "--config", help="Scenario TOML file."),
    policy: str | None = typer.Option(
        None, "--policy", help=POLICY_HELP),
    alpha: float | None = typer.Option(None, "--alpha", help="Weight α in [0, 1] "
                                       "(= --param alpha=...)."),
    altitude: float | None = typer.Option(None, "--altitude", help="UAV altitude H, m "
                                          "(= --param altitude_m=...)."),
    trials: int = typer.Option(1000, "--trials", help="Number of trials (>= 1)."),
    slots: int | None = typer.Option(None, "--slots", help="Number of slots N."),
    seed: int | None = typer.Option(None, "--seed", help="Run seed in [0, 2**64 - 1]."),
    param: list[str] | None = typer.Option(
        None, "--param", help="NAME=VALUE, repeatable (see `uavisac params`)."),
    geometry: str | None = typer.Option(
        None, "--geometry", help="line (default) or plane (overrides the scenario file)."),
    trace_trial: list[int] | None = typer.Option(
        None, "--trace-trial", help="Keep the full trace of this trial (repeatable)."),
    threads: int | None = typer.Option(None, "--threads", help="numba threads (default: "
                                       "all cores)."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar or notes."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the results or the "
                                   "checkpoint of another run in OUT instead of refusing."),
) -> None:
    """Monte Carlo over many trials of the closed loop: RMSE, PCRBs, NEES, QoS per slot.

    The running sums are checkpointed in OUT after every chunk: an interrupted run resumes
    where it stopped when the same command is run again, with bit-identical results.
    """
    from uavisac import checks
    from uavisac import io as output
    from uavisac.cli.main import RunFailure, resumable

    t_start = time.perf_counter()
    if isinstance(trials, bool) or trials < 1:
        raise ParameterError(f"trials={trials!r} is not allowed; allowed: an integer >= 1")
    inputs = resolve_run_inputs(config, param, policy, alpha, slots, seed, geometry=geometry,
                                altitude=altitude)
    traced = sorted(set(trace_trial or ()))
    if traced and (traced[0] < 0 or traced[-1] >= trials):
        raise ParameterError(f"--trace-trial {traced[-1] if traced[-1] >= trials else traced[0]}"
                             f" out of range; allowed: 0..{trials - 1}")
    n_slots = inputs.scenario.slots
    checks.check_memory(checks.montecarlo_memory_bytes(n_slots, len(traced),
                                                       inputs.scenario.geometry),
                        f"montecarlo with slots={n_slots} and {len(traced)} traced trials")

    from uavisac.engine.montecarlo import (
        checkpoint_next_trial,
        run_montecarlo,
        write_outputs,
    )

    n_threads = _check_threads(threads)
    total = trials * n_slots
    note = checks.duration_note(total, checks.ENGINE_STEPS_PER_S_PER_CORE * n_threads,
                                "this run")
    out_dir = output.check_out_dir(out)
    ident = output.run_identity("montecarlo", {
        "params": inputs.params.to_dict(), "scenario": dataclasses.asdict(inputs.scenario),
        "policy": inputs.policy, "alpha": inputs.alpha, "seed": inputs.seed,
        "trials": trials, "trace_trials": traced})
    ckpt = out_dir / CHECKPOINT
    with output.guarded_writes(overwrite):
        state = output.claim_out_dir(out_dir, "montecarlo", ident, overwrite, RESULT_FILES)
        if overwrite and ckpt.exists():
            ckpt.unlink()
        resumable()
        start = checkpoint_next_trial(ckpt)  # the engine checks that it is this run's
        # Every input is checked: the notes come only now, right before the work starts.
        if state == "same" and start:
            _note(f"resuming at trial {start} of {trials}")
        if note and not quiet:
            _note(note)
        if not quiet and checks.engine_is_compiled(inputs.scenario.geometry) is False:
            _note("compiling the Monte Carlo engine for this geometry (once after "
                  "installation or an update, 15-60 s)")
        show = not quiet and sys.stderr.isatty()
        kwargs = dict(params=inputs.params, scenario=inputs.scenario, policy=inputs.policy,
                      alpha=inputs.alpha, trials=trials, seed=inputs.seed,
                      trace_trials=tuple(traced), threads=threads, checkpoint=ckpt)
        if show:
            with _Progress(total) as bar:
                result = run_montecarlo(progress=bar, **kwargs)
        else:
            result = run_montecarlo(**kwargs)
        result = _with_process_wall(result, time.perf_counter() - t_start)
        health = checks.assess_montecarlo_stats(result.stats, result.trials, result.nees_dof,
                                                result.params.max_speed_mps,
                                                scenario=result.scenario)
        paths = write_outputs(result, out_dir)
        output.update_json(out_dir / "summary.json", {
            "warnings": health.warnings, "nonfinite": health.nonfinite,
            "status": "ok" if health.ok else "failed: statistics not finite"})
        ckpt.unlink(missing_ok=True)  # the results are written: the checkpoint is spent
        for w in health.warnings:
            _note(f"warning: {w}")
        if not health.ok:
            output.finish_out_dir(out_dir, "failed")
            raise RunFailure(f"the statistics are not finite ({health.nonfinite[0]}); the "
                             f"parameters make the model non-finite; results in "
                             f"{output.shown(out_dir)} are marked failed")
        output.finish_out_dir(out_dir)
    for p in paths:
        typer.echo(str(p))
    m = result.summary()["metrics"]
    typer.echo(
        f"trials={result.trials} slots={result.slots} "
        f"trial_steps_per_s={result.trial_steps_per_s:.4g} "
        f"rmse_pos_m={m['rmse_pos_m']:.4g} rmse_vel_mps={m['rmse_vel_mps']:.4g} "
        f"nees_mean={m['nees_mean']:.4g} qos_violation_rate={m['qos_violation_rate']:.4g}"
    )


def _note(text: str) -> None:
    print(f"uavisac: {text}", file=sys.stderr, flush=True)


def _cores() -> int:
    import numba

    return numba.get_num_threads()


def _check_threads(threads: int | None) -> int:
    """``--threads`` (default: all cores) as an int in 1..the cores numba can use."""
    import numba

    if threads is None:
        return _cores()
    most = numba.config.NUMBA_NUM_THREADS
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= most:
        raise ParameterError(f"threads={threads!r} out of range; allowed: 1..{most} (the "
                             "cores available)")
    return threads


def _with_process_wall(result, wall_s: float):
    """The result with ``wall_s`` = the command's time so far (inputs, engine, statistics)."""
    return dataclasses.replace(result, wall_s=wall_s)
