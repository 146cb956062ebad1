"""``uavisac figure NAME --out DIR`` and ``uavisac reproduce --out DIR``."""

from __future__ import annotations

import importlib
from pathlib import Path

import typer

from uavisac.cli.main import InputError, app
from uavisac.experiments import FIGURES


def _figure_function(name: str):
    if name not in FIGURES:
        raise InputError(f"unknown figure {name!r}; allowed: {', '.join(sorted(FIGURES))}")
    module, _, func = FIGURES[name].partition(":")
    try:
        return getattr(importlib.import_module(module), func)
    except ModuleNotFoundError:
        raise InputError(f"figure {name!r} is not available in this version") from None


OVERWRITE_OPTION = typer.Option(False, "--overwrite", help="Replace existing files of "
                                 "the same names that no earlier `uavisac figure` wrote.")


def _make(fn, out_dir):
    """Run a figure function into ``out_dir`` under the output guard; the files written."""
    from uavisac import io as output

    out_dir = output.check_out_dir(out_dir)
    output.claim_figure_dir(out_dir)
    paths = []
    try:
        paths = list(fn(out_dir))
    finally:
        output.record_figure_files(out_dir, [p for p in paths if Path(p).is_file()])
    return paths


@app.command("figure")
def figure(
    name: str = typer.Argument(..., help=f"Figure to make: {', '.join(sorted(FIGURES))}."),
    out: str = typer.Option("results", "--out", help="Output directory."),
    overwrite: bool = OVERWRITE_OPTION,
) -> None:
    """Make one figure of the paper (figNAME.png, .pdf and the plotted data as .csv).

    Files an earlier `uavisac figure` wrote into OUT are replaced; any other existing file
    of the same name is refused unless --overwrite.
    """
    from uavisac import io as output

    fn = _figure_function(name)
    out_dir = output.check_out_dir(out)
    with output.guarded_writes(overwrite):
        for p in _make(fn, out_dir):
            typer.echo(str(p))


@app.command("reproduce")
def reproduce(
    out: str = typer.Option("results", "--out", help="Output directory."),
    overwrite: bool = OVERWRITE_OPTION,
) -> None:
    """Make every figure that this version reproduces, with its data, into OUT/figNAME/."""
    from uavisac import io as output

    out_dir = output.check_out_dir(out)
    with output.guarded_writes(overwrite):
        output.lock_out_dir(out_dir)
        for name in sorted(FIGURES):
            try:
                fn = _figure_function(name)
            except InputError:
                typer.echo(f"figure {name}: not available in this version, skipped", err=True)
                continue
            sub = out_dir / f"fig{name}"
            typer.echo(f"figure {name} ...", err=True)
            for p in _make(fn, sub):
                typer.echo(str(p))
