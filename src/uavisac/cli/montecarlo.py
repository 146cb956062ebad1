"""``uavisac montecarlo``: many closed-loop trials with per-slot statistics."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import typer

from uavisac.cli.common import POLICY_HELP, SCENARIO_PARAM_HELP, resolve_run_inputs
from uavisac.cli.main import app
from uavisac.cli.progress import PlainProgress, ProgressBar
from uavisac.params import ParameterError


class _Progress:
    """Trial-steps done of total, rate and ETA (the engine's progress callback): a bar on a
    terminal, else plain lines at most every ~10 s (``cli.progress.PlainProgress``)."""

    def __init__(self, total: int, plain: bool = False):
        self._bar = PlainProgress("trial-steps", total) if plain else ProgressBar(
            "trial-steps", total)
        self._base: tuple[int, float] | None = None

    def __enter__(self):
        self._bar.__enter__()
        return self

    def __exit__(self, *exc):
        self._bar.__exit__(*exc)

    def __call__(self, done: int, total: int) -> None:
        # the rate from the first report on (not counting compiling or resumed trials)
        now = time.perf_counter()
        if self._base is None:
            self._base = (done, now)
        done0, t0 = self._base
        rate = f"{(done - done0) / (now - t0):.3g} steps/s" if now > t0 and done > done0 else ""
        self._bar.update(done, rate)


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
    scenario_param: list[str] | None = typer.Option(
        None, "--scenario-param", help=SCENARIO_PARAM_HELP),
    geometry: str | None = typer.Option(
        None, "--geometry", help="line (default), plane or objects (overrides the scenario "
        "file)."),
    objects: int | None = typer.Option(
        None, "--objects", help="N objects (1..16) in the default layout (docs/objects.md); "
        "sets --geometry objects; stats.csv gets an object column."),
    trace_trial: list[int] | None = typer.Option(
        None, "--trace-trial", help="Keep the full trace of this trial (repeatable)."),
    threads: int | None = typer.Option(None, "--threads", help="numba threads (default: "
                                       "all cores)."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar or notes."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the results or the "
                                   "checkpoint of another run in OUT instead of refusing."),
) -> None:
    """Monte Carlo over many trials of the closed loop: RMSE, PCRBs, NEES, QoS per slot.

    The running sums are checkpointed in OUT about every 5 s (chunks sized by elapsed
    time): an interrupted run resumes where it stopped when the same command is run again,
    with bit-identical results; the same command on a complete OUT says so and recomputes
    nothing. Off a terminal, progress is one plain line at most every 10 s.
    """
    from uavisac import checks
    from uavisac import io as output
    from uavisac.cli.main import RunFailure, resumable

    t_start = time.perf_counter()
    if isinstance(trials, bool) or trials < 1:
        raise ParameterError(f"trials={trials!r} is not allowed; allowed: an integer >= 1")
    inputs = resolve_run_inputs(config, param, policy, alpha, slots, seed, geometry=geometry,
                                altitude=altitude, scenario_param=scenario_param,
                                objects=objects)
    traced = sorted(set(trace_trial or ()))
    if traced and (traced[0] < 0 or traced[-1] >= trials):
        raise ParameterError(f"--trace-trial {traced[-1] if traced[-1] >= trials else traced[0]}"
                             f" out of range; allowed: 0..{trials - 1}")
    n_slots = inputs.scenario.slots
    checks.check_run_size(trials, n_slots, "this run")  # absurd sizes, int64 overflow
    checks.check_memory(checks.montecarlo_memory_bytes(n_slots, len(traced),
                                                       inputs.scenario.geometry),
                        f"montecarlo with slots={n_slots} and {len(traced)} traced trials")

    from uavisac.engine.montecarlo import (
        _run_identity,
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
    from uavisac.design.registry import get_policy

    # the policy's spec: a user policy's source is part of the identity (an edit recomputes)
    run_id = _run_identity(inputs.params, inputs.scenario,
                           get_policy(inputs.policy, inputs.scenario.geometry), inputs.alpha,
                           trials, inputs.seed, traced)
    if not overwrite:
        done = _finished_results(out_dir, ident, run_id, bool(traced))
        if done is not None:
            if not quiet:
                _note(f"--out {str(out_dir)!r} already holds the complete results of this "
                      "run (same inputs and engine); nothing recomputed (--overwrite "
                      "recomputes)")
            for p in done:
                typer.echo(str(p))
            return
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
        if (not quiet and checks.engine_is_compiled(inputs.scenario.geometry, inputs.policy)
                is False):
            _note("compiling the Monte Carlo engine for this geometry and policy (once after "
                  "installation or an update; measured ~20 s line, ~70 s plane, "
                  "0.5-2.5 min objects: docs/benchmarks.md)")
        kwargs = dict(params=inputs.params, scenario=inputs.scenario, policy=inputs.policy,
                      alpha=inputs.alpha, trials=trials, seed=inputs.seed,
                      trace_trials=tuple(traced), threads=threads, checkpoint=ckpt)
        if not quiet:
            with _Progress(total, plain=not sys.stderr.isatty()) as bar:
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
            "status": "ok" if health.ok else "failed: statistics not finite",
            "run_id": run_id})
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


def _finished_results(out_dir: Path, ident: str, run_id: str, traced: bool
                      ) -> list[Path] | None:
    """The result files of ``out_dir`` if it holds this very run, complete; else None.

    Complete: the manifest names this command and inputs (``ident``) in state "complete",
    every result file is there, and ``summary.json`` records this ``run_id`` (the engine's
    identity: inputs, a given path's samples and the kernel sources, so a changed
    trajectory file or engine is recomputed).
    """
    import json

    from uavisac.io import read_manifest

    man = read_manifest(out_dir)
    if not man or (man.get("command"), man.get("identity"), man.get("state")) != (
            "montecarlo", ident, "complete"):
        return None
    names = ["stats.csv", "stats.nc", *(["traces.nc"] if traced else []), "summary.json"]
    paths = [out_dir / n for n in names]
    if not all(p.is_file() for p in paths):
        return None
    try:
        summary = json.loads((out_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or summary.get("run_id") != run_id or summary.get(
            "status") != "ok":
        return None
    return paths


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
