"""``uavisac sweep SPEC --out STORE`` and ``uavisac plot STORE --x AXIS --y METRIC``."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from uavisac.cli.main import InputError, app
from uavisac.cli.progress import PlainProgress, ProgressBar


class _Progress:
    """Points done of total, trial-steps per second and ETA (the sweep's progress callback):
    a bar on a terminal, else plain lines at most every ~10 s."""

    def __init__(self, total: int, plain: bool = False):
        self._total = total
        self._plain = plain
        self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.__exit__(*exc)

    def __call__(self, done: int, total: int, steps: int, seconds: float) -> None:
        rate = f"{steps / seconds:.3g} trial-steps/s" if seconds > 0 and steps else ""
        if self._bar is None:  # created at the first report: resumed points count as done
            self._bar = (PlainProgress("points", total) if self._plain else
                         ProgressBar("points", total, completed=done)).__enter__()
        self._bar.update(done, rate)


@app.command("sweep")
def sweep_command(
    spec_file: Path = typer.Argument(..., metavar="SPEC", help="Sweep spec (TOML): trials, "
                                     "slots, seed, optional scenario, [grid] of lists."),
    out: str = typer.Option(..., "--out", help="Results store (Zarr directory); an existing "
                            "store of the same spec is resumed."),
    workers: int | None = typer.Option(None, "--workers", help="Local worker processes "
                                       "(default and at most: the number of cores)."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="Address of an existing "
                                         "Dask scheduler, e.g. tcp://host:8786."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress display or notes."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing store "
                                   "(also one made with another spec)."),
    geometry: str | None = typer.Option(
        None, "--geometry", help="line or plane (overrides the spec's geometry key)."),
) -> None:
    """Monte Carlo at every point of a parameter grid into a resumable Zarr store."""
    from uavisac.cli.main import RunFailure, resumable
    from uavisac.io import check_out_dir
    from uavisac.sweep import SweepRunError, SweepStoreError, load_spec, run_sweep
    from uavisac.sweep.runner import (
        NOTE_BYTES,
        NOTE_S,
        check_disk,
        default_workers,
        estimate_sweep,
    )

    spec = load_spec(spec_file, geometry=geometry)
    store = _store_path(out, check_out_dir)
    n_workers = workers if workers is not None else default_workers()
    estimate = estimate_sweep(spec, store, n_workers, overwrite)  # refuses absurd sizes
    check_disk(estimate, store)
    long_note = None
    if estimate.seconds >= NOTE_S or estimate.store_bytes >= NOTE_BYTES:
        long_note = estimate.note(n_workers if scheduler is None else "the cluster's")

    def note(text: str) -> None:
        if not quiet or not text.startswith("warning"):
            print(f"uavisac: {text}", file=sys.stderr, flush=True)

    resumable()
    try:
        if long_note and not quiet:
            note(long_note)
        if not quiet:
            with _Progress(spec.n_points, plain=not sys.stderr.isatty()) as bar:
                report = run_sweep(spec, store, workers=workers, scheduler=scheduler,
                                   overwrite=overwrite, progress=bar, notify=note)
        else:
            report = run_sweep(spec, store, workers=workers, scheduler=scheduler,
                               overwrite=overwrite, notify=note)
    except SweepStoreError as exc:
        raise InputError(str(exc)) from None
    except SweepRunError as exc:
        raise RunFailure(str(exc)) from None
    rate = report.trial_steps / report.compute_s if report.compute_s > 0 else 0.0
    typer.echo(f"{report.store}: {report.total} points ({report.computed} computed, "
               f"{report.already_done} already done) workers={report.workers} "
               f"trial_steps_per_s={rate:.4g} wall_s={report.wall_s:.3g}")


def _store_path(text: str, check_out_dir) -> Path:
    """The ``--out`` store path: a valid name, not an existing file, not the current
    directory or one of its parents, in a writable directory."""
    from uavisac.io import check_name, shown, what_is

    path = check_name(text, "--out", what="the store directory, e.g. --out sweep.zarr")
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {shown(path)} exists and is {what_is(path)}, not a directory "
                         "(a sweep store is a directory); choose another --out")
    here = Path.cwd().resolve()
    if path.resolve() == here or path.resolve() in here.parents:
        raise InputError(f"--out {shown(text)} is the current directory (or one of its "
                         "parents); name the store directory, e.g. --out sweep.zarr")
    check_out_dir(path.parent if str(path.parent) else ".",
                  option=f"--out {shown(text)}: its directory")
    return path


@app.command("plot")
def plot_command(
    store: Path = typer.Argument(..., help="Sweep store (from `uavisac sweep`)."),
    x: str = typer.Option(..., "--x", help="Grid axis on the x axis."),
    y: str = typer.Option(..., "--y", help="Metric: a per-slot statistic (steady state = mean "
                          "over the last half of the slots), or mean_elev_deg."),
    hue: str | None = typer.Option(None, "--hue", help="Grid axis drawn as several lines."),
    facet: str | None = typer.Option(None, "--facet", help="Grid axis drawn as panels."),
    sel: list[str] | None = typer.Option(None, "--sel", help="NAME=VALUE: fix a grid axis "
                                         "(repeatable); other axes must be singletons."),
    out: str | None = typer.Option(None, "--out", help="Figure file (.png, .pdf, .svg; "
                                   "default <y>-vs-<x>.png); the data go to the same name "
                                   ".csv."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing figure "
                                   "file and its .csv instead of refusing."),
) -> None:
    """Plot a metric's steady-state value against a grid axis of a sweep store."""
    from uavisac import io as output
    from uavisac.sweep import SweepStoreError, open_sweep
    from uavisac.sweep.views import check_figure_name, parse_sel, plot_view, select_view

    out_path = output.check_name(out if out is not None else f"{y}-vs-{x}.png", "--out",
                                 what="an output file, e.g. --out plot.png")
    check_figure_name(out_path)
    try:
        ds = open_sweep(store)
    except SweepStoreError as exc:
        raise InputError(str(exc)) from None
    view = select_view(ds, x, y, hue=hue, facet=facet, sel=parse_sel(sel))
    title = plot_title(ds)
    output.check_out_file(out_path, overwrite, companions=(".csv",))
    done = ds["done"].values
    if not done.all():
        typer.echo(f"note: {int((~done).sum())} of {done.size} grid points are not done yet "
                   "(shown as gaps)", err=True)
    with output.guarded_writes(overwrite):
        output.own([out_path, out_path.with_suffix(".csv")])
        for p in plot_view(view, x, hue, facet, out_path, title=title):
            typer.echo(str(p))


def plot_title(ds) -> str:
    """Title of a sweep plot: the Monte Carlo size and the steady-state slots."""
    import json

    from uavisac.sweep.store import ATTR_SPEC
    from uavisac.sweep.views import steady_slots

    spec = json.loads(ds.attrs[ATTR_SPEC])
    n = int(spec["slots"])
    steady = steady_slots(n)
    return (f"Monte Carlo sweep: {spec['trials']} trials × {n} slots per point, seed "
            f"{spec['seed']};\nsteady state = mean over slots {steady.start}..{steady.stop - 1}")
