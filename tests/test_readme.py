"""The README's library example runs as printed (at smaller sizes) and its commands exist."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_example_runs(capsys):
    text = README.read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    small = block.replace("trials=10_000", "trials=130").replace("slots=500", "slots=30")
    assert small != block  # the sizes were found and reduced
    exec(compile(small, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "x_star_m" in out and "rmse_pos_m" in out


def test_readme_commands_are_registered():
    from uavisac.cli.main import _register, app

    _register()
    names = {c.name for c in app.registered_commands}
    used = set(re.findall(r"^uavisac ([a-z][a-z-]+)", README.read_text(), re.M))
    assert used and used <= names, used - names
