"""Sphinx directives for the CLI reference, generated at build time.

``.. uavisac-cli::`` -- for the root command and every command registered on the typer
app (sub-commands of command groups too), the directive runs the real entry point,
``python -m uavisac CMD --help``, and inserts a section with that text. A new command
appears in the reference without editing the page, and an option's help cannot go stale.

``.. uavisac-output:: WORDS`` inserts the output of ``python -m uavisac WORDS`` (e.g. the
parameter table of ``uavisac params``).
"""

from __future__ import annotations

import os
import subprocess
import sys

#: Terminal width of the captured help text (columns).
HELP_WIDTH = 90


def command_paths() -> list[tuple[str, ...]]:
    """Every command of the ``uavisac`` app as a tuple of words, root first: ``()``, ..."""
    import typer

    from uavisac.cli.main import _register, app

    _register()
    root = typer.main.get_command(app)
    paths: list[tuple[str, ...]] = [()]

    def walk(group, prefix: tuple[str, ...]) -> None:
        for name in sorted(getattr(group, "commands", {})):
            sub = group.commands[name]
            if getattr(sub, "hidden", False):
                continue
            paths.append((*prefix, name))
            walk(sub, (*prefix, name))

    walk(root, ())
    return paths


def output_of(words: tuple[str, ...]) -> str:
    """The standard output of ``python -m uavisac WORDS`` (fails the build if it fails)."""
    env = dict(os.environ, COLUMNS=str(HELP_WIDTH), TERM="dumb", NO_COLOR="1")
    env.pop("FORCE_COLOR", None)
    proc = subprocess.run([sys.executable, "-m", "uavisac", *words], env=env,
                          capture_output=True, text=True, timeout=120, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"uavisac {' '.join(words)} exited {proc.returncode}: "
                           f"{proc.stderr.strip()}")
    return proc.stdout.rstrip()


def help_text(words: tuple[str, ...]) -> str:
    """The output of ``python -m uavisac WORDS --help``."""
    return output_of((*words, "--help"))


def _literal(text: str) -> list[str]:
    return ["", ".. code-block:: text", ""] + [f"   {line}" if line else ""
                                               for line in text.splitlines()] + [""]


def _directives():
    """The directive classes (Sphinx is imported only when the extension is set up, so the
    helpers above can be used, and tested, without it)."""
    from docutils import nodes
    from docutils.statemachine import StringList
    from sphinx.util.docutils import SphinxDirective
    from sphinx.util.nodes import nested_parse_with_titles

    class UavisacCli(SphinxDirective):
        """Insert one section per ``uavisac`` command with its ``--help`` text."""

        has_content = False

        def run(self) -> list[nodes.Node]:
            lines: list[str] = []
            for words in command_paths():
                title = " ".join(("uavisac", *words))
                label = "cli-" + ("-".join(words) if words else "root")
                lines += [f".. _{label}:", "", title, "~" * len(title)]
                lines += _literal(help_text(words))
            container = nodes.container()
            nested_parse_with_titles(self.state, StringList(lines, source="uavisac-cli"),
                                     container)
            return container.children

    class UavisacOutput(SphinxDirective):
        """``.. uavisac-output:: params``: a literal block with the output of that command."""

        required_arguments = 1
        final_argument_whitespace = True
        has_content = False

        def run(self) -> list[nodes.Node]:
            container = nodes.container()
            text = output_of(tuple(self.arguments[0].split()))
            self.state.nested_parse(StringList(_literal(text), source="uavisac-output"), 0,
                                    container)
            return container.children

    return UavisacCli, UavisacOutput


def setup(app):
    cli, output = _directives()
    app.add_directive("uavisac-cli", cli)
    app.add_directive("uavisac-output", output)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
