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
def test_reexported_names_resolve_to_their_definition(monkeypatch):
    import numba
    from uavisac_refs import canonical_name

    import uavisac.engine.realtime as rt

    def _probe():  # a numba dispatcher as a module attribute: its Python function's name
        return 0

    _probe.__module__ = rt.__name__
    _probe.__qualname__ = "_probe"
    monkeypatch.setattr(rt, "_probe", numba.njit(_probe), raising=False)

    assert canonical_name("uavisac.engine.run_montecarlo") == \
        "uavisac.engine.montecarlo.run_montecarlo"
    assert canonical_name("uavisac.sweep.SweepSpec") == "uavisac.sweep.spec.SweepSpec"
    assert canonical_name("uavisac.SystemParams") == "uavisac.params.SystemParams"
    assert canonical_name("uavisac.engine.realtime._probe") == \
        "uavisac.engine.realtime._probe"  # a numba dispatcher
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


# ------------------------------------------------------------------------------ the README
README = ROOT / "README.md"
#: Parts of the README that the docs site includes (``docs/index.rst``, ``installation.rst``).
README_PARTS = ("intro", "install", "library")


def readme_commands(text: str) -> list[list[str]]:
    """The ``uavisac`` command lines of the README's code blocks, split into words (the
    ``$ `` prompt and trailing ``# comments`` removed)."""
    import shlex

    commands, in_code = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            in_code = not in_code
            continue
        words = line.removeprefix("$ ").split("#", 1)[0].strip()
        if in_code and words.startswith("uavisac "):
            commands.append(shlex.split(words))
    return commands


def test_readme_commands_of_a_small_document():
    text = ("text uavisac simulate --out a\n```\n$ uavisac simulate --out runs/a   # note\n"
            "output uavisac x\nuavisac plot s.zarr --x altitude_m --out runs/p.png\n```\n")
    assert readme_commands(text) == [["uavisac", "simulate", "--out", "runs/a"],
                                     ["uavisac", "plot", "s.zarr", "--x", "altitude_m",
                                      "--out", "runs/p.png"]]


def test_readme_is_short_and_names_no_issue():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    assert not re.search(r"\bissues?\s*#?\d+|#\d+\b", text, re.I)


def test_readme_commands_write_to_distinct_ignored_places():
    commands = readme_commands(README.read_text())
    outs = [c[c.index("--out") + 1] for c in commands if "--out" in c]
    assert len(outs) >= 5
    normalised = [o.rstrip("/") for o in outs]
    assert len(set(normalised)) == len(normalised), outs
    ignored = {line.strip().rstrip("/") for line in (ROOT / ".gitignore").read_text()
               .splitlines() if line.strip() and not line.startswith("#")}
    for out in normalised:
        assert out.split("/")[0] in ignored, out


def test_readme_commands_use_existing_commands_options_and_files():
    import typer

    from uavisac.cli.main import _register, app

    _register()
    root = typer.main.get_command(app)
    commands = readme_commands(README.read_text())
    assert {c[1] for c in commands} >= {"simulate", "montecarlo", "sweep", "plot"}
    for c in commands:
        cmd = root.commands[c[1]]
        options = {o for p in cmd.params for o in p.opts}
        for word in c[2:]:
            if word.startswith("--"):
                assert word in options, (c, word)
            elif word.startswith("examples/"):  # a file, or a policy PATH.py:NAME
                assert (ROOT / word.split(":")[0]).is_file(), word


def test_readme_parts_included_by_the_docs_exist_once():
    text = README.read_text()
    for part in README_PARTS:
        start, end = f"<!-- start-{part} -->", f"<!-- end-{part} -->"
        assert text.count(start) == 1 and text.count(end) == 1, part
        assert text.index(start) < text.index(end)
    included = (DOCS / "index.rst").read_text() + (DOCS / "installation.rst").read_text()
    for part in README_PARTS:
        assert f":start-after: <!-- start-{part} -->" in included, part
    # the docs site says nothing of its own about the policies: the README's intro does
    assert "policies" not in (DOCS / "index.rst").read_text().split("Where to go next")[0]


def test_long_examples_bound_the_object_speed():
    # Runs longer than the paper's 100 slots must not let the object outrun the UAV: the
    # README's long examples and the example sweep name a bounded object speed.
    import tomllib

    bounded = tomllib.loads((ROOT / "examples" / "bounded_speed.toml").read_text())
    assert bounded["slots"] > 100 and bounded["object_speed_tau_s"] > 0
    sweep = tomllib.loads((ROOT / "examples" / "sweep.toml").read_text())
    assert sweep["slots"] <= 100 or sweep.get("scenario") == "bounded_speed.toml"
    for c in readme_commands(README.read_text()):
        if c[1] in ("simulate", "montecarlo") and "--slots" in c:
            assert int(c[c.index("--slots") + 1]) <= 100 or "--config" in c, c


def test_compile_time_is_stated_in_one_place():
    # The engine's compile time is measured on the benchmarks page; other pages point there.
    assert "## 2026-12-20 — cold compile of the engine" in (DOCS / "benchmarks.md").read_text()
    claim = re.compile(r"\(\s*~?\d+(?:[–-]\d+)?\s*s\b[^)]*\)|~\d+ s, once")
    for path in [README, DOCS / "installation.rst", DOCS / "index.rst",
                 DOCS / "tutorials" / "02_policies_montecarlo.py"]:
        text = path.read_text()
        for m in re.finditer(r"compil[^.]*", text):
            assert not claim.search(m.group(0)), (path.name, m.group(0))
