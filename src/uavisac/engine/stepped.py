"""The stepped engine: N trials advanced one slot at a time, with one Python call per slot.

A *batch policy* (``@uavisac.policy(..., batch=True)``) runs in Python — NumPy, or PyTorch
through NumPy arrays — on the policy contexts of all trials at once. :class:`SteppedRun`
holds the carried state of N trials (an array N × n_state) and alternates

- :meth:`SteppedRun.context`: the context of the next slot of every trial as a struct of
  arrays (the fields of :class:`uavisac.design.context.LineContext` or ``PlaneContext``),
  computed by a compiled, ``prange``-parallel kernel with the very builders the closed loop
  uses (``design.step.line_context`` / ``plane_context``);
- :meth:`SteppedRun.step`: the rest of the slot — projection, fly, truth, measure, filter,
  bounds — by the geometry's own slot kernel (``simulation.geometry``), compiled and
  parallel, with a "given design" policy kernel that returns the design the batch policy
  chose for that trial.

The statistics are streamed with the geometry's accumulator in the blocks of
:data:`uavisac.engine.montecarlo.BLOCK` trials and added in block order, as the Monte Carlo
engine adds them, and trial i of a stepped run with seed S uses the counter-based stream of
trial i of ``montecarlo --seed S``: a batch policy that computes what a compiled policy
computes gives that policy's statistics (to rounding, 1e-9 in the tests).

The context
-----------
``context()`` returns the geometry's context named tuple whose per-trial fields are float64
arrays of shape (N,) (``feasible``: bool), ``info`` the nested prior information of arrays
(``LineInfo`` of arrays; plane: ``Sym4`` of arrays), and whose run-wide fields are scalars:
``slot`` (int), ``alpha``, ``x_star`` (m), ``reach_m`` (plane, m), ``options`` (the policy's)
and ``k`` (the model constants). Units are those of ``uavisac.design.context``.

Designs
-------
``step(designs)`` takes the designed relative positions of the slot: line shape (N,) (m);
plane shape (N, 2) (x̆, y̆; the altitude held at ``ctx.hold_altitude_m``) or (N, 3)
(x̆, y̆, H̆). Real numbers, all finite. A design outside the feasible set is projected onto it
and counted in ``projected_rate``, as for every policy; with an empty feasible set the E11
point is flown.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import math
import time
from collections.abc import Callable, Sequence

import numba
import numpy as np

from uavisac.engine import _cache
from uavisac.engine.montecarlo import BLOCK, FASTMATH, N_ACC
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.batch import (
    check_designs,
    context_struct,
    fill_designs,
)
from uavisac.simulation.geometry import GEOMETRIES, get_geometry
from uavisac.simulation.random import trial_key
from uavisac.simulation.scenario import Scenario

_cache.install()

#: Fewest trials per thread of a step (below, fewer threads: a parallel region wakes the
#: worker threads for little work; below 4 blocks a thread, one thread is as fast).
MIN_TRIALS_PER_THREAD = 256
#: Trials a batch Monte Carlo run holds at once (a multiple of BLOCK).
GROUP_TRIALS = 64 * BLOCK


# ------------------------------------------------------------------------------ loops
def _kernels(geometry: str):
    """The two loops of ``geometry`` (init, step), uncompiled. Each also writes the context
    of the next slot of every trial (one parallel region per slot: waking the worker threads
    costs more than the context on a loaded machine; ``docs/benchmarks.md``)."""
    geom = get_geometry(geometry)
    init_slot = geom.init
    run_slot = geom.slot
    accumulate = geom.accumulate
    given = geom.batch.given
    into = geom.batch.context_into

    def stepped_init(S, out, C, keys, trials, key, init, alpha, x_star, k, gamma, block_sums,
                     totals_row):
        n_trials = S.shape[0]
        n_blocks = (n_trials + BLOCK - 1) // BLOCK
        for b in numba.prange(n_blocks):
            acc = block_sums[b]
            acc[:] = 0.0
            for i in range(b * BLOCK, min(b * BLOCK + BLOCK, n_trials)):
                tkey = trial_key(key, np.uint64(trials[i]))
                keys[i] = tkey
                init_slot(S[i], out[i], tkey, init, k)
                accumulate(acc, out[i], gamma, k.max_speed_mps)
                into(S[i], C, i, 1, alpha, x_star, k)
        for b in range(n_blocks):
            for j in range(totals_row.size):
                totals_row[j] += block_sums[b, j]

    def stepped_step(S, out, C, keys, n, D, alpha, x_star, lq11, lq21, lq22, truth, k, path,
                     gamma, block_sums, totals_row):
        n_trials = S.shape[0]
        n_blocks = (n_trials + BLOCK - 1) // BLOCK
        for b in numba.prange(n_blocks):
            acc = block_sums[b]
            acc[:] = 0.0
            for i in range(b * BLOCK, min(b * BLOCK + BLOCK, n_trials)):
                run_slot(S[i], out[i], keys[i], n, given, alpha, x_star, (), lq11, lq21,
                         lq22, truth, k, path, D[i])
                accumulate(acc, out[i], gamma, k.max_speed_mps)
                into(S[i], C, i, n + 1, alpha, x_star, k)
        for b in range(n_blocks):
            for j in range(totals_row.size):
                totals_row[j] += block_sums[b, j]

    out = {}
    for fn in (stepped_init, stepped_step):
        fn.__name__ = fn.__qualname__ = f"_{fn.__name__}_{geometry}"  # own cache files
        out[fn.__name__.split("_")[2]] = fn
    return out


@functools.cache
def compiled(geometry: str) -> dict:
    """The compiled loops of ``geometry`` (``init``, ``step``), made once per
    process and cached on disk (stamped by ``engine._cache`` with the kernel sources)."""
    return {name: numba.njit(parallel=True, cache=True, error_model="numpy",
                             fastmath=FASTMATH)(fn)
            for name, fn in _kernels(geometry).items()}


# ------------------------------------------------------------------------------- the run
def _check_int(name: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < lo:
        raise ParameterError(f"{name}={value!r} is not allowed; allowed: an integer >= {lo}")
    return int(value)


class SteppedRun:
    """N closed-loop trials advanced one slot at a time (the stepped engine).

    Parameters
    ----------
    params : SystemParams, optional
        System parameters (paper defaults).
    scenario : Scenario, optional
        Initial truth, prior, horizon, geometry and truth model.
    policy : str or PolicySpec, optional
        A batch policy (``@uavisac.policy(..., batch=True)``) that :meth:`run` calls; without
        one the caller computes the designs and calls :meth:`step` itself.
    alpha : float, optional
        Weight α in [0, 1] (default ``params.alpha``).
    trials : int
        Number N >= 1 of trials held.
    seed : int
        Run seed: trial ``first_trial + i`` uses the stream of that trial of
        ``montecarlo --seed seed``.
    slots : int, optional
        Horizon (default ``scenario.slots``).
    first_trial : int
        Index of the first trial (a multiple of ``BLOCK`` for statistics equal to the Monte
        Carlo engine's bit for bit; any value >= 0 otherwise).
    threads : int, optional
        numba threads of the loops (default: numba's current count, but one thread per
        :data:`MIN_TRIALS_PER_THREAD` trials at most). The statistics do not depend on it.

    Raises
    ------
    ParameterError
        (a ValueError) for a bad value: N < 1, a policy that is not a batch policy, ...
    """

    def __init__(self, params: SystemParams | None = None, scenario: Scenario | None = None,
                 policy=None, alpha: float | None = None, trials: int = 1, seed: int = 0,
                 slots: int | None = None, first_trial: int = 0, threads: int | None = None):
        from uavisac.simulation.setup import prepare_run

        if threads is not None:
            threads = _check_int("threads", threads, 1)
            if threads > numba.config.NUMBA_NUM_THREADS:
                raise ParameterError(f"threads={threads} out of range; allowed: 1.."
                                     f"{numba.config.NUMBA_NUM_THREADS}")

        self.trials = _check_int("trials", trials, 1)
        scenario = scenario if scenario is not None else Scenario()
        if slots is not None:
            scenario = scenario.replace(slots=_check_int("slots", slots, 1))
        run = prepare_run(params, scenario, policy if policy is not None else "fixed-angle",
                          alpha, seed)
        if policy is not None and not run.spec.batch:
            raise ParameterError(f"policy {run.policy!r} is not a batch policy; allowed: a "
                                 "policy registered with batch=True (run a compiled policy "
                                 "with run_montecarlo)")
        if run.geom.batch is None:
            raise ParameterError(f"the {run.geometry} geometry has no stepped engine (no batch "
                                 "kernels); allowed: "
                                 + ", ".join(g for g, d in GEOMETRIES.items()
                                             if d.batch is not None))
        self.setup = run
        self.spec = run.spec if policy is not None else None
        self.geometry = run.geometry
        self._fns = compiled(run.geometry)
        self._init = np.concatenate([run.init, run.p0])
        n = self.trials
        n_ctx = len(get_geometry(self.geometry).batch.fields)
        self._S = np.empty((n, run.geom.n_state))
        self._out = np.empty((n, run.geom.n_fields))
        self._keys = np.empty(n, dtype=np.uint64)
        self._C = np.empty((n_ctx, n))
        self._D = np.empty((n, get_geometry(self.geometry).batch.design_width))
        self._block_sums = np.zeros(((n + BLOCK - 1) // BLOCK, N_ACC))
        self.sums = np.zeros((run.slots + 1, N_ACC))
        self.threads = threads
        self.reset(first_trial=first_trial)

    @contextlib.contextmanager
    def _threads(self):
        """numba's thread count for one loop: ``threads`` if given, else numba's current
        one but 1 for fewer than :data:`MIN_TRIALS_PER_THREAD` trials per thread."""
        before = numba.get_num_threads()
        use = self.threads if self.threads is not None else max(
            1, min(before, self.trials // MIN_TRIALS_PER_THREAD))
        if use != before:
            numba.set_num_threads(use)
        try:
            yield
        finally:
            if use != before:
                numba.set_num_threads(before)

    # ---------------------------------------------------------------- properties
    @property
    def slots(self) -> int:
        """The horizon N of every trial (slots 1..slots are stepped)."""
        return self.setup.slots

    @property
    def slot(self) -> int:
        """The last slot run (0 after :meth:`reset`)."""
        return self._slot

    @property
    def done(self) -> bool:
        """Whether the last slot has been run."""
        return self._slot >= self.slots

    @property
    def outputs(self) -> np.ndarray:
        """The output rows of the last slot, shape (N, trace columns of the geometry)
        (``simulation.schema.trace_schema``); overwritten by the next step."""
        return self._out

    @property
    def state(self) -> np.ndarray:
        """The carried state of the trials, shape (N, n_state) (``closed_loop.S_*`` /
        ``plane_loop.Q_*``); read it, do not write it."""
        return self._S

    @property
    def trial_ids(self) -> np.ndarray:
        """The trial index of each row (int64, shape (N,))."""
        return self._trials

    # ---------------------------------------------------------------- stepping
    def reset(self, seed: int | None = None, first_trial: int | None = None,
              sums: np.ndarray | None = None) -> None:
        """Start every trial afresh at slot 0 (the statistics too).

        Parameters
        ----------
        seed : int, optional
            A new run seed (default: the current one).
        first_trial : int, optional
            Index of the first trial (default: the current one).
        sums : ndarray, shape (slots + 1, N_ACC), optional
            Running per-slot sums of the trials before these (default zeros): the blocks of
            this run are added to them in order, as the Monte Carlo engine adds its blocks.
        """
        from uavisac.simulation.setup import check_seed

        if seed is not None:
            self._key = check_seed(seed)
            self.seed = int(seed)
        elif not hasattr(self, "_key"):
            self._key = self.setup.key
            self.seed = self.setup.seed
        if first_trial is not None:
            self.first_trial = _check_int("first_trial", first_trial, 0)
        self._trials = self.first_trial + np.arange(self.trials, dtype=np.int64)
        self.sums[:] = 0.0 if sums is None else sums
        run = self.setup
        with np.errstate(all="ignore"), self._threads():
            self._fns["init"](self._S, self._out, self._C, self._keys, self._trials,
                              self._key, self._init, float(run.alpha), float(run.x_star),
                              run.k, float(run.params.rate_threshold_bps_hz),
                              self._block_sums, self.sums[0])
        self._slot = 0

    def _check_open(self) -> None:
        if self.done:
            raise ParameterError(f"step after the last slot: slot {self._slot + 1} is not "
                                 f"allowed; allowed: slots 1..{self.slots} (call reset())")

    def context(self):
        """The policy context of the next slot of every trial (struct of arrays).

        Returns
        -------
        LineContext or PlaneContext
            Per-trial fields as arrays of shape (N,), run-wide fields as scalars (module
            docstring). The arrays are fresh copies.
        """
        self._check_open()
        run = self.setup
        n = self._slot + 1
        options = self.spec.options_for(run.params) if self.spec is not None else ()
        return context_struct(self.geometry, self.context_buffer().copy(), n, run.alpha,
                              run.x_star, options, run.k)

    def context_buffer(self) -> np.ndarray:
        """The per-trial context fields of the next slot, shape (len(fields), N) (rows: the
        geometry's ``simulation.batch.BatchKernels.fields``), without copies: the fast path
        of the Gymnasium environments. After the last slot it holds what the context of one
        more slot would be (the final observation). Overwritten by the next step."""
        return self._C

    def _designs(self, designs, what: str) -> np.ndarray:
        """Validated designs (``simulation.batch.check_designs``)."""
        return check_designs(designs, self.geometry, self._trials, what)

    def step(self, designs) -> np.ndarray:
        """Run the rest of the next slot of every trial with the given designs.

        Parameters
        ----------
        designs : array_like
            Line: shape (N,), x̆ (m); plane: (N, 2) (x̆, y̆, m) or (N, 3) (x̆, y̆, H̆, m).

        Returns
        -------
        ndarray, shape (N, trace columns)
            The slot's output rows (:attr:`outputs`).

        Raises
        ------
        ParameterError
            (a ValueError) for designs of the wrong shape or dtype, NaN or infinite designs,
            or a step after the last slot; nothing is changed then.
        """
        self._check_open()
        a = self._designs(designs, "designs")
        D = self._D
        fill_designs(D, a, self.geometry)
        run = self.setup
        n = self._slot + 1
        lq11, lq21, lq22 = run.lq
        with np.errstate(all="ignore"), self._threads():
            self._fns["step"](self._S, self._out, self._C, self._keys, n, D,
                              float(run.alpha), float(run.x_star), lq11, lq21, lq22, run.truth,
                              run.k, run.path, float(run.params.rate_threshold_bps_hz),
                              self._block_sums, self.sums[n])
        self._slot = n
        return self._out

    def run(self, policy: Callable | None = None,
            on_slot: Callable[[int, np.ndarray], None] | None = None) -> SteppedRun:
        """Step to the last slot with the batch policy (the run's, or ``policy``: a batch
        policy or any function ``f(ctx) -> designs``).

        ``on_slot(n, outputs)`` is called after each slot (e.g. to keep traces).
        """
        fn, what = None, "designs"
        if policy is not None:
            specs = getattr(policy, "__uavisac_policies__", ())
            fn = policy
            what = f"designs of policy {getattr(policy, '__name__', 'policy')!r}"
            for s in specs:
                if s.geometry == self.geometry:
                    fn = s.function
        elif self.spec is not None:
            fn = self.spec.function
            what = f"designs of policy {self.spec.ref!r}"
        if fn is None:
            raise ParameterError("policy=None is not allowed without a run policy; allowed: a "
                                 "batch policy")
        while not self.done:
            designs = fn(self.context())
            self.step(self._designs(designs, what))
            if on_slot is not None:
                on_slot(self._slot, self._out)
        return self


# ------------------------------------------------------------------ the Monte Carlo route
def _warm_up(run) -> float:
    """Compile (or load from the cache) the stepped loops of ``run``'s geometry by one slot of
    one trial with the design η (no policy call); its wall time, s."""
    t0 = time.perf_counter()
    one = SteppedRun(run.params, run.scenario.replace(slots=1), None, run.alpha, 1, run.seed)
    ctx = one.context()
    one.step(get_geometry(one.geometry).batch.keep(ctx))
    return time.perf_counter() - t0


def run_batch_montecarlo(run, trials: int, ids: Sequence[int], progress=None,
                         threads: int | None = None, checkpoint=None, t_start=None):
    """``run_montecarlo`` of a batch policy (its set-up ``run``, ``simulation.setup``):
    groups of :data:`GROUP_TRIALS` trials on the stepped engine, the sums added in block
    order (the Monte Carlo engine's statistics), traces of the trials ``ids``, the running
    sums checkpointed after every group."""
    from uavisac.engine.montecarlo import (
        MonteCarloResult,
        _load_checkpoint,
        _run_identity,
        _save_checkpoint,
        nees_dof,
        stats_from_sums,
    )
    from uavisac.simulation.schema import trace_schema

    t_start = time.perf_counter() if t_start is None else t_start
    params, scenario, n_slots = run.params, run.scenario, run.slots
    nf = len(trace_schema(run.geometry))
    traces = np.full((len(ids), n_slots + 1, nf), np.nan)
    totals = np.zeros((n_slots + 1, N_ACC))
    start = 0
    if checkpoint is not None:
        run_id = _run_identity(params, scenario, run.spec, run.alpha, trials, run.seed,
                               list(ids), run.path)
        start = _load_checkpoint(checkpoint, run_id, totals, traces)
    n_threads = numba.get_num_threads()
    if threads is not None:
        threads = _check_int("threads", threads, 1)
        if threads > numba.config.NUMBA_NUM_THREADS:
            raise ParameterError(f"threads={threads} out of range; allowed: 1.."
                                 f"{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(threads)
    use_threads = numba.get_num_threads()
    loop_s = 0.0
    try:
        compile_s = _warm_up(run)
        first = start
        stepped = None
        while first < trials:
            n = min(GROUP_TRIALS, trials - first)
            if stepped is None or stepped.trials != n:
                stepped = SteppedRun(params, scenario, run.spec, run.alpha, n, run.seed,
                                     first_trial=first)
            stepped.reset(first_trial=first, sums=totals)
            local = [(j, t - first) for j, t in enumerate(ids) if first <= t < first + n]
            for j, i in local:
                traces[j, 0] = stepped.outputs[i, :nf]

            def keep(slot, out, local=local):
                for j, i in local:
                    traces[j, slot] = out[i, :nf]

            t_l = time.perf_counter()
            stepped.run(on_slot=keep)
            loop_s += time.perf_counter() - t_l
            totals[...] = stepped.sums  # the running totals, blocks added in order
            first += n
            if checkpoint is not None:
                _save_checkpoint(checkpoint, run_id, first, totals, traces)
            if progress is not None:
                progress(first * n_slots, trials * n_slots)
    finally:
        if threads is not None:
            numba.set_num_threads(n_threads)
    stats = stats_from_sums(totals, trials, params.slot_s, dof=nees_dof(run.geometry))
    stats.attrs.update(policy=run.policy, alpha=run.alpha, seed=int(run.seed), trials=trials,
                       params=json.dumps(params.to_dict()),
                       scenario=json.dumps(dataclasses.asdict(scenario)))
    steps = (trials - start) * n_slots
    return MonteCarloResult(
        stats=stats, sums=totals, traces=traces, trace_trials=tuple(ids), params=params,
        scenario=scenario, policy=run.policy, alpha=float(run.alpha), seed=int(run.seed),
        trials=trials, slots=n_slots, threads=use_threads,
        trial_steps_per_s=steps / loop_s if loop_s > 0 else math.inf,
        compile_s=compile_s, wall_s=time.perf_counter() - t_start)


__all__ = ["GROUP_TRIALS", "MIN_TRIALS_PER_THREAD", "SteppedRun",
           "compiled", "run_batch_montecarlo"]
