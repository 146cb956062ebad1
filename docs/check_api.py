"""Check that the built API reference documents every public function and class of uavisac.

Run by ``make docs`` after ``sphinx-build``: walks every module of the package (new ones
too), takes each public name (no leading underscore) defined in it — functions, numba
dispatchers and classes — and looks it up in the site's object inventory
(``docs/_build/html/objects.inv``). Exits 1 with the list of missing objects.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import sys
from pathlib import Path

from sphinx.util.inventory import InventoryFile

import uavisac

HTML = Path(__file__).resolve().parent / "_build" / "html"


def public_objects() -> list[str]:
    """``module.name`` of every public function and class defined in a public module."""
    names = []
    for info in pkgutil.walk_packages(uavisac.__path__, "uavisac."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if name.startswith("_"):
                continue
            fn = getattr(obj, "py_func", obj)  # numba dispatcher
            if not (inspect.isfunction(fn) or inspect.isclass(fn)):
                continue
            if getattr(fn, "__module__", None) != info.name:
                continue  # imported from elsewhere: documented there
            names.append(f"{info.name}.{name}")
    return sorted(names)


def documented(inventory_path: Path) -> set[str]:
    with open(inventory_path, "rb") as f:
        inv = InventoryFile.load(f, "", lambda base, uri: uri)
    data = getattr(inv, "data", inv)
    return {name for kind, entries in data.items() if kind.startswith("py:") for name in entries}


def main() -> int:
    have = documented(HTML / "objects.inv")
    objects = public_objects()
    missing = [name for name in objects if name not in have]
    if missing:
        print(f"check_api: {len(missing)} public objects are not in the API reference:",
              file=sys.stderr)
        for name in missing:
            print(f"  {name}", file=sys.stderr)
        return 1
    print(f"check_api: all {len(objects)} public functions and classes are documented")
    return 0


if __name__ == "__main__":
    sys.exit(main())
