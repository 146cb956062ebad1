"""The README's library example runs as printed (at smaller sizes) and its commands exist."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_example_runs(capsys):
    text = README.read_text()
    library = text[text.index("<!-- start-library -->"):text.index("<!-- end-library -->")]
    block = re.search(r"```python\n(.*?)```", library, re.S).group(1)
    small = block.replace("trials=10_000", "trials=130").replace("slots=500", "slots=30")
    assert small != block  # the sizes were found and reduced
    exec(compile(small, "README.md", "exec"), {})
    lines = capsys.readouterr().out.split()
    assert len(lines) == 3
    # the first comment of the snippet states x* to two decimals
    stated = float(re.search(r"x\* of \(SP1\): ([0-9.]+) m", block).group(1))
    assert abs(float(lines[0]) - stated) < 0.005


def test_readme_commands_are_registered():
    from uavisac.cli.main import _register, app

    _register()
    names = {c.name for c in app.registered_commands}
    used = set(re.findall(r"^(?:\$ )?uavisac ([a-z][a-z-]+)", README.read_text(), re.M))
    assert used and used <= names, used - names
