"""Entry point of the ``uavisac`` command.

Every command module registers itself on :data:`app`. :func:`main` runs the app so that bad
input (a :class:`~uavisac.params.ParameterError`, a usage error, a missing file) ends with exit
status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import sys

import typer
from typer import Abort, Exit

try:  # typer >= 0.20 vendors click
    from typer._click.exceptions import ClickException, NoArgsIsHelpError
except ImportError:  # pragma: no cover - older typer on real click
    from click.exceptions import (
        ClickException,
        NoArgsIsHelpError,  # type: ignore[no-redef]
    )

from uavisac.params import ParameterError

app = typer.Typer(
    name="uavisac",
    help="UAV-enabled ISAC target tracking: bounds, optimal state, closed loop, Monte Carlo.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        from uavisac import __version__

        print(f"uavisac {__version__}")
        raise Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """UAV-enabled ISAC target tracking: bounds, optimal state, closed loop, Monte Carlo."""


class InputError(Exception):
    """Bad user input found by a command (exit status 2, one line)."""


def fail(message: str) -> None:
    """Print one error line and exit with status 2."""
    print(f"uavisac: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def _register() -> None:
    # Import the command modules for their side effect of registering commands.
    import importlib

    for name in ("core", "figures", "simulate", "montecarlo", "sweep", "steady_state"):
        try:
            importlib.import_module(f"uavisac.cli.{name}")
        except ModuleNotFoundError as exc:  # a command module not written yet
            if exc.name != f"uavisac.cli.{name}":
                raise


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; bad input exits 2 with one line on stderr."""
    _register()
    try:
        app(args=argv, standalone_mode=False)
    except Exit as exc:
        raise SystemExit(exc.exit_code) from None
    except NoArgsIsHelpError as exc:
        print(exc.format_message() if hasattr(exc, "format_message") else exc)
        raise SystemExit(0) from None
    except Abort:
        fail("aborted")
    except ClickException as exc:
        fail(exc.format_message().replace("\n", " "))
    except (ParameterError, InputError, FileNotFoundError) as exc:
        fail(str(exc).replace("\n", " "))


if __name__ == "__main__":  # pragma: no cover - use `python -m uavisac`
    from uavisac.cli.main import main as _main

    _main()
