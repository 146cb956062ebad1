"""The results store of a sweep: a Zarr (v3) directory written through xarray.

Layout
------
* one dimension per grid axis (file order) plus ``slot`` (0..N), with the grid values and
  the slot numbers as coordinates;
* every per-slot statistic of the engine (``engine.montecarlo.STATS_UNITS``) as a float64
  variable over (axes..., slot), chunked one chunk per grid point × all slots;
* ``done`` (uint8 over the axes, one chunk per point): 1 once the point's data are complete;
* attributes ``uavisac_sweep_spec`` (the canonical spec JSON), ``uavisac_grid_checksum``
  (its SHA-256: the grid's axes and values) and ``uavisac_version``. Every open (``plot``,
  :func:`open_sweep`, a resumed ``sweep``) checks the spec against that checksum and every
  grid coordinate (and ``slot``) against the spec's values (:func:`check_grid`): a removed
  or edited coordinate is refused, naming it.

Writing and crash safety
------------------------
The client process is the only writer; it holds an exclusive ``flock`` on the store
directory while it runs. The store is created complete (metadata and coordinates; data
chunks absent = NaN, ``done`` = 0) by ``Dataset.to_zarr(compute=False)`` in a temporary
sibling directory and renamed into place, so a crash during creation leaves no store. A
finished point's chunks (one per variable) are then written through zarr's array API (chunk
files only: no metadata is rewritten), and only when all of them are written is its
``done`` chunk written. zarr's ``LocalStore``
writes every chunk file to a temporary ``*.partial`` file and renames it (atomic on POSIX),
so a SIGKILL at any moment leaves each chunk either old or new, never torn; a point whose
marker is missing is recomputed on resume, and readers (:func:`open_sweep`) use done points
only. Leftover ``*.partial`` files are removed when a writer opens the store. (The data are
not fsync'ed: the guarantee covers process crashes and kills, not power loss.)
"""

from __future__ import annotations

import contextlib
import difflib
import fcntl
import json
import os
import re
import shutil
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from uavisac.checks import FLAG_DESCRIPTION
from uavisac.sweep.spec import EXTRA_AXES, OBJECTS_STATS, SweepSpec

ATTR_SPEC = "uavisac_sweep_spec"
ATTR_FORMAT = "uavisac_store_format"
#: Layout version (2: per-point checksum and warning flags).
STORE_FORMAT = 2
CHECKSUM = "checksum"
WARNINGS = "warnings"
ATTR_VERSION = "uavisac_version"
ATTR_ENGINE = "uavisac_engine_sources"
#: SHA-256 of the canonical spec JSON (:func:`grid_digest`): the spec attribute is checked
#: against it, and the coordinates against the spec, on every open (:func:`check_grid`).
ATTR_GRID = "uavisac_grid_checksum"
DONE = "done"
_PARTIAL = re.compile(r"\.[0-9a-f]{32}\.partial$")


class SweepStoreError(ValueError):
    """The output store cannot be used (another spec, not a sweep store, in use, ...)."""


class StoreDamage(SweepStoreError):
    """A store whose layout is damaged (a variable missing or unreadable)."""


def _version() -> str:
    from uavisac import __version__

    return __version__


def engine_stamp() -> str:
    """Hash of the sources the compiled engine is made of (kernels, simulation, engine).

    Recorded in the store and compared on resume, and returned by every worker with its
    result: results of different code are never mixed, even within one package version.
    """
    from uavisac.engine import _cache

    return _cache.package_stamp().hex()


def stat_names(objects: bool = False) -> list[str]:
    """Names of the per-slot statistics stored per point (engine ``STATS_UNITS`` order; with
    ``objects``, a sweep with the objects geometry: then ``spec.OBJECTS_STATS``)."""
    from uavisac.engine.montecarlo import STATS_UNITS

    return list(STATS_UNITS) + (list(OBJECTS_STATS) if objects else [])


def _store_has_objects(path: Path) -> bool:
    """True if the store's spec has the objects geometry (its layout has OBJECTS_STATS)."""
    try:
        spec = json.loads(read_attrs(path).get(ATTR_SPEC, "{}"))
    except Exception:  # noqa: BLE001 - not a store: the caller reports it
        return False
    grid = dict((name, values) for name, values in spec.get("grid", ()))
    return "objects" in grid.get("geometry", (spec.get("scenario", {}).get("geometry"),))


def template(spec: SweepSpec):
    """The store's full Dataset: NaN data (dask, never computed), coordinates and attrs."""
    import dask.array as da
    import xarray as xr

    from uavisac.engine.montecarlo import STATS_UNITS

    axes, shape = spec.axes, spec.shape
    n = spec.slots + 1
    coords: dict[str, Any] = {}
    for name, values in spec.grid:
        strings = name in EXTRA_AXES or name in ("layout", "objective")
        coords[name] = np.array(values, dtype=object if strings else None)
    coords["slot"] = np.arange(n)
    # One dask chunk per variable (never computed: creation writes metadata only, and a
    # dask graph of one task per point would cost O(points) time and memory); the Zarr
    # chunks, one per grid point, are set by the encoding (see store_encoding).
    data = {
        name: (axes + ("slot",), da.full(shape + (n,), np.nan, chunks=-1), {"units": unit})
        for name, unit in (STATS_UNITS | (OBJECTS_STATS if spec.has_objects else {})).items()
    }
    data[CHECKSUM] = (axes, da.zeros(shape, dtype=np.uint64, chunks=-1),
                      {"description": "first 8 bytes (big-endian) of the SHA-256 of the "
                                      "point's statistics and warning flags "
                                      "(uavisac.sweep.store.point_digest)"})
    data[WARNINGS] = (axes, da.zeros(shape, dtype=np.uint8, chunks=-1),
                      {"description": FLAG_DESCRIPTION})
    data[DONE] = (axes, da.zeros(shape, dtype=np.uint8, chunks=-1),
                  {"description": "1 when the grid point's statistics are complete"})
    attrs = {
        ATTR_FORMAT: STORE_FORMAT,
        ATTR_SPEC: spec.canonical_json(),
        ATTR_VERSION: _version(),
        ATTR_ENGINE: engine_stamp(),
        ATTR_GRID: grid_digest(spec.canonical_json()),
        "description": "uavisac parameter sweep: per-slot Monte Carlo statistics per grid "
                       "point; use only points with done == 1 (uavisac.sweep.open_sweep)",
        "seeds": "every grid point uses the spec seed (common random numbers)",
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def store_encoding(ds, spec: SweepSpec) -> dict:
    """Zarr chunks of the store: one chunk per grid point (all slots) for every variable."""
    point = (1,) * len(spec.axes)
    return {name: {"chunks": point + ((spec.slots + 1,) if "slot" in ds[name].dims else ())}
            for name in ds.data_vars}


def read_attrs(path: Path) -> dict[str, Any]:
    """Root attributes of the store at ``path`` (refuses a directory that is not one, and a
    store whose spec attribute is not a JSON object)."""
    import zarr

    try:
        group = zarr.open_group(str(path), mode="r")
        attrs = dict(group.attrs)
    except Exception:  # noqa: BLE001 - any failure means "not a sweep store"
        attrs = {}
    if ATTR_SPEC not in attrs:
        raise SweepStoreError(f"{str(path)!r} is not a uavisac sweep store (a directory made "
                              "by `uavisac sweep`)")
    try:
        spec = json.loads(attrs[ATTR_SPEC])
    except (TypeError, ValueError):
        spec = None
    if not isinstance(spec, dict) or not isinstance(spec.get("grid"), list):
        raise StoreDamage(f"store {str(path)!r} is damaged: its attribute {ATTR_SPEC!r} is "
                          "not the JSON of a sweep spec; re-create it with `uavisac sweep "
                          "SPEC --out STORE --overwrite`")
    return attrs


def _spec_difference(old_json: str, new_json: str) -> str:
    old, new = json.loads(old_json), json.loads(new_json)
    keys = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
    parts = []
    for k in keys:
        if k in ("base_params", "scenario") and isinstance(old.get(k), dict):
            sub = [s for s in sorted(set(old[k]) | set(new.get(k, {})))
                   if old[k].get(s) != new.get(k, {}).get(s)]
            parts.append(f"{k}: {', '.join(sub)}")
        elif k == "grid":
            og, ng = dict(map(tuple, old.get(k, []))), dict(map(tuple, new.get(k, [])))
            sub = [a for a in list(og) + [a for a in ng if a not in og]
                   if og.get(a) != ng.get(a)]
            parts.append(f"grid: {', '.join(sub) or 'axis order'}")
        else:
            parts.append(k)
    return "; ".join(parts)


def _lock(path: Path) -> int:
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise SweepStoreError(f"store {str(path)!r} is in use by another uavisac sweep; "
                              "wait for it to finish or choose another --out") from None
    return fd


def _clean_partials(path: Path) -> int:
    n = 0
    for root, _, files in os.walk(path):
        for f in files:
            if _PARTIAL.search(f):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(os.path.join(root, f))
                    n += 1
    return n


def _create(path: Path, spec: SweepSpec) -> Path:
    """Write the full store into a temporary sibling; return the temporary path."""
    tmp = path.parent / f".{path.name}.creating-{uuid.uuid4().hex}"
    try:
        ds = template(spec)
        ds.to_zarr(str(tmp), mode="w-", compute=False, zarr_format=3, consolidated=False,
                   encoding=store_encoding(ds, spec), safe_chunks=False)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp


def _remove_leftovers(path: Path) -> None:
    pattern = re.compile(rf"^\.{re.escape(path.name)}\.(creating|old)-[0-9a-f]{{32}}$")
    for p in path.parent.iterdir() if path.parent.is_dir() else ():
        if pattern.match(p.name):
            shutil.rmtree(p, ignore_errors=True)


class StoreWriter:
    """Exclusive writer of a sweep store (see the module docstring). Use as a context."""

    def __init__(self, path: Path, spec: SweepSpec, fd: int, created: bool):
        self.path = Path(path)
        self.spec = spec
        self.created = created
        self._fd = fd
        self._axes = spec.axes
        self.engine = read_attrs(self.path).get(ATTR_ENGINE)
        self._arrays: dict[str, Any] | None = None

    def __enter__(self) -> StoreWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)  # releases the flock
            self._fd = -1

    def done_mask(self) -> np.ndarray:
        """Boolean array over the grid: True where the point is complete."""
        return done_mask(self.path)

    def write_point(self, indices: tuple[int, ...], names: list[str], data: np.ndarray,
                    flags: int = 0) -> None:
        """Write one point's statistics (len(names), slots + 1), flags, checksum, marker.

        The chunks go straight through zarr's array API on arrays opened once (the
        Dataset's layout was fixed by xarray at creation): a quarter of the client CPU
        time of two ``Dataset.to_zarr(region=...)`` calls, which matters when the client
        shares the cores with the workers. The checksum (:func:`point_digest`) is written
        after the data and the warning flags, the ``done`` marker last.
        """
        if self._arrays is None:
            import zarr

            group = zarr.open_group(str(self.path), mode="r+")
            self._arrays = {name: group[name]
                            for name in stat_names(self.spec.has_objects) + POINT_VARS}
        if list(names) != stat_names(self.spec.has_objects):
            raise SweepStoreError("a worker returned statistics that do not match this "
                                  "version's store layout (mixed uavisac versions?)")
        idx = tuple(int(i) for i in indices)
        data = np.asarray(data, dtype=np.float64)
        for j, name in enumerate(names):
            self._arrays[name][idx + (slice(None),)] = data[j]
        self._arrays[WARNINGS][idx] = np.uint8(flags)
        self._arrays[CHECKSUM][idx] = point_digest(data, flags)
        self._arrays[DONE][idx] = 1  # only after every data chunk is in place

    def unmark(self, indices: tuple[int, ...]) -> None:
        """Mark a point not done (its data will be recomputed and rewritten)."""
        import zarr

        zarr.open_array(str(self.path / DONE), mode="r+")[tuple(int(i) for i in indices)] = 0


#: Per-point variables besides the statistics, in the order they are written.
POINT_VARS = [WARNINGS, CHECKSUM, DONE]


def point_digest(data: np.ndarray, flags: int = 0) -> np.uint64:
    """Checksum of one point: the first 8 bytes of SHA-256 over its statistics and flags.

    ``data`` is (len(stat_names()), slots + 1) float64 in :func:`stat_names` order.
    """
    import hashlib

    h = hashlib.sha256(np.ascontiguousarray(data, dtype="<f8").tobytes())
    h.update(bytes([int(flags) & 0xFF]))
    return np.uint64(int.from_bytes(h.digest()[:8], "big"))


def grid_digest(spec_json: str) -> str:
    """Checksum of a store's spec (hex SHA-256 of its canonical JSON, which holds the grid's
    axes and values; the coordinates must equal them, :func:`check_grid`)."""
    import hashlib

    return hashlib.sha256(spec_json.encode("utf-8")).hexdigest()


def check_grid(path: Path, attrs: dict) -> None:
    """Refuse a store whose spec attribute or grid coordinates were altered.

    The spec attribute must match the store's grid checksum (:data:`ATTR_GRID`; stores made
    before it was recorded have none, and only their coordinates are checked), every grid
    axis of the spec must be a coordinate array holding exactly the spec's values, and
    ``slot`` must be 0..N. Reads only the coordinates (small).

    Raises
    ------
    StoreDamage
        Naming the first thing that differs.
    """
    import zarr

    where = f"store {str(path)!r}"
    tail = "; the store cannot be trusted (run its sweep again with --overwrite)"
    spec_json = attrs[ATTR_SPEC]
    if ATTR_GRID in attrs and attrs[ATTR_GRID] != grid_digest(str(spec_json)):
        raise StoreDamage(f"{where}: the spec attribute {ATTR_SPEC!r} does not match the "
                          f"store's grid checksum (edited after the sweep){tail}")
    try:
        spec = json.loads(spec_json)
        expected = [(str(name), list(values)) for name, values in spec["grid"]]
        expected.append(("slot", list(range(int(spec["slots"]) + 1))))
    except (TypeError, ValueError, KeyError) as exc:
        raise StoreDamage(f"{where}: the spec attribute {ATTR_SPEC!r} is not a sweep spec "
                          f"({type(exc).__name__}){tail}") from None
    for name, values in expected:
        try:
            stored = zarr.open_array(str(Path(path) / name), mode="r")[...]
            stored = [v.item() if hasattr(v, "item") else v for v in np.asarray(stored)]
        except Exception:  # noqa: BLE001 - removed, truncated or undecodable
            raise StoreDamage(f"{where}: the coordinate {name!r} of the grid is missing or "
                              f"unreadable{tail}") from None
        if stored != values:
            diff = next((i for i, (a, b) in enumerate(zip(stored, values, strict=False))
                         if a != b), min(len(stored), len(values)))
            got = stored[diff] if diff < len(stored) else "nothing"
            want = values[diff] if diff < len(values) else "nothing"
            raise StoreDamage(
                f"{where}: the coordinate {name!r} differs from the spec's grid (value "
                f"{diff}: stored {got!r}, spec {want!r}; {len(stored)} stored values, "
                f"{len(values)} in the spec){tail}")


def _open_arrays(path: Path) -> dict[str, Any]:
    """Every array of the store layout, opened; StoreDamage naming the first that fails."""
    import zarr

    out = {}
    for name in stat_names(_store_has_objects(path)) + POINT_VARS:
        try:
            out[name] = zarr.open_array(str(Path(path) / name), mode="r")
        except Exception as exc:  # noqa: BLE001 - missing, truncated or altered metadata
            why = " ".join(str(exc).split())[:100]
            raise StoreDamage(
                f"store {str(path)!r} is damaged: variable {name!r} cannot be opened "
                f"({type(exc).__name__}: {why}); use --overwrite to start afresh") from None
    return out


def damaged_points(path: Path) -> list[tuple[int, ...]]:
    """Grid indices of the done points whose data do not match their checksum.

    A missing or altered chunk (read back as NaN, as other values or not decodable) is a
    mismatch. Reads every done point once.

    Raises
    ------
    StoreDamage
        If a variable of the layout cannot be opened.
    """
    arrays = _open_arrays(path)
    ndim = arrays[DONE].ndim
    try:
        done = np.asarray(arrays[DONE][...]) == 1
    except Exception:  # noqa: BLE001 - an undecodable marker chunk: check per point
        done = _read_per_point(arrays[DONE], ndim, 0) == 1
    idx = [tuple(int(i) for i in ix) for ix in np.argwhere(done)]
    if not idx:
        return []
    names = stat_names(_store_has_objects(path))
    full = {}
    for name in names + [WARNINGS, CHECKSUM]:
        a = arrays[name]
        try:
            full[name] = np.asarray(a[...])
        except Exception:  # noqa: BLE001 - some chunk undecodable: read point by point
            full[name] = _read_per_point(a, ndim, np.nan if name in names else 0)
    bad = []
    for ix in idx:
        data = np.stack([full[n][ix] for n in names])
        flags = int(full[WARNINGS][ix])
        if point_digest(data, flags) != np.uint64(full[CHECKSUM][ix]):
            bad.append(ix)
    return bad


def _read_per_point(array, point_dims: int, fill) -> np.ndarray:
    """``array`` read one grid point (chunk) at a time; undecodable chunks left at ``fill``."""
    out = np.full(array.shape, fill, dtype=array.dtype)
    for ix in np.ndindex(*array.shape[:point_dims]):
        try:
            out[ix] = array[ix]
        except Exception:  # noqa: BLE001 - an undecodable chunk
            pass
    return out


def check_store(path: Path, spec: SweepSpec, overwrite: bool = False) -> str:
    """What :func:`open_writer` would do with ``path``: ``"new"``, ``"resume"``, ``"replace"``.

    Changes nothing on disk.

    Raises
    ------
    SweepStoreError
        If ``path`` is not a sweep store, or was made with another spec, another uavisac
        version or other engine sources (without ``overwrite``).
    """
    path = Path(path)
    if not path.exists() or (path.is_dir() and not any(path.iterdir())):
        return "new"
    if not path.is_dir():
        raise SweepStoreError(f"{str(path)!r} exists and is not a uavisac sweep store; "
                              "choose another --out")
    try:
        attrs = read_attrs(path)
    except StoreDamage:
        if not overwrite:
            raise
        attrs = {}
    except SweepStoreError as exc:
        raise SweepStoreError(f"{exc}; choose another --out") from None
    os.close(_lock(path))  # refuse a store in use before anything else happens
    if overwrite:
        return "replace"
    if attrs.get(ATTR_FORMAT) != STORE_FORMAT:
        raise SweepStoreError(
            f"store {str(path)!r} has the layout of an older uavisac (no per-point "
            "checksums); use --overwrite to start afresh or choose another --out")
    new_json = spec.canonical_json()
    same_spec = attrs[ATTR_SPEC] == new_json
    same_code = (attrs.get(ATTR_VERSION) == _version()
                 and attrs.get(ATTR_ENGINE) == engine_stamp())
    if same_spec and same_code:
        _open_arrays(path)  # a store with a damaged layout cannot be resumed
        check_grid(path, attrs)  # nor one whose grid's coordinates were altered
        return "resume"
    if same_spec and attrs.get(ATTR_VERSION) != _version():
        why = f"uavisac {attrs.get(ATTR_VERSION)} (this is {_version()})"
    elif same_spec:
        why = ("other engine sources (the model, design, simulation or engine code changed "
               "since)")
    else:
        why = f"a different spec (differs in {_spec_difference(attrs[ATTR_SPEC], new_json)})"
    raise SweepStoreError(
        f"store {str(path)!r} was made with {why}; refusing to mix results — use "
        "--overwrite to start afresh or choose another --out")


def open_writer(path: Path, spec: SweepSpec, overwrite: bool = False) -> StoreWriter:
    """Create, resume or (with ``overwrite``) replace the store at ``path`` for ``spec``.

    Raises
    ------
    SweepStoreError
        As :func:`check_store`, and if the store is in use by another writer.
    """
    path = Path(path)
    action = check_store(path, spec, overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    if action == "resume":
        fd = _lock(path)
        _clean_partials(path)
        return StoreWriter(path, spec, fd, created=False)
    if action == "replace":
        old_fd = _lock(path)
        try:
            _remove_leftovers(path)
            tmp = _create(path, spec)
            trash = path.parent / f".{path.name}.old-{uuid.uuid4().hex}"
            os.rename(path, trash)
            os.rename(tmp, path)
            fd = _lock(path)
        finally:
            os.close(old_fd)
        shutil.rmtree(trash, ignore_errors=True)
        return StoreWriter(path, spec, fd, created=True)
    if path.is_dir():
        path.rmdir()  # empty
    _remove_leftovers(path)
    tmp = _create(path, spec)
    try:
        os.rename(tmp, path)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        raise SweepStoreError(f"could not create the store {str(path)!r} (created by "
                              "another process meanwhile?)") from None
    return StoreWriter(path, spec, _lock(path), created=True)


def done_mask(path: Path) -> np.ndarray:
    """Boolean array over the grid of the store at ``path``: True where a point is done."""
    import zarr

    return np.asarray(zarr.open_array(str(Path(path) / DONE), mode="r")[...]) == 1


def open_sweep(path: Path, verify: bool = True):
    """Open a sweep store for reading: statistics of points not done are NaN.

    Parameters
    ----------
    path : Path
    verify : bool
        Check every done point against its checksum first (:func:`damaged_points`).

    Returns
    -------
    xarray.Dataset
        Lazy (dask) dataset with the grid axes and ``slot``; ``done`` is a boolean variable,
        ``warnings`` the per-point divergence flags (``uavisac.checks.FLAG_DESCRIPTION``);
        ``attrs["uavisac_sweep_spec"]`` holds the canonical spec JSON.

    Raises
    ------
    SweepStoreError
        For a path that is not a sweep store, a damaged layout, an altered spec attribute
        or grid coordinate (:func:`check_grid`), or (``verify``) a done point whose data do
        not match its checksum (the message names the point).
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"sweep store {str(path)!r} not found")
    attrs = read_attrs(path)
    check_grid(path, attrs)
    if verify:
        bad = damaged_points(path)
        if bad:
            more = f" and {len(bad) - 1} more" if len(bad) > 1 else ""
            raise SweepStoreError(
                f"store {str(path)!r}: grid point {point_label(attrs, bad[0])}{more} is "
                "damaged (data do not match the checksum); run the same `uavisac sweep` "
                "again to recompute it")
    try:
        ds = xr.open_zarr(str(path), consolidated=False)
    except Exception as exc:  # noqa: BLE001 - damaged metadata found by xarray
        raise StoreDamage(f"store {str(path)!r} is damaged ({type(exc).__name__}: "
                          f"{' '.join(str(exc).split())[:100]})") from None
    done = ds[DONE] == 1
    names = [n for n in stat_names() if n in ds] + [
        n for n in ds.data_vars if n not in stat_names() and n not in (DONE, CHECKSUM)]
    out = ds[names].where(done)
    out[DONE] = done
    out.attrs = dict(ds.attrs)
    return out


def point_label(attrs: dict, indices: tuple[int, ...]) -> str:
    """``name=value, ...`` of the grid point at ``indices`` (from the stored spec)."""
    grid = json.loads(attrs[ATTR_SPEC])["grid"]
    return ", ".join(f"{name}={values[i]:g}" if isinstance(values[i], float)
                     else f"{name}={values[i]}" for (name, values), i in zip(grid, indices,
                                                                            strict=True))


def suggest(name: str, known: list[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known``, or empty."""
    close = difflib.get_close_matches(name, known, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""
