"""The layer rule of docs/architecture.md, as import-linter checks it (``make test`` runs
``lint-imports``; this runs the same contract for plain ``pytest``).

The contract is ``[tool.importlinter]`` in pyproject.toml. Beside the package itself, copies
of the package with one forbidden import planted (an upward import inside a function, an
import between the independent siblings ``bounds`` and ``estimation``, an undeclared
top-level module) must break it, so the check is known to see what it is meant to see.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import uavisac

pytest.importorskip("importlinter")

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(uavisac.__file__).resolve().parent


def _lint_imports() -> str:
    exe = Path(sys.executable).with_name("lint-imports")
    found = str(exe) if exe.exists() else shutil.which("lint-imports")
    if found is None:  # pragma: no cover - import-linter installed without its script
        pytest.skip("lint-imports not found")
    return found


def _run(src_dir: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """lint-imports on the package found in ``src_dir`` with the project's contract."""
    env = dict(os.environ, PYTHONPATH=str(src_dir))
    return subprocess.run([_lint_imports(), "--no-cache", "--no-logo",
                           str(ROOT / "pyproject.toml")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)


def test_package_keeps_the_layer_contract(tmp_path):
    r = _run(PACKAGE.parent, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 kept, 0 broken" in r.stdout


@pytest.mark.parametrize("path,text,message", [
    # upward, and inside a function (imports in functions count)
    ("model/motion.py", "\n\ndef _planted():\n    from uavisac.engine import montecarlo\n",
     "uavisac.model is not allowed to import uavisac.engine"),
    # between the independent siblings
    ("bounds/pcrb.py", "\nfrom uavisac.estimation import ekf as _planted  # noqa\n",
     "uavisac.bounds is not allowed to import uavisac.estimation"),
    ("estimation/ekf.py", "\nfrom uavisac.bounds import pcrb as _planted  # noqa\n",
     "uavisac.estimation is not allowed to import uavisac.bounds"),
    # the bottom layer (the former params -> model.communication import)
    ("params.py", "\n\ndef _planted():\n    from uavisac.model import communication\n",
     "uavisac.params is not allowed to import uavisac.model"),
    # a top-level module that the contract does not place
    ("unplaced.py", '"""A new module."""\n', "not listed as layers"),
])
def test_contract_breaks_on_a_planted_import(tmp_path, path, text, message):
    src = tmp_path / "src"
    shutil.copytree(PACKAGE, src / "uavisac",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    target = src / "uavisac" / path
    target.write_text((target.read_text() if target.exists() else "") + text)
    r = _run(src, tmp_path)
    assert r.returncode != 0
    assert message in r.stdout, r.stdout + r.stderr
