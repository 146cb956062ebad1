"""The documentation site's sources: the model page against the paper, the docs extensions.

The site itself is built (warnings as errors) and its API coverage checked by ``make docs``;
these tests check, quickly, what a successful build cannot: that the model page lists the
paper's equations with the numbers the paper prints.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAPER_NAME = "uav-isac-tracking.tex"

sys.path.insert(0, str(DOCS / "_ext"))


def _paper() -> Path | None:
    """The paper's LaTeX source: $UAVISAC_PAPER, or shared/paper beside the repository."""
    candidates = [os.environ.get("UAVISAC_PAPER", ""),
                  ROOT.parent / "shared" / "paper" / PAPER_NAME,
                  ROOT.parent.parent / "shared" / "paper" / PAPER_NAME,
                  Path("/work/shared/paper") / PAPER_NAME]
    for c in candidates:
        if c and Path(c).is_file():
            return Path(c)
    return None


# ------------------------------------------------------------- numbering of the LaTeX source
ENV = re.compile(r"\\begin\{(equation|align|gather|multline|eqnarray)(\*?)\}(.*?)"
                 r"\\end\{\1\2\}", re.S)


def _strip_comments(tex: str) -> str:
    return re.sub(r"(?<!\\)%.*", "", tex)


def _rows(body: str) -> list[str]:
    """Split an align/gather body at its top-level ``\\\\`` (not inside nested environments)."""
    rows, depth, start, i = [], 0, 0, 0
    while i < len(body):
        if body.startswith("\\begin{", i):
            depth += 1
        elif body.startswith("\\end{", i):
            depth -= 1
        elif body.startswith("\\\\", i) and depth == 0:
            rows.append(body[start:i])
            start = i + 2
            i += 2
            continue
        i += 1
    rows.append(body[start:])
    return [r for r in rows if r.strip()]


def printed_numbers(tex: str) -> list[tuple[str, str | None]]:
    """(printed number, label) of every numbered display, in order, as LaTeX numbers them.

    ``equation`` gets one number; each row of ``align``/``gather`` gets one unless it has
    ``\\nonumber``/``\\notag``; ``\\tag{...}`` prints its argument instead (``\\ref`` resolved);
    starred environments are not numbered.
    """
    out: list[tuple[str, str | None]] = []
    labels: dict[str, str] = {}
    n = 0
    for m in ENV.finditer(_strip_comments(tex)):
        env, star, body = m.groups()
        if star:
            continue
        rows = [body] if env in ("equation", "multline") else _rows(body)
        for row in rows:
            label = re.search(r"\\label\{([^}]*)\}", row)
            label = label.group(1) if label else None
            tag = re.search(r"\\tag\{((?:[^{}]|\{[^{}]*\})*)\}", row)
            if tag:
                text = re.sub(r"\\ref\{([^}]*)\}", lambda r: labels[r.group(1)], tag.group(1))
                number = text.replace("{", "").replace("}", "")
            elif re.search(r"\\(nonumber|notag)\b", row):
                continue
            else:
                n += 1
                number = str(n)
            if label:
                labels[label] = number
            out.append((number, label))
    return out


def model_page_rows() -> list[tuple[str, str | None]]:
    """(number, label) of the entries of the model page's list of numbered equations."""
    text = (DOCS / "model.rst").read_text()
    table = text.split("Numbered equations", 1)[1].split("Formulas in the running text", 1)[0]
    rows = []
    for m in re.finditer(r"^\\\((\w+)\) (``([^`]+)``|\(none)", table, re.M):
        rows.append((m.group(1), m.group(3)))
    return rows


def test_printed_numbers_of_a_small_document():
    tex = r"""
    \begin{equation}\label{a} x \end{equation}
    \begin{equation*} y \end{equation*}
    \begin{align} p \label{b}\\ q \tag{\ref{b}{a}} \label{c} \\ r \nonumber \end{align}
    \begin{equation} \begin{bmatrix} 1 \\ 2 \end{bmatrix} \end{equation}
    % \begin{equation} commented out \end{equation}
    \begin{gather} s \label{d} \\ t \end{gather}
    """
    assert printed_numbers(tex) == [("1", "a"), ("2", "b"), ("2a", "c"), ("3", None),
                                    ("4", "d"), ("5", None)]


def test_model_page_lists_every_equation_of_the_paper_by_number_and_label():
    paper = _paper()
    if paper is None:
        pytest.skip("the paper's LaTeX source is not available (set UAVISAC_PAPER)")
    expected = printed_numbers(paper.read_text())
    assert len(expected) >= 16
    assert model_page_rows() == expected


def test_model_page_rows_as_written():
    # Independent of the paper's availability: the page's own table is complete and in order
    # (1)..(16) with the sub-numbered constraints of (P1) and (P1.k).
    numbers = [n for n, _ in model_page_rows()]
    assert numbers == ["1", "2", "3", "4", "5", "6", "7", "8", "8a", "8b", "8c", "9", "10",
                       "11", "12", "13", "13a", "13b", "14", "15", "16"]


# ------------------------------------------------------------------------- docs extensions
def test_reexported_names_resolve_to_their_definition():
    from uavisac_refs import canonical_name

    assert canonical_name("uavisac.engine.run_montecarlo") == \
        "uavisac.engine.montecarlo.run_montecarlo"
    assert canonical_name("uavisac.sweep.SweepSpec") == "uavisac.sweep.spec.SweepSpec"
    assert canonical_name("uavisac.SystemParams") == "uavisac.params.SystemParams"
    assert canonical_name("uavisac.engine.realtime.rt_update") == \
        "uavisac.engine.realtime.rt_update"  # a numba dispatcher
    assert canonical_name("uavisac.model") == "uavisac.model"
    assert canonical_name("uavisac.model.no_such_function") is None


def test_cli_reference_covers_every_command():
    from uavisac_cli import command_paths

    from uavisac.cli.main import _register, app

    _register()
    registered = {c.name or c.callback.__name__.replace("_", "-")
                  for c in app.registered_commands}
    paths = command_paths()
    assert paths[0] == ()
    assert {p[0] for p in paths[1:]} == registered


def test_cli_help_text_is_the_commands_help():
    from uavisac_cli import help_text

    text = help_text(("optimal-state",))
    assert "Usage:" in text and "--altitude" in text


def test_docstring_bars_escaped_outside_literals():
    from uavisac_docstrings import escape_bars

    lines = ["QoS region |x| <= x_c, ``|x|`` literal,", "", "Block::", "",
             "    |a| stays", "", "After |b|.", ">>> abs(-1) | 0", "1", "",
             ":type x: float | None", "already \\|c\\|"]
    assert escape_bars(lines) == [
        "QoS region \\|x\\| <= x_c, ``|x|`` literal,", "", "Block::", "", "    |a| stays", "",
        "After \\|b\\|.", ">>> abs(-1) | 0", "1", "", ":type x: float | None",
        "already \\|c\\|"]


def test_docstring_bars_render_as_written():
    pytest.importorskip("docutils")  # with the docs extra (make docs installs it)
    from docutils.core import publish_doctree
    from uavisac_docstrings import escape_bars

    text = "\n".join(escape_bars(["the disc |q − η| <= w and |q| <= r"]))
    tree = publish_doctree(text, settings_overrides={"report_level": 5})
    assert tree.astext() == "the disc |q − η| <= w and |q| <= r"
    assert not list(tree.findall(lambda n: n.tagname in ("problematic", "system_message")))


def test_reexported_data_resolves_to_the_documented_name():
    from uavisac_refs import same_object

    documented = ["uavisac.design.registry.POLICIES", "uavisac.sweep.spec.SPEC_FORMAT"]
    assert same_object("uavisac.design.policies.POLICIES", documented) == \
        "uavisac.design.registry.POLICIES"
    assert same_object("uavisac.design.policies.nothing", documented) is None
