"""Monte Carlo engine: the closed loop over many trials at once, with streamed statistics.

Every trial runs exactly the slot kernels of :mod:`uavisac.simulation.closed_loop`
(:func:`init_trial`, :func:`closed_loop_slot`) with its own counter-based random stream
(``trial_key(run_key(seed), trial)``), so trial ``i`` of a run reproduces
``simulate(params, scenario, policy, alpha, seed=seed, trial=i)``.

Parallel loop and deterministic reduction
-----------------------------------------
Trials are grouped in fixed blocks of :data:`BLOCK` consecutive trial indices. A numba
``prange`` loop runs the blocks of a chunk in parallel; inside a block the trials are run
in index order and their per-slot quantities are added to the block's partial sums
(shape (slots + 1, N_ACC)). After a chunk the block sums are added to the run totals in
block order. Chunks start at multiples of BLOCK, so the totals — and every statistic — are
bit-identical whatever the number of threads or the chunk size.

Memory is O(chunk × slots) for the block sums, O(slots) for the totals and
O(traced trials × slots) for full traces: no array grows with trials × slots.

Statistics per slot n over the T trials (``MonteCarloResult.stats``): RMSEs of the
relative position and velocity estimates, mean errors, mean ``|x_n|`` and elevation, mean
predicted and actual PCRBs, mean filter MSEs, mean NEES with its two-sided 95 % band
(T·mean ~ χ²(2T) for a consistent 2-dof filter: band = χ²_{2T}.ppf([0.025, 0.975]) / T),
the QoS-violation rate (rate_bps_hz < γ_C) and the QoS-infeasible rate (qos_ok = 0), the
mean rate and the mean design iterations. Slot 0 holds the prior (no design: its predicted
PCRBs are NaN).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numba
import numpy as np

from uavisac.engine import _cache
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.geometry import (  # noqa: F401 (re-exported)
    A_ABS_REL_POS,
    A_COV_POS,
    A_COV_VEL,
    A_ELEV,
    A_ERR_POS,
    A_ERR_VEL,
    A_ITERS,
    A_NEES,
    A_OUTRUN,
    A_PCRB_POS_ACT,
    A_PCRB_POS_PRED,
    A_PCRB_VEL_ACT,
    A_PCRB_VEL_PRED,
    A_PCRB_W_ACT,
    A_PCRB_W_PRED,
    A_PROJECTED,
    A_QOS_INF,
    A_QOS_VIOL,
    A_RATE,
    A_SE_POS,
    A_SE_VEL,
    A_TR_MP,
    ACC_FIELDS,
    N_ACC,
    get_geometry,
)
from uavisac.simulation.geometry import line_accumulate as _accumulate  # noqa: F401
from uavisac.simulation.geometry import plane_accumulate as _accumulate_plane  # noqa: F401
from uavisac.simulation.random import trial_key
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.schema import STATS, trace_schema

_cache.install()

#: Trials per reduction block (the unit of the deterministic reduction).
BLOCK = 64
#: Target trial-steps per chunk (progress granularity, ~0.1–1 s).
CHUNK_STEPS = 2_000_000
#: Upper bound on the bytes of the per-chunk block sums.
CHUNK_BYTES = 32 * 2**20

#: Columns of ``stats.csv`` / variables of ``stats.nc`` (besides the ``slot`` coordinate),
#: from the declared schema :data:`uavisac.simulation.schema.STATS`.
STATS_UNITS = STATS.units


#: LLVM fast-math flags of the trial loop: only 'contract' (fused multiply-add). Fuller sets
#: ('reassoc', 'arcp', 'nsz') were ~13 % faster but the freshly compiled loop and the same
#: loop loaded from numba's on-disk cache then differed in the last bits, breaking "same
#: seed, same result, bit for bit" across processes; 'nnan'/'ninf' would break NaN (missing
#: data) and +inf (singular bounds) handling. With 'contract' a fresh compile and a cache
#: load agree bit for bit, and the engine stays within 1e-9 of the single-trial simulator.
#: Where LLVM fuses depends on the compiled loop, so two loops doing the same arithmetic
#: (the objects geometry with one object and the plane's) agree to rounding only; the
#: environment variable ``UAVISAC_NO_CONTRACT=1`` (read at import; use a fresh
#: ``NUMBA_CACHE_DIR``) compiles without fusion, where they agree bit for bit (tested).
FASTMATH = set() if os.environ.get("UAVISAC_NO_CONTRACT") == "1" else {"contract"}


def _trial_loop(name, geom, kernel, new_work, n_state):
    """The engine's chunk loop for one geometry and policy, compiled on its own (``name``).

    The loop is written once; each (geometry, policy) gets its own compiled function with the
    geometry's init, slot and accumulator kernels and the policy kernel inlined: no branch
    on the geometry or the policy sits in the trial loop, and a run compiles only what it
    uses. ``new_work()`` makes the policy's scratch memory once per block of trials (no
    allocation per slot).
    """
    init_slot = geom.init
    run_slot = geom.slot
    accumulate = geom.accumulate
    n_out = geom.n_fields

    def run_chunk(first_trial, n_trials, n_slots, key, alpha, x_star, options, lq11, lq21,
                  lq22, truth, k, init, gamma, path, block_sums, trace_ids, traces):
        n_blocks = (n_trials + BLOCK - 1) // BLOCK
        nf = traces.shape[2]
        for b in numba.prange(n_blocks):
            S = np.empty(n_state)
            out = np.empty(n_out)
            work = new_work()
            acc = block_sums[b]
            acc[:, :] = 0.0
            lo = b * BLOCK
            hi = min(lo + BLOCK, n_trials)
            for i in range(lo, hi):
                trial = first_trial + i
                tkey = trial_key(key, np.uint64(trial))
                tr = -1
                for j in range(trace_ids.size):
                    if trace_ids[j] == trial:
                        tr = j
                init_slot(S, out, tkey, init, k)
                accumulate(acc[0], out, gamma, k.max_speed_mps)
                if tr >= 0:
                    traces[tr, 0, :] = out[:nf]
                for n in range(1, n_slots + 1):
                    run_slot(S, out, tkey, n, kernel, alpha, x_star, options, lq11, lq21,
                             lq22, truth, k, path, work)
                    accumulate(acc[n], out, gamma, k.max_speed_mps)
                    if tr >= 0:
                        traces[tr, n, :] = out[:nf]

    run_chunk.__name__ = run_chunk.__qualname__ = name  # its own on-disk cache files
    run_chunk.__doc__ = f"""{name}: trials first_trial .. first_trial + n_trials − 1.

    first_trial is a multiple of BLOCK. ``block_sums[b]`` receives the per-slot sums of
    block b of the chunk (trial order); ``traces[j]`` the full trace of trial
    ``trace_ids[j]`` if it is in the chunk. ``init``: the initial truth (``RunSetup.init``)
    followed by the prior (p0_11, p0_12, p0_22); ``path`` the object's given path
    (``RunSetup.path``; NaN rows: the truth model).
    """
    return run_chunk


_CHUNK_LOOPS: dict = {}


def chunk_loop(run):
    """The compiled chunk loop of the run set-up ``run``'s geometry and policy (made once per
    process, compiled on first call, cached on disk: ``engine._cache`` stamps the cache with
    the package's kernel sources and, for a policy from outside the package, its source).
    """
    from uavisac.design.step import work_factory

    spec = run.spec
    key = (run.geometry, spec)
    loop = _CHUNK_LOOPS.get(key)
    if loop is None:
        name = f"_run_{run.geometry}_chunk_{spec.ident}"
        fn = _trial_loop(name, run.geom, run.kernel, work_factory(spec), run.n_state)
        fn.__uavisac_stamp__ = spec.source_sha256.encode()
        loop = numba.njit(parallel=True, cache=True, error_model="numpy",
                          fastmath=FASTMATH)(fn)
        _CHUNK_LOOPS[key] = loop
    return loop


# ------------------------------------------------------------------------------- result
def nees_dof(geometry: str) -> int:
    """State dimension of ``geometry``: 2 (line: x, v) or 4 (plane: x, y, v_x, v_y)."""
    return get_geometry(geometry).state_dim


def nees_band(trials: int, level: float = 0.95, dof: int = 2) -> tuple[float, float]:
    """Two-sided ``level`` band of the mean NEES of ``trials`` trials of a consistent filter.

    T · mean NEES ~ χ²(dof · T), so the band is χ²_{dof·T}.ppf([(1−level)/2, (1+level)/2]) / T.
    """
    from scipy.special import gammaincinv  # chi2.ppf(p, k) = 2 P⁻¹(k/2, p); lighter import

    q = (1.0 - level) / 2.0
    lo = 2.0 * gammaincinv(dof * trials / 2.0, q) / trials
    hi = 2.0 * gammaincinv(dof * trials / 2.0, 1.0 - q) / trials
    return float(lo), float(hi)


@dataclasses.dataclass(frozen=True)
class MonteCarloResult:
    """Outcome of a Monte Carlo run (scipy-style result object).

    Attributes
    ----------
    stats : xarray.Dataset
        Per-slot statistics over trials, dimension ``slot`` (0..slots); variables
        :data:`STATS_UNITS`.
    sums : ndarray, shape (slots + 1, N_ACC)
        The raw per-slot sums over trials (columns :data:`ACC_FIELDS`).
    traces : ndarray, shape (len(trace_trials), slots + 1, n_columns)
        (n_columns: the geometry's trace schema, ``simulation.schema.trace_schema``)
        Full traces of the chosen trials (the rows :func:`simulate` would give).
    trace_trials : tuple of int
    params : SystemParams
    scenario : Scenario
    policy : str
    alpha : float
    seed : int
    trials, slots : int
    threads : int
        numba threads used.
    trial_steps_per_s : float
        trials × slots / time of the compiled loops (excludes compilation or cache loading).
    compile_s : float
        Time to compile or load the compiled engine from the cache.
    wall_s : float
        Wall time of :func:`run_montecarlo` (validation, compilation, loops, statistics).
    """

    stats: Any
    sums: np.ndarray
    traces: np.ndarray
    trace_trials: tuple[int, ...]
    params: SystemParams
    scenario: Scenario
    policy: str
    alpha: float
    seed: int
    trials: int
    slots: int
    threads: int
    trial_steps_per_s: float
    compile_s: float
    wall_s: float

    @property
    def nees_dof(self) -> int:
        """Degrees of freedom of the NEES (the state dimension of the geometry)."""
        return nees_dof(self.scenario.geometry)

    def trace(self, trial: int) -> np.ndarray:
        """Full trace (slots + 1, trace columns of the geometry) of a traced trial."""
        if trial not in self.trace_trials:
            raise KeyError(f"trial {trial} was not traced (traced: {list(self.trace_trials)})")
        return self.traces[self.trace_trials.index(trial)]

    def traces_dataset(self):
        """The traces as an :class:`xarray.Dataset` with dimensions (trial, slot)."""
        import xarray as xr

        schema = trace_schema(self.scenario.geometry)
        data = {
            name: (("trial", "slot"), self.traces[:, :, i], {"units": unit})
            for i, (name, unit) in enumerate(schema.columns) if name != "slot"
        }
        return xr.Dataset(data, coords={"trial": list(self.trace_trials),
                                        "slot": np.arange(self.slots + 1)})

    def summary(self) -> dict[str, Any]:
        """Parameters, run settings, timing and slot-averaged metrics (slots 1..N)."""
        st = self.stats.isel(slot=slice(1, None))

        def mean(name):
            return float(st[name].mean())

        lo, hi = nees_band(self.trials * self.slots, dof=self.nees_dof)
        metrics = {
            "rmse_pos_m": float(np.sqrt(np.mean(st["rmse_pos_m"].values ** 2))),
            "rmse_vel_mps": float(np.sqrt(np.mean(st["rmse_vel_mps"].values ** 2))),
            "final_rmse_pos_m": float(st["rmse_pos_m"].values[-1]),
            "final_rmse_vel_mps": float(st["rmse_vel_mps"].values[-1]),
            **{name: mean(name) for name in (
                "mean_pcrb_pos_pred", "mean_pcrb_vel_pred", "mean_pcrb_weighted_pred",
                "mean_pcrb_pos_actual", "mean_pcrb_vel_actual", "mean_pcrb_weighted_actual",
                "mean_abs_rel_pos_m", "mean_rate_bps_hz", "qos_violation_rate",
                "qos_infeasible_rate", "mean_design_iters", "projected_rate")},
            "max_outrun_rate": float(np.max(st["outrun_rate"].values)),
            "nees_mean": mean("nees_mean"),
            "nees_band95_all_slots": [lo, hi],
            "nees_band95_per_slot": [float(self.stats["nees_lo95"].values[0]),
                                     float(self.stats["nees_hi95"].values[0])],
            "final_elev_deg": float(np.degrees(st["mean_elev_rad"].values[-1])),
        }
        units = get_geometry(self.scenario.geometry).units
        if units is not None:
            us = unit_stats(self).isel(slot=slice(1, None))
            metrics[units.dim + "s"] = [{
                units.dim: int(i),
                "rmse_pos_m": float(np.sqrt(np.mean(us["rmse_pos_m"].values[i] ** 2))),
                "rmse_vel_mps": float(np.sqrt(np.mean(us["rmse_vel_mps"].values[i] ** 2))),
                "mean_pcrb_weighted_actual": float(
                    np.mean(us["mean_pcrb_weighted_actual"].values[i])),
                "nees_mean": float(np.mean(us["nees_mean"].values[i])),
            } for i in range(us.sizes[units.dim])]
            for name, _ in units.aggregates:
                metrics[f"mean_{name}"] = float(np.mean(us[name].values))
        return {
            "params": self.params.to_dict(),
            "geometry": self.scenario.geometry,
            "scenario": dataclasses.asdict(self.scenario),
            "policy": self.policy,
            "alpha": self.alpha,
            "seed": self.seed,
            "trials": self.trials,
            "slots": self.slots,
            "threads": self.threads,
            "trace_trials": list(self.trace_trials),
            "trial_steps_per_s": self.trial_steps_per_s,
            "compile_s": self.compile_s,
            "wall_s": self.wall_s,
            "metrics": metrics,
        }


# ---------------------------------------------------------------------------------- run
def chunk_trials(trials: int, slots: int, threads: int) -> int:
    """Trials per chunk: a multiple of BLOCK and of the thread count (in blocks)."""
    per_block_bytes = (slots + 1) * N_ACC * 8
    blocks = max(1, math.ceil(CHUNK_STEPS / (BLOCK * slots)))
    blocks = min(blocks, max(1, CHUNK_BYTES // per_block_bytes))
    blocks = max(threads, threads * math.ceil(blocks / threads))
    if blocks * per_block_bytes > CHUNK_BYTES:
        blocks = max(1, CHUNK_BYTES // per_block_bytes)
    return min(blocks * BLOCK, BLOCK * math.ceil(trials / BLOCK))


#: Target wall time of a chunk after the first, s: the running sums are checkpointed and
#: progress is reported about this often, whatever the policy's cost per trial-step.
CHECKPOINT_S = 5.0
#: A chunk is at most this many times the previous one (a noisy first measurement cannot
#: make the second chunk overshoot the target by much).
CHUNK_GROWTH = 8


def _next_chunk(last_n: int, last_s: float, threads: int, max_n: int,
                target_s: float = CHECKPOINT_S) -> int:
    """Trials of the next chunk, sized from the last one to take about ``target_s``.

    ``last_n`` trials took ``last_s`` seconds. The result is a multiple of BLOCK × threads
    (one block per thread at least), at most :data:`CHUNK_GROWTH` × ``last_n`` and at most
    ``max_n`` (the block-sum buffer, a multiple of BLOCK). Chunk sizes never change the
    statistics: every chunk but the last is a multiple of BLOCK, so chunks start at
    multiples of BLOCK (see the module docstring).
    """
    unit = BLOCK * max(1, int(threads))
    want = float(max_n) if last_s <= 0 else last_n * float(target_s) / last_s
    if not want >= 0:  # a NaN target
        want = 0.0
    want = min(want, float(CHUNK_GROWTH * max(last_n, unit)), float(max_n))
    return int(min(max_n, max(unit, unit * int(want // unit))))


def _max_chunk(trials: int, slots: int, width: int = N_ACC) -> int:
    """Largest chunk of an adaptive run: the block sums (``width`` columns) within
    :data:`CHUNK_BYTES`."""
    per_block_bytes = (slots + 1) * width * 8
    blocks = max(1, CHUNK_BYTES // per_block_bytes)
    return min(blocks * BLOCK, BLOCK * math.ceil(trials / BLOCK))


def _check_int(name: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < lo:
        raise ParameterError(f"{name}={value!r} is not allowed; allowed: an integer >= {lo}")
    return int(value)


def stats_from_sums(sums: np.ndarray, trials: int, slot_s: float, dof: int = 2):
    """Per-slot statistics (xarray Dataset) from the per-slot sums over ``trials`` trials
    (``dof``: the state dimension, 2 in the line geometry and 4 in the plane, for the NEES
    band)."""
    import xarray as xr

    t = float(trials)
    m = sums / t
    lo, hi = nees_band(trials, dof=dof)
    n = sums.shape[0]
    cols = {
        "time_s": np.arange(n) * slot_s,
        "rmse_pos_m": np.sqrt(m[:, A_SE_POS]),
        "rmse_vel_mps": np.sqrt(m[:, A_SE_VEL]),
        "mean_err_pos_m": m[:, A_ERR_POS],
        "mean_err_vel_mps": m[:, A_ERR_VEL],
        "mean_abs_rel_pos_m": m[:, A_ABS_REL_POS],
        "mean_elev_rad": m[:, A_ELEV],
        "mean_pcrb_pos_pred": m[:, A_PCRB_POS_PRED],
        "mean_pcrb_vel_pred": m[:, A_PCRB_VEL_PRED],
        "mean_pcrb_weighted_pred": m[:, A_PCRB_W_PRED],
        "mean_pcrb_pos_actual": m[:, A_PCRB_POS_ACT],
        "mean_pcrb_vel_actual": m[:, A_PCRB_VEL_ACT],
        "mean_pcrb_weighted_actual": m[:, A_PCRB_W_ACT],
        "mean_cov_pos_pos": m[:, A_COV_POS],
        "mean_cov_vel_vel": m[:, A_COV_VEL],
        "mean_trace_Mp": m[:, A_TR_MP],
        "nees_mean": m[:, A_NEES],
        "nees_lo95": np.full(n, lo),
        "nees_hi95": np.full(n, hi),
        "mean_rate_bps_hz": m[:, A_RATE],
        "qos_violation_rate": m[:, A_QOS_VIOL],
        "qos_infeasible_rate": m[:, A_QOS_INF],
        "mean_design_iters": m[:, A_ITERS],
        "outrun_rate": m[:, A_OUTRUN],
        "projected_rate": m[:, A_PROJECTED],
    }
    data = {name: ("slot", v, {"units": STATS_UNITS[name]}) for name, v in cols.items()}
    return xr.Dataset(data, coords={"slot": np.arange(n)})


def run_montecarlo(
    params: SystemParams | None = None,
    scenario: Scenario | None = None,
    policy: str = "proposed",
    alpha: float | None = None,
    trials: int = 1000,
    slots: int | None = None,
    seed: int = 0,
    trace_trials: Sequence[int] = (),
    progress: Callable[[int, int], None] | None = None,
    threads: int | None = None,
    chunk: int | None = None,
    checkpoint=None,
    checkpoint_s: float = CHECKPOINT_S,
) -> MonteCarloResult:
    """Run ``trials`` closed-loop trials in parallel and return per-slot statistics.

    Parameters
    ----------
    params : SystemParams, optional
        System parameters (paper defaults).
    scenario : Scenario, optional
        Initial truth, prior, horizon, geometry and truth model (a ``trajectory_csv`` path is
        the same for every trial).
    policy : str or PolicySpec
        A registered policy (``uavisac policies``), ``PATH.py:NAME`` or ``MODULE:NAME``. A
        policy numba can compile runs in the compiled loop; one it cannot is refused
        (ParameterError naming numba's first error; ``simulate`` runs it).
    alpha : float, optional
        Weight α in [0, 1] (default ``params.alpha``).
    trials : int
        Number of trials T >= 1 (trial indices 0..T−1).
    slots : int, optional
        Horizon N (default ``scenario.slots``).
    seed : int
        Run seed; trial i uses the stream ``trial_key(run_key(seed), i)``.
    trace_trials : sequence of int
        Trials whose full traces are kept.
    progress : callable(done_trial_steps, total_trial_steps), optional
        Called after each chunk.
    threads : int, optional
        numba threads (default: numba's current setting); restored afterwards.
    chunk : int, optional
        Trials per chunk (rounded up to a multiple of :data:`BLOCK`); statistics do not
        depend on it. Default: adaptive — the first chunk is one block per thread (progress
        shows early), later ones are sized from the measured rate to take about
        ``checkpoint_s`` each (:func:`_next_chunk`).
    checkpoint_s : float
        Target seconds per chunk of an adaptive run (checkpoint and progress interval).
    checkpoint : path-like, optional
        File where the running sums are saved atomically after every chunk. If it exists and
        was written by the same run (same inputs and kernel sources), the run resumes after
        the last saved chunk; the statistics are bit-for-bit those of an uninterrupted run
        (blocks are summed in the same order). A checkpoint of a different run is refused.
        The file is left in place; the caller removes it once the results are safe.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    ParameterError
        For invalid values or a checkpoint of another
        run.
    """
    from uavisac.simulation.setup import prepare_run

    t_start = time.perf_counter()
    scenario = scenario if scenario is not None else Scenario()
    if slots is not None:
        scenario = scenario.replace(slots=slots)
    run = prepare_run(params, scenario, policy, alpha, seed)
    params, alpha, key, n_slots = run.params, run.alpha, run.key, run.slots
    trials = _check_int("trials", trials, 1)
    ids = sorted({_check_int("trace trial", t, 0) for t in trace_trials})
    if ids and ids[-1] >= trials:
        raise ParameterError(f"trace trial {ids[-1]} out of range; allowed: 0..{trials - 1}")
    if run.spec.batch:  # a batch policy: the stepped engine, one Python call per slot
        from uavisac.engine.stepped import run_batch_montecarlo

        return run_batch_montecarlo(run, trials, ids, progress, threads, checkpoint, t_start)
    if scenario.measurement_model == "signal":  # synthesised echoes: trial by trial
        return run_signal_montecarlo(run, trials, ids, progress, checkpoint, t_start, threads)
    n_threads = numba.get_num_threads()
    if threads is not None:
        threads = _check_int("threads", threads, 1)
        if threads > numba.config.NUMBA_NUM_THREADS:
            raise ParameterError(f"threads={threads} out of range; allowed: 1.."
                                 f"{numba.config.NUMBA_NUM_THREADS}")
    use_threads = threads if threads is not None else n_threads
    adaptive = chunk is None
    if adaptive:  # chunk_n: the block-sum buffer; the first chunk: one block per thread
        chunk_n = _max_chunk(trials, n_slots, run.geom.acc_width)
        next_n = min(chunk_n, BLOCK * use_threads)
    else:
        chunk_n = BLOCK * math.ceil(_check_int("chunk", chunk, 1) / BLOCK)
        next_n = chunk_n

    k = run.k
    lq11, lq21, lq22 = run.lq
    init = np.concatenate([run.init, run.p0])
    gamma = params.rate_threshold_bps_hz
    trace_ids = np.array(ids, dtype=np.int64)
    traces = np.full((len(ids), n_slots + 1, len(trace_schema(run.geometry))), np.nan)
    n_chunk_blocks = chunk_n // BLOCK
    width = run.geom.acc_width  # the geometry's per-slot sums (objects: per object)
    block_sums = np.zeros((n_chunk_blocks, n_slots + 1, width))
    totals = np.zeros((n_slots + 1, width))
    args = (float(alpha), float(run.x_star), run.options, lq11, lq21, lq22, run.truth, k,
            init, float(gamma), run.path)
    run_chunk = chunk_loop(run)
    policy = run.policy

    start = 0
    if checkpoint is not None:
        run_id = _run_identity(params, scenario, run.spec, alpha, trials, seed, ids, run.path)
        start = _load_checkpoint(checkpoint, run_id, totals, traces)
    if threads is not None:
        numba.set_num_threads(threads)
    try:
        t0 = time.perf_counter()
        _compile(run_chunk, run, (0, 0, n_slots, key, *args, block_sums, trace_ids, traces))
        compile_s = time.perf_counter() - t0
        total_steps = trials * n_slots
        if progress is not None and start:
            progress(start * n_slots, total_steps)
        t0 = time.perf_counter()
        first = start
        while first < trials:
            n = min(next_n, trials - first)
            t_chunk = time.perf_counter()
            run_chunk(first, n, n_slots, key, *args, block_sums, trace_ids, traces)
            if adaptive:
                next_n = _next_chunk(n, time.perf_counter() - t_chunk, use_threads, chunk_n,
                                     checkpoint_s)
            for b in range((n + BLOCK - 1) // BLOCK):
                totals += block_sums[b]
            first += n
            if checkpoint is not None:
                _save_checkpoint(checkpoint, run_id, first, totals, traces)
            if progress is not None:
                progress(first * n_slots, total_steps)
        loop_s = time.perf_counter() - t0
        total_steps = (trials - start) * n_slots  # run in this call
    finally:
        if threads is not None:
            numba.set_num_threads(n_threads)

    stats = stats_from_sums(totals[:, :N_ACC], trials, params.slot_s,
                            dof=nees_dof(run.geometry))
    stats.attrs.update(policy=policy, alpha=alpha, seed=int(seed), trials=trials,
                       params=json.dumps(params.to_dict()),
                       scenario=json.dumps(dataclasses.asdict(scenario)))
    return MonteCarloResult(
        stats=stats, sums=totals, traces=traces, trace_trials=tuple(ids), params=params,
        scenario=scenario, policy=policy, alpha=float(alpha), seed=int(seed), trials=trials,
        slots=n_slots, threads=use_threads,
        trial_steps_per_s=total_steps / loop_s if loop_s > 0 else math.inf,
        compile_s=compile_s, wall_s=time.perf_counter() - t_start,
    )


def run_signal_montecarlo(run, trials: int, ids, progress=None, checkpoint=None,
                          t_start=None, threads=None) -> MonteCarloResult:
    """``run_montecarlo`` with signal-level measurements (``measurement_model = "signal"``):
    each trial runs in Python (``simulator.run_trial``, the echo synthesis and estimators of
    ``uavisac.sensing``; trial i is ``simulate``'s trial i), ``threads`` trials at a time
    (default numba's thread count; the compiled echo chain and NumPy's FFTs and generators
    release the GIL), and their rows are added to the per-slot sums by the geometry's
    accumulator in trial order within the engine's blocks, so the sums are the same for any
    thread count and those the compiled engine would give for the same trials. The
    checkpoint is saved after every block of :data:`BLOCK` trials."""
    from concurrent.futures import ThreadPoolExecutor

    from uavisac.simulation.simulator import run_trial

    t_start = time.perf_counter() if t_start is None else t_start
    params, n_slots = run.params, run.slots
    geom = run.geom
    gamma = float(params.rate_threshold_bps_hz)
    vmax = run.k.max_speed_mps
    traces = np.full((len(ids), n_slots + 1, len(trace_schema(run.geometry))), np.nan)
    totals = np.zeros((n_slots + 1, geom.acc_width))
    start = 0
    if checkpoint is not None:
        run_id = _run_identity(params, run.scenario, run.spec, run.alpha, trials, run.seed,
                               ids, run.path)
        start = _load_checkpoint(checkpoint, run_id, totals, traces)
    if threads is not None:
        threads = _check_int("threads", threads, 1)
        if threads > numba.config.NUMBA_NUM_THREADS:
            raise ParameterError(f"threads={threads} out of range; allowed: 1.."
                                 f"{numba.config.NUMBA_NUM_THREADS}")
    use_threads = numba.get_num_threads() if threads is None else threads
    pool = ThreadPoolExecutor(use_threads) if use_threads > 1 else None

    def trial_traces(lo, hi):  # at most use_threads trials in flight (prompt interrupts)
        if pool is None:
            return [run_trial(run, i) for i in range(lo, hi)]
        return list(pool.map(lambda i: run_trial(run, i), range(lo, hi)))

    t0 = time.perf_counter()
    first = start
    try:
        while first < trials:
            acc = np.zeros((n_slots + 1, geom.acc_width))
            last = min(first + BLOCK, trials)
            for lo in range(first, last, use_threads):
                hi = min(lo + use_threads, last)
                for i, trace in zip(range(lo, hi), trial_traces(lo, hi), strict=True):
                    for n in range(n_slots + 1):
                        geom.accumulate(acc[n], trace[n], gamma, vmax)
                    if i in ids:
                        traces[ids.index(i)] = trace
            totals += acc
            first = last
            if checkpoint is not None:
                _save_checkpoint(checkpoint, run_id, first, totals, traces)
            if progress is not None:
                progress(first * n_slots, trials * n_slots)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    loop_s = time.perf_counter() - t0
    stats = stats_from_sums(totals[:, :N_ACC], trials, params.slot_s,
                            dof=nees_dof(run.geometry))
    stats.attrs.update(policy=run.policy, alpha=run.alpha, seed=int(run.seed), trials=trials,
                       params=json.dumps(params.to_dict()),
                       scenario=json.dumps(dataclasses.asdict(run.scenario)))
    steps = (trials - start) * n_slots
    return MonteCarloResult(
        stats=stats, sums=totals, traces=traces, trace_trials=tuple(ids), params=params,
        scenario=run.scenario, policy=run.policy, alpha=float(run.alpha), seed=int(run.seed),
        trials=trials, slots=n_slots, threads=use_threads,
        trial_steps_per_s=steps / loop_s if loop_s > 0 else math.inf, compile_s=0.0,
        wall_s=time.perf_counter() - t_start)


def _compile(run_chunk, run, args) -> None:
    """Compile (or load from the cache) the chunk loop by a call on no trials; a policy numba
    cannot compile is refused with one line naming numba's first error."""
    try:
        run_chunk(*args)
    except Exception as exc:  # numba's typing errors and its unsupported-bytecode errors
        if run.spec.builtin:
            raise
        text = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        first = next((ln for ln in text if not ln.startswith(("During:", "File ", "^"))),
                     text[0] if text else type(exc).__name__)
        raise ParameterError(
            f"policy {run.policy!r} cannot be compiled by numba ({type(exc).__name__}: "
            f"{first[:200]}); run it with `uavisac simulate`, which calls it from Python"
        ) from None


def _run_identity(params, scenario, policy, alpha, trials, seed, trace_ids,
                  path=None) -> str:
    """Hash of everything that determines a run's sums (inputs, the given path's samples
    — ``scenario.path(params)`` unless given — the kernel sources and, for a policy from
    outside the package, its source)."""
    import hashlib

    from uavisac.design.registry import PolicySpec

    if path is None:
        path = scenario.path(params)
    policy_src = ""
    if isinstance(policy, PolicySpec):
        policy_src = policy.source_sha256
        policy = policy.ref

    text = json.dumps({
        "params": params.to_dict(), "scenario": dataclasses.asdict(scenario),
        "policy": policy, "alpha": float(alpha), "trials": int(trials), "seed": int(seed),
        "trace_trials": list(trace_ids), "block": BLOCK,
        "path": hashlib.sha256(np.ascontiguousarray(path).tobytes()).hexdigest(),
        **({"policy_source": policy_src} if policy_src else {}),
    }, sort_keys=True)
    return hashlib.sha256(text.encode() + _cache.package_stamp()).hexdigest()



class CheckpointError(ParameterError):
    """A checkpoint that belongs to another run or is damaged (refused; names --overwrite)."""


def _checkpoint_digest(run_id: str, next_trial: int, totals, traces) -> str:
    """SHA-256 over everything a checkpoint restores (identity, position, sums, traces)."""
    import hashlib

    h = hashlib.sha256()
    h.update(run_id.encode())
    h.update(np.int64(next_trial).tobytes())
    for a in (totals, traces):
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _save_checkpoint(path, run_id: str, next_trial: int, totals, traces) -> None:
    """Atomically save the running sums after ``next_trial`` trials, with their checksum."""
    import io
    from pathlib import Path

    from uavisac.io import atomic_write_bytes

    buf = io.BytesIO()
    np.savez(buf, run_id=np.array(run_id), next_trial=np.int64(next_trial), totals=totals,
             traces=traces,
             sha256=np.array(_checkpoint_digest(run_id, next_trial, totals, traces)))
    atomic_write_bytes(Path(path), buf.getvalue())


def _read_checkpoint(path, run_id: str | None, totals_shape=None, traces_shape=None):
    """(next_trial, totals, traces) of a verified checkpoint of this run, or None if absent.

    Loaded without pickle; the checksum, the run identity (unless ``run_id`` is None) and
    the shapes are checked.

    Raises
    ------
    CheckpointError
        If the file belongs to another run or is damaged.
    """
    from pathlib import Path

    path = Path(path)
    if not path.is_file():
        return None
    fix = "; run again with --overwrite to discard it and start afresh"
    try:
        with np.load(path, allow_pickle=False) as z:
            saved_id = str(z["run_id"])
            next_trial = int(z["next_trial"])
            totals = np.array(z["totals"], dtype=np.float64)
            traces = np.array(z["traces"], dtype=np.float64)
            digest = str(z["sha256"]) if "sha256" in z.files else None
    except Exception as exc:  # noqa: BLE001 - any failure to read means a damaged file
        why = " ".join(str(exc).split())[:120]
        raise CheckpointError(f"checkpoint {str(path)!r} is damaged ({type(exc).__name__}: "
                              f"{why}){fix}") from None
    if digest is None or digest != _checkpoint_digest(saved_id, next_trial, totals, traces):
        raise CheckpointError(f"checkpoint {str(path)!r} is damaged (checksum mismatch){fix}")
    if run_id is not None and saved_id != run_id:
        raise CheckpointError(f"checkpoint {str(path)!r} belongs to a different run (other "
                              f"inputs or code){fix}, or choose another output")
    if ((totals_shape is not None and totals.shape != tuple(totals_shape))
            or (traces_shape is not None and traces.shape != tuple(traces_shape))
            or next_trial < 0):
        raise CheckpointError(f"checkpoint {str(path)!r} is damaged (inconsistent "
                              f"shapes){fix}")
    return next_trial, totals, traces


def checkpoint_next_trial(path, run_id: str | None = None) -> int:
    """Trials already done according to the checkpoint at ``path`` (checksum verified; the
    run identity too if ``run_id`` is given); 0 if there is none."""
    got = _read_checkpoint(path, run_id)
    return 0 if got is None else got[0]


def _load_checkpoint(path, run_id: str, totals, traces) -> int:
    """Restore the sums of a checkpoint of this run into ``totals``/``traces``; next trial."""
    got = _read_checkpoint(path, run_id, totals.shape, traces.shape)
    if got is None:
        return 0
    next_trial, t, tr = got
    totals[...] = t
    traces[...] = tr
    return next_trial


def unit_stats(result: MonteCarloResult):
    """The per-unit statistics of a run whose geometry has units (``Geometry.units``; the
    objects geometry of issue 18: one unit per object) as an :class:`xarray.Dataset` with
    dimensions (unit, slot) — each unit's :data:`STATS_UNITS` from its own sums — and the
    trial means of the units' aggregates (the objects geometry: ``objective_pred`` /
    ``objective_actual``, the trial mean of Σ_k w_k or max_k w_k of the weighted predicted /
    actual PCRBs; dimension slot). None for a geometry without units."""
    import xarray as xr

    units = get_geometry(result.scenario.geometry).units
    if units is None:
        return None
    m = units.count(result.scenario)
    per = [stats_from_sums(result.sums[:, i * N_ACC:(i + 1) * N_ACC], result.trials,
                           result.params.slot_s, dof=result.nees_dof) for i in range(m)]
    ds = xr.concat(per, dim=units.dim).assign_coords({units.dim: np.arange(m)})
    for name, col in units.aggregates:
        ds[name] = ("slot", result.sums[:, col] / float(result.trials), {"units": "mixed"})
    ds.attrs.update(result.stats.attrs, **units.attrs(result.scenario))
    return ds


def objects_stats(result: MonteCarloResult):
    """The per-object statistics of an objects run (issue 18): :func:`unit_stats` with the
    dimension ``object`` (ValueError for another geometry)."""
    ds = unit_stats(result)
    if ds is None or "object" not in ds.dims:
        raise ValueError(f"geometry={result.scenario.geometry!r} has no objects")
    return ds


def write_outputs(result: MonteCarloResult, out_dir) -> list:
    """Write ``stats.csv``, ``stats.nc``, ``summary.json`` (and ``traces.nc``) atomically.

    A geometry with units (``Geometry.units``; the objects geometry): ``stats.csv`` in long
    form (one row per (unit, slot), a unit column (``object``), the units' aggregates
    (``objective_pred`` / ``objective_actual``) repeated on the rows of their slot),
    ``stats.nc`` with the unit dimension (:func:`unit_stats`).
    """
    from pathlib import Path

    from uavisac.io import atomic_write_bytes, atomic_write_netcdf, write_csv

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stats = unit_stats(result)
    if stats is not None:
        units = get_geometry(result.scenario.geometry).units
        m, n = stats.sizes[units.dim], stats.sizes["slot"]
        cols = {units.dim: np.repeat(np.arange(m), n),
                "slot": np.tile(stats["slot"].values.astype(np.int64), m)}
        cols.update({name: stats[name].values.reshape(-1) for name in STATS_UNITS})
        cols.update({name: np.tile(stats[name].values, m) for name, _ in units.aggregates})
    else:
        stats = result.stats
        cols = {"slot": result.stats["slot"].values.astype(np.int64)}
        cols.update({name: result.stats[name].values for name in STATS_UNITS})
    paths = [write_csv(out_dir / "stats.csv", cols)]
    for name, ds in (("stats.nc", stats),
                     ("traces.nc", result.traces_dataset() if result.trace_trials else None)):
        if ds is None:
            continue
        paths.append(atomic_write_netcdf(ds, out_dir / name))
    summary = json.dumps(result.summary(), indent=2, allow_nan=True)
    atomic_write_bytes(out_dir / "summary.json", summary.encode())
    paths.append(out_dir / "summary.json")
    return paths


__all__ = ["ACC_FIELDS", "BLOCK", "MonteCarloResult", "STATS_UNITS", "nees_band",
           "objects_stats", "run_montecarlo", "stats_from_sums", "unit_stats", "write_outputs"]
