"""Writing outputs: figures and their data (PNG + PDF + CSV), each file written atomically,
and the one guard every command that writes goes through.

Every file is written to a temporary sibling and renamed into place; its mode follows the
user's umask (``0666 & ~umask``, like a plain ``open``), not ``mkstemp``'s 0600.

The output guard
----------------
* **Names** (:func:`check_name`): an ``--out`` that is empty, not valid UTF-8, longer than the
  file system allows, or leads through a file is refused, naming the user's path.
* **Directories** (:func:`check_out_dir`): an ``--out`` directory must exist and be writable,
  or be creatable.
* **Files** (:func:`check_target`, applied by every atomic writer): uavisac never replaces
  anything that is not a regular file (a device such as ``/dev/null``, a FIFO, a symbolic
  link, a directory). Inside a command's :func:`guarded_writes` an existing regular file is
  replaced only if the command owns it (a file of this run, see :func:`claim_out_dir`, or a
  figure file recorded by an earlier ``figure``/``reproduce``, see :func:`claim_figure_dir`)
  or with ``--overwrite``; ``plot``'s ``--out`` file (and its ``.csv``) is checked up front
  by :func:`check_out_file`.
* **Errors** while writing (a read-only place, "No space left on device", ...) are one
  :class:`OutputError` naming the user's path, never a temporary file (exit status 2).
* **One writer at a time** (:func:`lock_out_dir`): a command that writes into a directory
  holds an exclusive ``flock`` on the directory until it exits (the operating system
  releases it on any exit, a crash included); a second run on the same directory, with or
  without ``--overwrite``, is refused.

Output directories of the run commands (:func:`claim_out_dir`): a run records itself in
:data:`MANIFEST` inside its directory; a non-empty directory holding anything else —
another run's results, of any command, or unrelated files — is refused unless
``--overwrite`` (which removes the known result files of the previous run first, so old and
new results are never mixed).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import os
import stat
import tempfile
from collections.abc import Iterable, Mapping, Sequence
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


# ----------------------------------------------------------------------- the guard
class OutputError(ParameterError):
    """An output that cannot or must not be written (bad input, exit status 2)."""


def shown(path: str | os.PathLike) -> str:
    """``path`` quoted for a message (a name that is not UTF-8 shown with escapes)."""
    text = os.fspath(path)
    if isinstance(text, bytes):  # pragma: no cover - str paths only
        text = text.decode("utf-8", "backslashreplace")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:  # undecodable bytes: shown as \xNN
        raw = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
        return f"'{raw}'"
    return repr(text)


def what_is(path: str | os.PathLike) -> str:
    """What exists at ``path`` (following links), in words: "a file", "a device", ..."""
    st = os.stat(path)
    return "a file" if stat.S_ISREG(st.st_mode) else _kind(st)


def _kind(st: os.stat_result) -> str:
    mode = st.st_mode
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


#: errno values that mean "this place is not writable".
_DENIED = (errno.EROFS, errno.EACCES, errno.EPERM)


def os_error_text(exc: BaseException) -> str:
    """The reason of an OS error in words (no file names: the caller names the user's path)."""
    code = getattr(exc, "errno", None)
    reason = {
        errno.ENOSPC: "No space left on device",
        errno.EDQUOT: "Disk quota exceeded",
        errno.EROFS: "Read-only file system",
        errno.EACCES: "Permission denied",
        errno.EPERM: "Operation not permitted",
        errno.ENOTDIR: "a part of the path is a file, not a directory",
        errno.ENAMETOOLONG: "the name is longer than the file system allows",
        errno.EISDIR: "it is a directory",
        errno.ELOOP: "too many symbolic links",
    }.get(code)
    return reason or getattr(exc, "strerror", None) or type(exc).__name__


def _why(exc: BaseException) -> str:
    """``is not writable (reason)`` for a refusal, else ``cannot be written: reason``."""
    if getattr(exc, "errno", None) in _DENIED:
        return f"is not writable ({os_error_text(exc)})"
    return f"cannot be written: {os_error_text(exc)}"


def check_name(text: str | os.PathLike, option: str = "--out", what: str = "an output "
               "directory") -> Path:
    """``text`` as a Path, refused (OutputError) if no file system can hold the name.

    Refused: an empty name, a name that is not valid UTF-8, a component longer than the
    file system's ``NAME_MAX`` or a path longer than ``PATH_MAX``, a path leading through a
    file.
    """
    raw = os.fspath(text)
    if not str(raw).strip():
        raise OutputError(f"{option} is empty; name {what} (use {option} . for the current "
                          "directory)" if "directory" in what else
                          f"{option} is empty; name {what}")
    try:
        str(raw).encode("utf-8")
    except UnicodeEncodeError:
        raise OutputError(f"{option} {shown(raw)} is not a valid UTF-8 name; choose a name "
                          "in UTF-8") from None
    path = Path(raw)
    base = _existing_ancestor(path)
    try:
        name_max = os.pathconf(base, "PC_NAME_MAX")
        path_max = os.pathconf(base, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    longest = max((len(p.encode()) for p in path.parts), default=0)
    if longest > name_max or len(str(path.absolute()).encode()) >= path_max:
        raise OutputError(f"{option} {shown(raw)}: the name is longer than the file system "
                          f"allows (at most {name_max} bytes per name); choose a shorter "
                          "name")
    probe = path
    while True:  # a path through a file: some ancestor exists and is not a directory
        probe = probe.parent
        try:
            st = probe.stat()
        except OSError:
            if probe == probe.parent:
                break
            continue
        if not stat.S_ISDIR(st.st_mode):
            what = "a file" if stat.S_ISREG(st.st_mode) else _kind(st)
            raise OutputError(f"{option} {shown(raw)} leads through {shown(probe)}, which "
                              f"is {what}, not a directory; choose another {option}")
        break
    return path


def _existing_ancestor(path: Path) -> str:
    p = path.absolute()
    for q in (p, *p.parents):
        try:
            if q.is_dir():
                return str(q)
        except OSError:
            continue
    return "/"


_policy: list[dict] = []


@contextlib.contextmanager
def guarded_writes(overwrite: bool):
    """Within this context, the atomic writers refuse to replace an existing regular file
    that the command does not own (:func:`own`), unless ``overwrite``.

    Outside it (library use) they replace regular files; never anything else.
    """
    _policy.append({"overwrite": bool(overwrite), "owned": set(), "dirs": set()})
    try:
        yield
    finally:
        _policy.pop()


def own(paths: Iterable[str | os.PathLike] = (), directory: str | os.PathLike | None = None
        ) -> None:
    """Declare files (or every file of ``directory``) owned by the running command."""
    if not _policy:
        return
    _policy[-1]["owned"].update(_key(p) for p in paths)
    if directory is not None:
        _policy[-1]["dirs"].add(_key(directory))


def _key(path) -> str:
    return os.path.realpath(os.fspath(path))


def _owned(path: Path) -> bool:
    pol = _policy[-1]
    return (pol["overwrite"] or _key(path) in pol["owned"]
            or _key(Path(path).parent) in pol["dirs"])


def check_target(path: str | os.PathLike, option: str = "--out",
                 overwrite: bool | None = None) -> Path:
    """Refuse (OutputError) to write ``path`` where that would replace what must not be.

    Anything that exists and is not a regular file (a device, a FIFO, a symbolic link, a
    directory) is always refused. An existing regular file is refused when ``overwrite`` is
    False, or (``overwrite`` None) inside :func:`guarded_writes` when the command does not
    own it.
    """
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise OutputError(f"{option} {shown(path)}: {os_error_text(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(f"{shown(path)} exists and is {_kind(st)}; uavisac replaces only "
                          f"regular files it wrote — choose another {option}")
    refuse = (not overwrite) if overwrite is not None else (bool(_policy) and not _owned(path))
    if refuse:
        raise OutputError(f"{shown(path)} exists; use --overwrite to replace it or choose "
                          f"another {option}")
    return path


def _write_error(path: Path, exc: BaseException) -> OutputError:
    return OutputError(f"{shown(path)} {_why(exc)}")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename.

    Raises
    ------
    OutputError
        If ``path`` must not be replaced (:func:`check_target`) or cannot be written (the
        message names ``path``, never the temporary file).
    """
    path = Path(path)
    check_target(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        os.fchmod(fd, file_mode())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        check_target(path)  # nothing else appeared meanwhile
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise _write_error(path, exc) from None
    finally:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)


def _free_bytes(directory: Path) -> int:
    """Bytes available to this user in ``directory``'s file system (large if unknown)."""
    try:
        st = os.statvfs(directory)
    except OSError:
        return 2**62
    return st.f_bavail * st.f_frsize


def atomic_write_netcdf(ds, path: Path) -> Path:
    """Write an xarray Dataset as netCDF-4 through a temporary file and an atomic rename."""
    path = Path(path)
    check_target(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        os.close(fd)
        try:
            ds.to_netcdf(tmp, engine="netcdf4")
        except OSError:
            raise
        except Exception as exc:  # noqa: BLE001 - the netCDF library's own errors
            why = " ".join(str(exc).replace(tmp, os.fspath(path)).split())
            if _free_bytes(path.parent) < int(getattr(ds, "nbytes", 0)) + 2**16:
                why = f"No space left on device ({why})"  # HDF5 says only "HDF error"
            raise OutputError(f"{shown(path)} cannot be written: {why}") from None
        os.chmod(tmp, file_mode())
        check_target(path)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise _write_error(path, exc) from None
    finally:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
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
#: Files written by ``uavisac figure`` / ``reproduce`` into a directory (rewritten freely).
FIGURE_RECORD = ".uavisac-figures.json"
#: Names of uavisac's own bookkeeping files (not "other files" of a directory).
BOOKKEEPING = (MANIFEST, FIGURE_RECORD)

_locks: dict[str, int] = {}


def check_out_dir(text: str | os.PathLike, option: str = "--out") -> Path:
    """The output directory named by ``text``, created if needed and checked writable.

    Raises
    ------
    OutputError
        For a name :func:`check_name` refuses, an existing non-directory (a file,
        ``/dev/null``), a directory that cannot be created or written (naming ``text``).
    """
    path = check_name(text, option)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(f"{option} {shown(path)}: {os_error_text(exc)}") from None
    if st is not None and not stat.S_ISDIR(st.st_mode):
        what = "a file" if stat.S_ISREG(st.st_mode) else _kind(st)
        raise OutputError(f"{option} {shown(path)} exists and is {what}, not a directory; "
                          "choose a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{option} {shown(path)} cannot be created: "
                          f"{os_error_text(exc)}") from None
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".uavisac-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"{option} {shown(path)} {_why(exc)}") from None
    return path


def check_out_file(text: str | os.PathLike, overwrite: bool, companions: Sequence[str] = (),
                   option: str = "--out") -> Path:
    """An output *file* (``plot --out``) and its ``companions`` (suffixes, e.g. ``.csv``).

    The name is checked (:func:`check_name`), its directory created if needed and checked
    writable (:func:`check_out_dir`), and the file and each companion refused if they exist
    and are not regular files, or exist without ``overwrite``.
    """
    path = check_name(text, option, what="an output file")
    if path.name in ("", ".", "..") or str(text).endswith(os.sep) or (
            path.is_dir() and not path.is_symlink()):
        raise OutputError(f"{option} {shown(text)} is a directory; name a file, e.g. "
                          f"{option} {shown(path / 'plot.png')}")
    parent = path.parent
    check_out_dir(parent if str(parent) else ".", option=f"{option} {shown(text)}: its "
                  "directory")
    for p in (path, *(path.with_suffix(s) for s in companions)):
        check_target(p, option, overwrite=overwrite)
    return path


def lock_out_dir(out_dir: Path, option: str = "--out") -> None:
    """Hold an exclusive ``flock`` on the directory ``out_dir`` itself until :func:`unlock`
    or the end of the process (the operating system releases it on any exit); a directory
    locked by another process is refused (OutputError). No file is created (a refused run
    leaves the directory as it was); a sweep store is locked the same way."""
    import fcntl

    key = _key(out_dir)
    if key in _locks:
        return
    try:
        fd = os.open(out_dir, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as exc:
        raise OutputError(f"{option} {shown(out_dir)} cannot be opened: "
                          f"{os_error_text(exc)}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        os.close(fd)
        if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
            raise OutputError(f"{option} {shown(out_dir)} cannot be locked: "
                              f"{os_error_text(exc)}") from None
        raise OutputError(f"{option} {shown(out_dir)} is in use by another uavisac run; "
                          f"wait for it to finish or choose another {option}") from None
    _locks[key] = fd


def unlock(out_dir: Path | None = None) -> None:
    """Release the lock of ``out_dir`` (default: every lock this process holds)."""
    keys = list(_locks) if out_dir is None else [_key(out_dir)]
    for key in keys:
        fd = _locks.pop(key, None)
        if fd is not None:
            os.close(fd)


def read_manifest(out_dir: Path) -> dict | None:
    """The manifest of ``out_dir`` (None if absent or unreadable)."""
    return _read_json(Path(out_dir) / MANIFEST)


def _read_json(path: Path) -> dict | None:
    import json

    try:
        if not path.is_file() or path.is_symlink():
            return None
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def claim_out_dir(out_dir: Path, command: str, identity: str, overwrite: bool,
                  results: Sequence[str]) -> str:
    """Make ``out_dir`` this run's directory; return ``"new"``, ``"same"`` or ``"replaced"``.

    Takes the directory's lock first (:func:`lock_out_dir`). ``identity`` is a hash of the
    run's inputs; ``results`` the names of the files the command writes (removed when a
    previous run's directory is taken over with ``overwrite``). A directory of the same
    command and identity is ``"same"`` (the run is repeated or resumed). Within
    :func:`guarded_writes`, the run then owns ``results`` in ``out_dir``.

    Raises
    ------
    OutputError
        For a directory in use by another run, or a non-empty directory that holds anything
        but this run's results, without ``overwrite``; for a result name that exists and is
        not a regular file (even with ``overwrite``).
    """
    import json

    out_dir = Path(out_dir)
    lock_out_dir(out_dir)
    entries = [p for p in out_dir.iterdir()
               if not p.name.startswith(".uavisac-probe-") and p.name not in BOOKKEEPING]
    man = read_manifest(out_dir)
    for name in (*results, MANIFEST):
        check_target(out_dir / name, overwrite=True)  # never a device, link or directory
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
                shown_names = ", ".join(known[:3]) + (", ..." if len(known) > 3 else "")
                what = f"other files ({shown_names})"
            raise OutputError(f"--out {shown(out_dir)} holds {what}; use --overwrite to "
                              "replace them or choose another --out")
        old = set(results) | {MANIFEST}
        if man is not None:
            old |= {str(n) for n in man.get("files", []) if isinstance(n, str)}
        for name in old:
            p = out_dir / name
            if p.parent == out_dir and p.is_file() and not p.is_symlink():
                p.unlink()
        state = "replaced"
    own([out_dir / n for n in (*results, MANIFEST)])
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


def claim_figure_dir(out_dir: Path) -> None:
    """Lock ``out_dir`` for ``figure`` / ``reproduce`` and own the figure files recorded
    there (:data:`FIGURE_RECORD`) by earlier figure commands: they are rewritten; any other
    existing file needs ``--overwrite``."""
    out_dir = Path(out_dir)
    lock_out_dir(out_dir)
    rec = _read_json(out_dir / FIGURE_RECORD) or {}
    files = [n for n in rec.get("files", []) if isinstance(n, str) and "/" not in n]
    own([out_dir / n for n in (*files, FIGURE_RECORD)])


def record_figure_files(out_dir: Path, paths: Iterable[Path]) -> None:
    """Add ``paths`` (files in ``out_dir``) to its :data:`FIGURE_RECORD`."""
    import json

    out_dir = Path(out_dir)
    rec = _read_json(out_dir / FIGURE_RECORD) or {}
    names = {n for n in rec.get("files", []) if isinstance(n, str)}
    names |= {Path(p).name for p in paths if Path(p).parent == out_dir}
    atomic_write_bytes(out_dir / FIGURE_RECORD,
                       json.dumps({"files": sorted(names)}, indent=1).encode())


def run_identity(command: str, inputs: Mapping) -> str:
    """Hash (hex) of a run's inputs (a JSON-able mapping) for :func:`claim_out_dir`."""
    import hashlib
    import json

    text = json.dumps({"command": command, **inputs}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8", "surrogateescape")).hexdigest()


def update_json(path: Path, changes: Mapping) -> None:
    """Add ``changes`` to the JSON object in ``path`` (rewritten atomically)."""
    import json

    data = json.loads(Path(path).read_text())
    data.update(changes)
    atomic_write_bytes(Path(path), json.dumps(data, indent=2, allow_nan=True).encode())


def plain(value):
    """``value`` as a plain Python number for messages (NumPy scalars → float/int).

    ``f"{plain(np.float64('nan'))!r}"`` is ``nan``, not ``np.float64(nan)``.
    """
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_input_text(path: str | os.PathLike, what: str) -> str:
    """The text of an input file, UTF-8 with or without a byte-order mark.

    Raises
    ------
    FileNotFoundError
        If nothing is at ``path``.
    ParameterError
        If ``path`` is a directory, a device or anything but a regular file, cannot be read,
        or is not UTF-8 (each message names ``what``, the path and the problem).
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} {shown(path)} not found") from None
    except OSError as exc:
        raise ParameterError(f"{what} {shown(path)}: {os_error_text(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ParameterError(f"{what} {shown(path)} is {_kind(st)}, not a file; name a file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        why = ("not readable (permission denied)" if exc.errno in (errno.EACCES, errno.EPERM)
               else os_error_text(exc))
        raise ParameterError(f"{what} {shown(path)} cannot be read: {why}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{what} {shown(path)} is not UTF-8 text (byte {exc.start}: "
                             f"{exc.reason}); save it as UTF-8") from None


def read_toml(path, what: str) -> dict:
    """Read a TOML file; a missing file is FileNotFoundError, bad TOML a ParameterError.

    ``what`` names the file in messages (e.g. "scenario file").
    """
    import tomllib
    from pathlib import Path

    path = Path(path)
    try:
        return tomllib.loads(read_input_text(path, what))
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc).replace("\n", " ")
        raise ParameterError(f"{what} {str(path)!r} is not valid TOML: {msg}") from None
