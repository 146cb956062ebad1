"""Running a sweep on Dask: local worker processes by default, or an existing scheduler.

:func:`run_sweep` opens (creates, resumes or replaces) the store, submits one task per grid
point that is not done yet, and writes each result as it arrives (the client is the only
writer; see :mod:`uavisac.sweep.store`). The stored data do not depend on the number of
workers, on the order in which points finish or on interruptions: every point is an
independent, deterministic Monte Carlo run (the engine is bit-identical whatever its
threads and chunks).
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import os
import time
import uuid
from collections.abc import Callable
from pathlib import Path

from uavisac.params import ParameterError
from uavisac.sweep.spec import OBJECTS_STATS, SweepSpec
from uavisac.sweep.store import check_store, done_mask, open_writer

#: Seconds to wait for a first worker on an external scheduler.
WAIT_FOR_WORKERS_S = 60.0
#: Seconds to wait for the connection to an external scheduler.
CONNECT_TIMEOUT_S = 10.0


class SweepRunError(RuntimeError):
    """A grid point failed on a worker, or the cluster could not be used."""


@dataclasses.dataclass(frozen=True)
class SweepReport:
    """What a run of :func:`run_sweep` did.

    Attributes
    ----------
    store : Path
    total : int
        Grid points of the spec.
    already_done : int
        Points found complete in the store at the start (resumed).
    computed : int
        Points computed and written by this run.
    trial_steps : int
        Trial-steps computed by this run.
    wall_s : float
        Wall time of the run (cluster start included).
    compute_s : float
        Time from the first submission to the last write (cluster start excluded).
    workers : int
        Workers of the cluster (0 if nothing had to be computed).
    """

    store: Path
    total: int
    already_done: int
    computed: int
    trial_steps: int
    wall_s: float
    compute_s: float
    workers: int


#: progress(points_done, points_total, trial_steps_done_this_run, seconds_since_start)
ProgressFn = Callable[[int, int, int, float], None]


def default_workers() -> int:
    """Local workers by default: the cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


#: Estimates at or above these are told before a sweep starts (s, bytes).
NOTE_S = 600.0
NOTE_BYTES = 2**30


@dataclasses.dataclass(frozen=True)
class SweepEstimate:
    """Estimated cost of the points of a sweep that are still to compute.

    Attributes
    ----------
    points : int
        Points to compute (not done in the store yet).
    trial_steps : int
        Their trial-steps.
    seconds : float
        Estimated duration, s (:func:`uavisac.checks.estimate_seconds`: the declared engine
        rate per worker plus the client's time per point).
    store_bytes : int
        Estimated disk space of their chunk files, bytes (:func:`point_store_bytes`).
    """

    points: int
    trial_steps: int
    seconds: float
    store_bytes: int

    def note(self, workers: int | str) -> str:
        """One line with the estimate (``workers``: their number, or a word)."""
        from uavisac import checks

        return (f"note: this sweep has {self.points} points to compute "
                f"({float(self.trial_steps):.3g} trial-steps); it will take about "
                f"{checks._duration(self.seconds)} on {workers} "
                f"worker{'' if workers == 1 else 's'} (at "
                f"{checks.ENGINE_STEPS_PER_S_PER_CORE:.2g} trial-steps/s per worker and "
                f"{checks.SWEEP_POINT_S:g} s per point) and about "
                f"{_size(self.store_bytes)} of disk in the store (interrupt with Ctrl-C; it "
                "resumes where it stopped)")


def point_store_bytes(spec: SweepSpec, block: int = 4096) -> int:
    """Disk space of one grid point in the store, bytes: a chunk file per statistic (one
    directory entry per point with the file; 8 bytes per slot, uncompressed) and three
    small per-point files (checksum, warnings, done), each rounded up to ``block`` (the
    file system's allocation unit). Measured: 207 kB per point at 3 slots, 305 kB at 600
    (4 kB blocks); this estimate: 213 kB and 307 kB."""
    from uavisac.sweep.store import POINT_VARS, stat_names

    data = 8 * (spec.slots + 1) + 64  # + the chunk's header
    per_stat = block + block * -(-data // block)  # its directory and the file
    return len(stat_names(spec.has_objects)) * per_stat + len(POINT_VARS) * block


def estimate_sweep(spec: SweepSpec, store: Path, workers: int, overwrite: bool = False
                   ) -> SweepEstimate:
    """Estimated time and disk of the points of ``spec`` that ``store`` lacks (all of them
    for a new store or with ``overwrite``)."""
    from uavisac import checks

    todo = spec.n_points
    if not overwrite:
        with contextlib.suppress(Exception):  # no store, or not this spec's: all points
            if check_store(store, spec) == "resume":
                todo = int((~done_mask(store)).sum())
    steps = checks.check_run_size(spec.trials, spec.slots, "this sweep", todo)
    seconds = checks.estimate_seconds(steps, checks.ENGINE_STEPS_PER_S_PER_CORE
                                      * max(1, int(workers)), todo)
    block = _block_size(Path(store))
    return SweepEstimate(todo, steps, seconds, todo * point_store_bytes(spec, block))


def _existing_parent(path: Path) -> Path:
    path = Path(path).absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _block_size(store: Path) -> int:
    try:
        return max(512, int(os.statvfs(_existing_parent(store)).f_frsize))
    except (OSError, AttributeError):  # pragma: no cover - not POSIX
        return 4096


def check_disk(estimate: SweepEstimate, store: Path) -> None:
    """Refuse (ParameterError) a sweep whose store cannot fit on the free disk space of the
    store's file system (``shutil.disk_usage`` of its first existing parent)."""
    import shutil

    where = _existing_parent(Path(store))
    try:
        free = shutil.disk_usage(where).free
    except OSError:
        return
    if estimate.store_bytes > free:
        raise ParameterError(
            f"this sweep needs about {_size(estimate.store_bytes)} of disk for "
            f"{estimate.points} points in --out {str(store)!r}, more than the "
            f"{_size(free)} free on its file system ({str(where)!r}); free space, choose "
            "another --out or split the sweep")


def _size(n: float) -> str:
    for unit, k in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{int(n)} bytes"


def local_cluster(workers: int):
    """A LocalCluster of ``workers`` processes with one thread each.

    Each task runs numba on one thread (``run_montecarlo(threads=1)``), so N workers use N
    cores. (Setting ``NUMBA_NUM_THREADS`` through the nanny's ``env`` is not used: it is
    applied after the worker process has imported numba, and numba then refuses to compile
    — "Cannot set NUMBA_NUM_THREADS to a different value once the threads have been
    launched".)
    """
    import logging

    import dask
    from distributed import LocalCluster

    # The scheduler and the nannies live in this (the client's) process, which shares the
    # cores with the workers: keep the cluster's own CPU use low. No work stealing (tasks
    # wait on the scheduler and go to idle one-thread workers anyway), no statistical
    # profiler in the workers (it samples every 10 ms), a slower event-loop tick and system
    # monitor: idle, the cluster then uses ~1 % of a core instead of ~9 %. A worker gets
    # its next point only when it is idle (saturation 1.0, not 1.1 which sends two per
    # one-thread worker), so the last points go to whichever worker is free.
    # No dashboard; the scheduler's HTTP endpoints on a free local port (not 8787). Worker
    # logs below CRITICAL stay off the terminal (a heartbeat to a scheduler that stopped
    # first on Ctrl-C logs an ERROR with a traceback).
    with dask.config.set({"distributed.scheduler.work-stealing": False,
                          "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.profile.enabled": False,
                          "distributed.admin.tick.interval": "500ms",
                          "distributed.admin.system-monitor.interval": "2s",
                          "distributed.admin.system-monitor.gil.enabled": False}):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address=None,
                            scheduler_kwargs={"dashboard": False,
                                              "dashboard_address": "127.0.0.1:0"},
                            silence_logs=logging.CRITICAL)


@contextlib.contextmanager
def _quiet_distributed():
    """Keep distributed's logs (cluster start and close, and the ERROR lines with tracebacks
    that workers print when the scheduler goes away first, e.g. on Ctrl-C) off the terminal.
    Failures of the work itself reach the client as exceptions of its futures (one line)."""
    import logging

    logger = logging.getLogger("distributed")
    old = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        logger.setLevel(old)


def _payload(spec: SweepSpec, index: int) -> dict:
    p = spec.point(index)
    return {"index": index, "params": p.params.to_dict(),
            "scenario": dataclasses.asdict(p.scenario), "policy": p.policy,
            "alpha": p.alpha, "trials": spec.trials, "seed": spec.seed,
            "objects_stats": spec.has_objects}


def run_sweep(spec: SweepSpec, store: Path, *, workers: int | None = None,
              scheduler: str | None = None, overwrite: bool = False,
              progress: ProgressFn | None = None, client=None,
              notify: Callable[[str], None] | None = None) -> SweepReport:
    """Compute every grid point of ``spec`` that ``store`` lacks and write it there.

    Parameters
    ----------
    spec : SweepSpec
        The validated sweep (:func:`uavisac.sweep.load_spec`).
    store : Path
        Zarr directory: created if absent, resumed if made with the same spec, refused if
        made with another (unless ``overwrite``).
    workers : int, optional
        Local worker processes (default: the number of cores). Not with ``scheduler``.
    scheduler : str, optional
        Address of an existing Dask distributed scheduler (``tcp://host:port``).
    overwrite : bool
        Replace an existing store (also one made with another spec).
    progress : callable, optional
        ``progress(done, total, trial_steps, seconds)`` after each written point (and once
        at the start).
    client : distributed.Client, optional
        Use this client (and its cluster) instead of ``workers`` / ``scheduler``; it is
        left open.
    notify : callable(str), optional
        Receives one line per event worth telling: a damaged point found on resume (it is
        recomputed), a point whose filter diverged (its warnings).

    Raises
    ------
    ParameterError
        For an invalid ``workers``.
    SweepStoreError
        For a store that cannot be used (see :func:`uavisac.sweep.store.open_writer`).
    SweepRunError
        If a point fails or the scheduler cannot be reached.
    """
    t_start = time.perf_counter()
    if client is not None and (workers is not None or scheduler is not None):
        raise ParameterError("give a client, or workers / scheduler, not both")
    if workers is not None:
        if scheduler is not None:
            raise ParameterError("--workers sets the size of the local cluster; with "
                                 "--scheduler the existing cluster's workers are used")
        cores = default_workers()
        if (isinstance(workers, bool) or not isinstance(workers, int)
                or not 1 <= workers <= cores):
            raise ParameterError(
                f"workers={workers!r} is not allowed; allowed: an integer in [1, {cores}] "
                f"(the cores available here; more workers than cores only slow the sweep "
                "down — use --scheduler for a cluster)")
    if scheduler is not None:
        check_scheduler_address(scheduler)
    import numpy as np

    note = notify if notify is not None else (lambda text: None)
    total = spec.n_points
    action = check_store(store, spec, overwrite)  # refuse a bad store before connecting
    if action == "resume":
        damaged = _repair(store, note)
        if not damaged and bool(done_mask(store).all()):
            if progress is not None:
                progress(total, total, 0, 0.0)
            return SweepReport(Path(store), total, total, 0, 0,
                               time.perf_counter() - t_start, 0.0, 0)
    from distributed import Client, as_completed

    with contextlib.ExitStack() as stack:
        if client is None:
            stack.enter_context(_quiet_distributed())
            if scheduler is None:
                with _sigint_ignored():  # the workers inherit it: Ctrl-C stops the client
                    cluster = stack.enter_context(local_cluster(workers or default_workers()))
                client = stack.enter_context(Client(cluster))
            else:
                client = stack.enter_context(_connect(Client, scheduler))
        writer = stack.enter_context(open_writer(store, spec, overwrite=overwrite))
        if not writer.created:
            _repair(store, note, writer)
        done = writer.done_mask().reshape(-1)
        already = int(done.sum())
        pending = [int(i) for i in np.flatnonzero(~done)]
        if progress is not None:
            progress(already, total, 0, 0.0)
        n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
        return _compute(spec, writer, client, as_completed, pending, already, total,
                        progress, t_start, n_workers, note)


def _connect(Client, scheduler: str):
    """A client of the scheduler at ``scheduler`` with at least one worker."""
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S:g}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepRunError(f"could not connect to the Dask scheduler at {scheduler!r}: "
                            f"{exc}".replace("\n", " ")) from None
    try:
        client.wait_for_workers(1, timeout=WAIT_FOR_WORKERS_S)
    except TimeoutError:
        client.close()
        raise SweepRunError(f"no Dask worker joined the scheduler at {scheduler!r} within "
                            f"{WAIT_FOR_WORKERS_S:g} s") from None
    return client


def _compute(spec, writer, client, as_completed, pending, already, total, progress, t_start,
             n_workers, note) -> SweepReport:
    from uavisac import checks
    from uavisac.engine.montecarlo import nees_dof
    from uavisac.sweep.worker import point_task

    token = uuid.uuid4().hex[:12]
    t0 = time.perf_counter()
    # A bounded window of submitted points (memory does not grow with the grid): a few per
    # worker, so that no worker waits for the client.
    window = max(4, 4 * max(1, n_workers))
    todo = iter(pending)
    futures: dict = {}

    def submit(n):
        for i in itertools.islice(todo, n):
            f = client.submit(point_task, _payload(spec, i), key=f"uavisac-sweep-{token}-{i}",
                              pure=False)
            futures[f.key] = f
            yield f

    queue = as_completed(list(submit(window)))
    steps = 0
    n_done = 0
    try:
        for fut in queue:
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - reported with the point
                point = spec.point(int(fut.key.rsplit("-", 1)[1]))
                msg = f"{type(exc).__name__}: {exc}".replace("\n", " ")
                raise SweepRunError(f"grid point {point.label()} failed: {msg}") from None
            point = spec.point(res["index"])
            if res.get("engine") != writer.engine:
                raise SweepRunError(
                    f"a worker runs other uavisac engine sources than this store was made "
                    f"with (grid point {point.label()}); restart the workers with the same "
                    "installation, or --overwrite")
            stats = {k: v for k, v in zip(res["names"], res["data"], strict=True)
                     if k not in OBJECTS_STATS}  # NaN on points of another geometry
            health = checks.assess_montecarlo_stats(stats, spec.trials,
                                                    nees_dof(point.scenario.geometry),
                                                    point.params.max_speed_mps,
                                                    scenario=point.scenario)
            if not health.ok:
                raise SweepRunError(f"grid point {point.label()}: the statistics are not "
                                    f"finite ({health.nonfinite[0]}); the point is not marked "
                                    "done")
            for w in health.warnings:
                note(f"warning: grid point {point.label()}: {w}")
            writer.write_point(point.indices, res["names"], res["data"], health.flags)
            fut.release()
            futures.pop(fut.key, None)
            for f in submit(1):
                queue.add(f)
            steps += int(res["trial_steps"])
            n_done += 1
            if progress is not None:
                progress(already + n_done, total, steps, time.perf_counter() - t0)
    finally:
        for f in futures.values():
            if not f.done():
                f.cancel()
    end = time.perf_counter()
    return SweepReport(writer.path, total, already, n_done, steps, end - t_start, end - t0,
                       n_workers)


def _repair(store: Path, note, writer=None) -> list:
    """Done points whose data fail their checksum.

    Without ``writer`` each is told to ``note`` (before the cluster starts); with it (under
    the store's lock) each is marked not done, to be recomputed.
    """
    from uavisac.sweep.store import damaged_points, point_label, read_attrs

    bad = damaged_points(store)
    if bad and writer is None:
        attrs = read_attrs(store)
        for ix in bad:
            note(f"grid point {point_label(attrs, ix)}: stored data damaged (checksum "
                 "mismatch); recomputing it")
    elif writer is not None:
        for ix in bad:
            writer.unmark(ix)
    return bad


def check_scheduler_address(address: str) -> None:
    """Refuse (ParameterError) a ``--scheduler`` that is not ``[protocol://]host:port``."""
    import re

    if not isinstance(address, str) or not re.fullmatch(
            r"((tcp|tls|ws|wss|ucx|inproc)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):\d{1,5}",
            address.strip()):
        raise ParameterError(f"--scheduler {address!r} is not a scheduler address; allowed: "
                             "[tcp://]host:port, e.g. tcp://10.0.0.5:8786")


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while the local worker processes start (they inherit it).

    A Ctrl-C in a terminal goes to the whole process group; the workers then keep quiet
    (no tracebacks) and the client alone stops, cancels the points and closes the cluster.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
