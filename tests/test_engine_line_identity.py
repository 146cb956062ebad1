"""The line engine's numbers are a contract: bit for bit those of a plain serial trial loop.

The reference below is the trial loop the engine had on main before the per-geometry split
of the chunk loop (``lineperf``): one compiled function calling the line slot kernels and
the accumulator per slot, blocks of :data:`~uavisac.engine.montecarlo.BLOCK` trials summed
in order, written out in the test and compiled with the engine's fast-math flags,
serially. Since the open core (policies as registered kernels) it calls the geometry
descriptor's kernels (``geom.init`` / ``geom.slot`` / ``geom.accumulate`` of
``simulation.geometry``) with the run's policy kernel, options and scratch memory
(``design.step.work_factory``), one reference function per policy, as the engine compiles
one chunk loop per policy. On main (commit 8a56dde, before the split) the engine's sums
and traces equaled it bit for bit for every case here; a change of the engine's chunking,
blocking or parallel structure that changed any bit of the line results fails it. All
accumulated columns (the 21 of before and the new ``projected``) and every trace column
(the new last one ``projected`` included) are compared. The reference is compiled in the
test process without numba's on-disk cache, so it always follows the current kernel
sources.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from uavisac.design.step import work_factory
from uavisac.engine import montecarlo as mc
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.simulation.closed_loop import F_PROJECTED, N_FIELDS
from uavisac.simulation.geometry import ACC_FIELDS
from uavisac.simulation.random import trial_key
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.setup import prepare_run

_REFERENCE_LOOPS: dict = {}


def _reference_line_loop(run):
    """The serial reference loop of the run set-up ``run``'s policy (compiled once per
    policy in this process, not cached on disk)."""
    key = run.spec
    if key in _REFERENCE_LOOPS:
        return _REFERENCE_LOOPS[key]
    geom = run.geom
    init_slot = geom.init
    run_slot = geom.slot
    accumulate = geom.accumulate
    kernel = run.kernel
    new_work = work_factory(run.spec)
    n_state = run.n_state
    n_out = geom.n_fields
    n_acc = mc.N_ACC
    block = mc.BLOCK

    @numba.njit(error_model="numpy", fastmath=mc.FASTMATH)
    def loop(n_trials, n_slots, key, alpha, x_star, options, lq11, lq21, lq22, truth, k,
             init, gamma, path, traced, trace):
        sums = np.zeros((n_slots + 1, n_acc))
        S = np.empty(n_state)
        out = np.empty(n_out)
        work = new_work()
        for lo in range(0, n_trials, block):
            acc = np.zeros((n_slots + 1, n_acc))
            for trial in range(lo, min(lo + block, n_trials)):
                tkey = trial_key(key, np.uint64(trial))
                init_slot(S, out, tkey, init, k)
                accumulate(acc[0], out, gamma, k.max_speed_mps)
                if trial == traced:
                    trace[0, :] = out
                for n in range(1, n_slots + 1):
                    run_slot(S, out, tkey, n, kernel, alpha, x_star, options, lq11, lq21,
                             lq22, truth, k, path, work)
                    accumulate(acc[n], out, gamma, k.max_speed_mps)
                    if trial == traced:
                        trace[n, :] = out
            sums += acc
        return sums

    _REFERENCE_LOOPS[key] = loop
    return loop


def reference(scenario, policy, seed, trials, traced):
    run = prepare_run(None, scenario, policy, None, seed)
    assert run.geom.n_fields == N_FIELDS
    trace = np.full((run.slots + 1, N_FIELDS), np.nan)
    sums = _reference_line_loop(run)(
        trials, run.slots, run.key, float(run.alpha), float(run.x_star), run.options,
        *run.lq, run.truth, run.k, np.concatenate([run.init, run.p0]),
        float(run.params.rate_threshold_bps_hz), run.path, traced, trace)
    return sums, trace


CASES = [
    ("proposed", 3, {}),
    ("paper-sca", 5, {}),
    ("fixed-angle", 2, {}),
    ("right-above", 9, {}),
    ("receding-horizon", 4, {}),
    ("proposed", 11, {"object_speed_tau_s": 5.0}),  # bounded-speed truth
    ("proposed", 6, {"trajectory": True}),           # a given path
]


@pytest.mark.slow  # the reference loop compiles once per policy (~12-25 s, not cached)
@pytest.mark.parametrize("policy,seed,extra", CASES)
def test_line_engine_bit_identical_to_the_reference_loop(policy, seed, extra, tmp_path):
    extra = dict(extra)
    if extra.pop("trajectory", False):
        csv = tmp_path / "path.csv"
        csv.write_text("time_s,position_m\n0,0\n5,45\n10,105\n20,190\n")
        extra["trajectory_csv"] = str(csv)
    scen = Scenario(slots=40, **extra)
    trials, traced = 130, 129  # three blocks, the last one partial
    res = run_montecarlo(scenario=scen, policy=policy, trials=trials, seed=seed,
                         trace_trials=(traced,), threads=min(2, numba.config.NUMBA_NUM_THREADS))
    sums, trace = reference(scen, policy, seed, trials, traced)
    assert (sums[1:, mc.A_SE_POS] > 0.0).all()  # a real run, not an empty one
    assert sums.shape == (41, 22) and len(ACC_FIELDS) == 22
    assert ACC_FIELDS[mc.A_PROJECTED] == "projected" and mc.A_PROJECTED == 21
    # the 21 accumulated columns of before, then the new "projected" count
    np.testing.assert_array_equal(res.sums[:, :21], sums[:, :21])
    np.testing.assert_array_equal(res.sums[:, mc.A_PROJECTED], sums[:, mc.A_PROJECTED])
    assert res.sums.shape == sums.shape
    # the trace, its new last column "projected" (0 or 1 after slot 0) included
    got = res.trace(traced)
    assert got.shape == trace.shape and F_PROJECTED == N_FIELDS - 1
    np.testing.assert_array_equal(got[:, :F_PROJECTED], trace[:, :F_PROJECTED])
    np.testing.assert_array_equal(got[:, F_PROJECTED], trace[:, F_PROJECTED])
    assert set(np.unique(trace[1:, F_PROJECTED])) <= {0.0, 1.0}
