"""What a light code path may not do: import the heavy stacks or compile numba code.

A wall-clock threshold in a unit test fails on a loaded machine and passes a slow change on
a fast one (speed targets live in ``benchmarks/``). What keeps these paths quick is what they
do not do, and that is checked here in a fresh interpreter: :func:`report` runs ``code`` in a
subprocess and returns the heavy modules it imported and the numba functions it compiled.
"""

from __future__ import annotations

import json
import subprocess
import sys

#: Modules a light path must not import (plotting, labelled arrays, stores, clusters, the
#: Monte Carlo engine and the sweeps).
HEAVY = ("matplotlib", "xarray", "pandas", "netCDF4", "zarr", "dask", "distributed",
         "uavisac.engine", "uavisac.sweep")

_PROBE = """
import gc, json, sys
{code}
from numba.core.dispatcher import Dispatcher
compiled = sorted(d.py_func.__qualname__ for d in gc.get_objects()
                  if isinstance(d, Dispatcher) and d.signatures)
heavy = sorted(m for m in sys.modules if m in {heavy!r})
print("LIGHTNESS " + json.dumps({{"heavy": heavy, "compiled": compiled}}))
"""


def report(code: str) -> dict:
    """``{"heavy": [...], "compiled": [...]}`` after running ``code`` in a fresh interpreter."""
    probe = _PROBE.format(code=code, heavy=set(HEAVY))
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       timeout=120, check=True)
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("LIGHTNESS ")][-1]
    return json.loads(line.split(" ", 1)[1])
