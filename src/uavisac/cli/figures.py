"""``uavisac figure NAME --out DIR`` and ``uavisac reproduce --out DIR``."""

from __future__ import annotations

import importlib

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


@app.command("figure")
def figure(
    name: str = typer.Argument(..., help=f"Figure to make: {', '.join(sorted(FIGURES))}."),
    out: str = typer.Option("results", "--out", help="Output directory."),
) -> None:
    """Make one figure of the paper (figNAME.png, .pdf and the plotted data as .csv)."""
    from uavisac.io import check_out_dir

    fn = _figure_function(name)
    for p in fn(check_out_dir(out)):
        typer.echo(str(p))


@app.command("reproduce")
def reproduce(
    out: str = typer.Option("results", "--out", help="Output directory."),
) -> None:
    """Make every figure that this version reproduces, with its data, into OUT/figNAME/."""
    from uavisac.io import check_out_dir

    out = check_out_dir(out)
    for name in sorted(FIGURES):
        try:
            fn = _figure_function(name)
        except InputError:
            typer.echo(f"figure {name}: not available in this version, skipped", err=True)
            continue
        typer.echo(f"figure {name} ...", err=True)
        for p in fn(out / f"fig{name}"):
            typer.echo(str(p))
