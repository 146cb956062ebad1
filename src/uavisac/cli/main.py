"""Entry point of the ``uavisac`` command.

Every command module registers itself on :data:`app`. :func:`main` runs the app and is the
one top-level guard of the command line; no input ends in a traceback:

* exit 0: success;
* exit 2: bad input (a :class:`~uavisac.params.ParameterError`, an :class:`InputError`, a
  usage error, a missing file, an output that cannot or must not be written — an
  :class:`~uavisac.io.OutputError`: a bad ``--out`` name, a read-only place, a full disk, a
  directory in use by another run): one line ``uavisac: error: ...`` on stderr;
* exit 130: interrupted (SIGINT, Ctrl-C): ``uavisac: interrupted; run the same command again
  to resume`` for the commands that resume (``montecarlo``, ``sweep``), else
  ``uavisac: interrupted``;
* exit 1: any runtime failure (:class:`RunFailure`, another file system error, a memory
  error, a failed grid point, or an unexpected exception): one line on stderr;
* no Python warning of a library on stderr (unless asked for with ``-W``/``PYTHONWARNINGS``).
"""

from __future__ import annotations

import contextlib
import signal
import sys

import typer
from typer import Abort, Exit
from typer.core import TyperGroup

try:  # typer >= 0.20 vendors click
    from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError
except ImportError:  # pragma: no cover - older typer on real click
    from click.exceptions import (  # type: ignore[no-redef]
        ClickException,
        NoArgsIsHelpError,
        UsageError,
    )

from uavisac.params import ParameterError

#: The order of ``uavisac --help``: from the parameters through single designs and runs to
#: sweeps and figures (a command not listed follows, in registration order).
COMMAND_ORDER = ("params", "policies", "optimal-state", "steady-state", "simulate",
                 "montecarlo", "sweep", "calibrate", "plot", "figure", "reproduce")


def check_repeated_options(command, args: list[str]) -> None:
    """Refuse an option of ``command`` given twice in ``args`` with different values.

    click keeps the last of a repeated option silently (``--alpha 0.2 --alpha 0.9`` would
    run with 0.9); options declared repeatable (``--param``, ``--sel``, ...) and flags are
    not checked here. The same value twice is accepted; numbers are compared as numbers
    (``--alpha 0.5 --alpha .5`` is one value).

    Raises
    ------
    click.UsageError
        Naming the option and both values.
    """
    options = {}
    for p in getattr(command, "params", ()):
        if (getattr(p, "param_type_name", "") == "option" and not p.multiple
                and not getattr(p, "is_flag", False) and not getattr(p, "count", False)):
            for name in [*p.opts, *p.secondary_opts]:
                options[name] = p
    seen: dict[str, tuple[str, object]] = {}
    i = 0
    while i < len(args):
        token = args[i]
        if token == "--":
            break
        name, eq, text = token.partition("=")
        p = options.get(name if eq and name.startswith("--") else token)
        if p is None:
            i += 1
            continue
        if not (eq and name.startswith("--")):
            if i + 1 >= len(args):
                break  # click reports the missing value
            name, text = token, args[i + 1]
            i += 1
        i += 1
        value = _option_value(text)
        key = p.name
        if key in seen and seen[key][1] != value:
            raise UsageError(f"option {name} is given twice with different values "
                             f"({seen[key][0]} and {text}); give it once")
        seen.setdefault(key, (text, value))


def _option_value(text: str):
    try:
        return float(text)
    except ValueError:
        return text


class _Group(TyperGroup):
    """The ``uavisac`` command group: commands listed in :data:`COMMAND_ORDER`, and a
    repeated option with different values refused (:func:`check_repeated_options`)."""

    def list_commands(self, ctx) -> list[str]:
        names = list(super().list_commands(ctx))
        first = [n for n in COMMAND_ORDER if n in names]
        return first + [n for n in names if n not in first]

    def resolve_command(self, ctx, args):
        cmd_name, cmd, rest = super().resolve_command(ctx, args)
        if cmd is not None:
            check_repeated_options(cmd, list(rest))
        return cmd_name, cmd, rest


app = typer.Typer(
    cls=_Group,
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


class RunFailure(Exception):
    """A run failed for a reason other than bad input (exit status 1, one line)."""


class Interrupted(BaseException):  # noqa: N818 - not an error, like KeyboardInterrupt
    """SIGINT arrived (raised by the handler :func:`main` installs; exit status 130)."""


#: Exit statuses.
EXIT_INPUT = 2
EXIT_FAILURE = 1
EXIT_INTERRUPTED = 130

_state = {"resumable": False}


def resumable() -> None:
    """Declare that the running command resumes when run again (said on SIGINT)."""
    _state["resumable"] = True


def fail(message: str, status: int = EXIT_INPUT) -> None:
    """Print one error line and exit with ``status`` (2: bad input)."""
    print(f"uavisac: error: {_one_line(message)}", file=sys.stderr)
    raise SystemExit(status)


def _one_line(message) -> str:
    return " ".join(str(message).split()) or "(no message)"


def _register() -> None:
    # Import the command modules for their side effect of registering commands.
    import importlib

    for name in ("core", "figures", "simulate", "montecarlo", "sweep", "steady_state",
                 "policies", "calibrate"):
        try:
            importlib.import_module(f"uavisac.cli.{name}")
        except ModuleNotFoundError as exc:  # a command module not written yet
            if exc.name != f"uavisac.cli.{name}":
                raise


@contextlib.contextmanager
def _library_warnings_quiet():
    """Within a command, no Python warning reaches stderr unless the user asks for them
    (``python -W ...``, ``PYTHONWARNINGS``).

    Library warnings (a NumPy RuntimeWarning on an overflow, a Zarr or xarray warning) would
    come before, or instead of, the command's own one-line message; the commands check what
    matters themselves (non-finite inputs and results, damaged stores) and say it once.
    """
    import warnings

    with warnings.catch_warnings():
        if not sys.warnoptions:
            warnings.simplefilter("ignore")
        yield


def _on_sigint(signum, frame):
    raise Interrupted()


def main(argv: list[str] | None = None) -> None:
    """Run the CLI: exit 0, 2 (bad input), 130 (SIGINT) or 1 (failure), one line on stderr."""
    _state["resumable"] = False
    old = None
    try:
        old = signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # pragma: no cover - not the main thread (e.g. an embedding test)
        old = None
    try:
        with _library_warnings_quiet():
            _register()
            status = _run(argv)
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
        from uavisac.io import unlock

        unlock()  # the output directories' locks (the OS releases them on any exit, too)
    if status:
        raise SystemExit(status)


def _run(argv) -> int:
    try:
        rc = app(args=argv, standalone_mode=False)
    except Exit as exc:
        return int(exc.exit_code or 0)
    except SystemExit as exc:
        if isinstance(exc.code, int) or exc.code is None:
            return int(exc.code or 0)
        print(f"uavisac: error: {_one_line(exc.code)}", file=sys.stderr)
        return EXIT_FAILURE
    except NoArgsIsHelpError as exc:
        print(exc.format_message() if hasattr(exc, "format_message") else exc)
        return 0
    except (Interrupted, KeyboardInterrupt, Abort):
        tail = "; run the same command again to resume" if _state["resumable"] else ""
        print(f"uavisac: interrupted{tail}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ClickException as exc:
        return _error(exc.format_message(), EXIT_INPUT)
    except (ParameterError, InputError, FileNotFoundError, IsADirectoryError,
            NotADirectoryError, UnicodeDecodeError) as exc:
        return _error(_describe_input_error(exc), EXIT_INPUT)
    except RunFailure as exc:
        return _error(str(exc), EXIT_FAILURE)
    except MemoryError as exc:
        return _error(f"out of memory{': ' + str(exc) if str(exc) else ''}", EXIT_FAILURE)
    except OSError as exc:
        return _error(_describe_os_error(exc), EXIT_FAILURE)
    except Exception as exc:  # noqa: BLE001 - the top-level guard: one line, never a traceback
        return _error(f"internal error: {type(exc).__name__}: {exc} (please report this "
                      "with the command line)", EXIT_FAILURE)
    if isinstance(rc, int) and not isinstance(rc, bool) and rc:
        return rc
    return 0


def _error(message: str, status: int) -> int:
    print(f"uavisac: error: {_one_line(message)}", file=sys.stderr)
    return status


def _describe_input_error(exc: BaseException) -> str:
    if isinstance(exc, UnicodeDecodeError):
        return f"a file is not UTF-8 text ({exc.reason} at byte {exc.start})"
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.strerror or type(exc).__name__}: {str(exc.filename)!r}"
    return str(exc)


def _describe_os_error(exc: OSError) -> str:
    where = f" ({str(exc.filename)!r})" if exc.filename is not None else ""
    return f"{exc.strerror or exc}{where}"


if __name__ == "__main__":  # pragma: no cover - use `python -m uavisac`
    from uavisac.cli.main import main as _main

    _main()
