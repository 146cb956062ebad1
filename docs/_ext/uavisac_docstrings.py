"""Docstrings written as plain-text mathematics render as written.

uavisac's docstrings write absolute values and norms the way the paper does, ``|x| <= x_c``.
In reStructuredText ``|x|`` is a substitution reference (an error unless defined). This
handler, run on every docstring after napoleon, escapes ``|`` in running text, leaving
inline literals, literal blocks (after ``::``), doctest blocks and type fields alone.
"""

from __future__ import annotations

import re

_LITERAL = re.compile(r"(``.*?``)")
_TYPE_FIELD = re.compile(r"^\s*:(type|vartype|rtype)\b")


def _escape(line: str) -> str:
    parts = _LITERAL.split(line)
    return "".join(p if i % 2 else re.sub(r"(?<!\\)\|", r"\\|", p)
                   for i, p in enumerate(parts))


def escape_bars(lines: list[str]) -> list[str]:
    """The lines with ``|`` escaped outside literals (a pure function, for the tests)."""
    out: list[str] = []
    literal_indent: int | None = None  # indentation of the paragraph that opened a :: block
    doctest = False
    for line in lines:
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not stripped or indent > literal_indent:
                out.append(line)
                continue
            literal_indent = None
        if doctest:
            if stripped:
                out.append(line)
                continue
            doctest = False
        if stripped.startswith(">>>"):
            doctest = True
            out.append(line)
            continue
        out.append(line if "|" not in line or _TYPE_FIELD.match(line) else _escape(line))
        if stripped.endswith("::"):
            literal_indent = indent
    return out


def process_docstring(app, what, name, obj, options, lines) -> None:
    lines[:] = escape_bars(lines)


def setup(app):
    app.setup_extension("sphinx.ext.autodoc")
    app.connect("autodoc-process-docstring", process_docstring, priority=600)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
