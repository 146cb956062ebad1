"""Writing outputs: figures and their data (PNG + PDF + CSV), each file written atomically.

Every file is written to a temporary sibling and renamed into place; its mode follows the
user's umask (``0666 & ~umask``, like a plain ``open``), not ``mkstemp``'s 0600.

Output directories of the run commands (:func:`check_out_dir`, :func:`claim_out_dir`): an
``--out`` must be a directory that exists and is writable, or that can be created; an
empty ``--out`` is refused (it would be the current directory by accident). A run records
itself in :data:`MANIFEST` inside its directory; a non-empty directory holding anything
else — another run's results, of any command, or unrelated files — is refused unless
``--overwrite`` (which removes the known result files of the previous run first, so old and
new results are never mixed).
"""

from __future__ import annotations

import csv
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from uavisac.params import ParameterError


def _umask() -> int:
    """The process umask, read without changing it (Linux), else by setting it back."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # pragma: no cover - not Linux
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Mode of new files: 0666 filtered by the umask."""
    return 0o666 & ~_umask()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, file_mode())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_netcdf(ds, path: Path) -> Path:
    """Write an xarray Dataset as netCDF-4 through a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_csv(path: Path, columns: Mapping[str, Sequence | np.ndarray]) -> Path:
    """Write equal-length columns as CSV (header = column names), atomically."""
    names = list(columns)
    arrays = [np.asarray(columns[n]) for n in names]
    n = {len(a) for a in arrays}
    if len(n) != 1:
        lengths = dict(zip(names, map(len, arrays), strict=True))
        raise ValueError(f"columns have different lengths: {lengths}")
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for row in zip(*arrays, strict=True):
        w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v for v in row])
    atomic_write_bytes(Path(path), buf.getvalue().encode())
    return Path(path)


def save_figure(fig, out_dir: Path, stem: str) -> list[Path]:
    """Save a matplotlib figure as ``stem.png`` and ``stem.pdf`` in ``out_dir``."""
    import io

    out_dir = Path(out_dir)
    paths = []
    for ext, kw in (("png", {"dpi": 150}), ("pdf", {})):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, bbox_inches="tight", **kw)
        p = out_dir / f"{stem}.{ext}"
        atomic_write_bytes(p, buf.getvalue())
        paths.append(p)
    return paths


def new_figure(*args, **kwargs):
    """A matplotlib figure on the non-interactive Agg backend (no screen needed)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)


# ----------------------------------------------------------------- output directories
#: File recording which run wrote an output directory (command, identity, state).
MANIFEST = ".uavisac-run.json"


class OutputError(ParameterError):
    """An output directory that cannot or must not be used (bad input, exit status 2)."""


def check_out_dir(text: str | os.PathLike, option: str = "--out") -> Path:
    """The output directory named by ``text``, created if needed and checked writable.

    Raises
    ------
    OutputError
        For an empty name, an existing non-directory (a file, ``/dev/null``), a directory
        that cannot be created or written.
    """
    if not str(text).strip():
        raise OutputError(f"{option} is empty; name an output directory (use {option} . "
                          "for the current directory)")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {str(path)!r} exists and is not a directory; choose a "
                          "directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{option} {str(path)!r} cannot be created: "
                          f"{exc.strerror or exc}") from None
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".uavisac-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"{option} {str(path)!r} is not writable: "
                          f"{exc.strerror or exc}") from None
    return path


def read_manifest(out_dir: Path) -> dict | None:
    """The manifest of ``out_dir`` (None if absent or unreadable)."""
    import json

    try:
        data = json.loads((Path(out_dir) / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def claim_out_dir(out_dir: Path, command: str, identity: str, overwrite: bool,
                  results: Sequence[str]) -> str:
    """Make ``out_dir`` this run's directory; return ``"new"``, ``"same"`` or ``"replaced"``.

    ``identity`` is a hash of the run's inputs; ``results`` the names of the files the
    command writes (removed when a previous run's directory is taken over with
    ``overwrite``). A directory of the same command and identity is ``"same"`` (the run is
    repeated or resumed).

    Raises
    ------
    OutputError
        For a non-empty directory that holds anything but this run's results, without
        ``overwrite``.
    """
    import json

    out_dir = Path(out_dir)
    entries = [p for p in out_dir.iterdir() if not p.name.startswith(".uavisac-probe-")]
    man = read_manifest(out_dir)
    state = "new"
    if man is not None and man.get("command") == command and man.get("identity") == identity:
        state = "same"
    elif entries:
        if not overwrite:
            if man is not None:
                what = (f"the results of a different run ({man.get('command')}, other "
                        "inputs)")
            else:
                known = sorted(p.name for p in entries)
                shown = ", ".join(known[:3]) + (", ..." if len(known) > 3 else "")
                what = f"other files ({shown})"
            raise OutputError(f"--out {str(out_dir)!r} holds {what}; use --overwrite to "
                              "replace them or choose another --out")
        old = set(results) | {MANIFEST}
        if man is not None:
            old |= set(man.get("files", []))
        for name in old:
            p = out_dir / name
            if p.is_file() and p.parent == out_dir:
                p.unlink()
        state = "replaced"
    manifest = {"command": command, "identity": identity, "state": "running",
                "files": sorted(set(results))}
    atomic_write_bytes(out_dir / MANIFEST, json.dumps(manifest, indent=1).encode())
    return state


def finish_out_dir(out_dir: Path, state: str = "complete") -> None:
    """Record in the manifest that the run finished (``state``: complete or failed)."""
    import json

    man = read_manifest(out_dir) or {}
    man["state"] = state
    atomic_write_bytes(Path(out_dir) / MANIFEST, json.dumps(man, indent=1).encode())


def run_identity(command: str, inputs: Mapping) -> str:
    """Hash (hex) of a run's inputs (a JSON-able mapping) for :func:`claim_out_dir`."""
    import hashlib
    import json

    text = json.dumps({"command": command, **inputs}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def update_json(path: Path, changes: Mapping) -> None:
    """Add ``changes`` to the JSON object in ``path`` (rewritten atomically)."""
    import json

    data = json.loads(Path(path).read_text())
    data.update(changes)
    atomic_write_bytes(Path(path), json.dumps(data, indent=2, allow_nan=True).encode())
