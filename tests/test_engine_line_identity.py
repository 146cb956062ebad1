"""The line engine's numbers are a contract: bit for bit those of the trial loop it had on
main before the per-geometry split of the chunk loop (``lineperf``).

The reference below is that loop as it was (one compiled function calling the line slot
kernels ``init_trial`` / ``closed_loop_slot`` and the accumulator per slot, blocks of
:data:`~uavisac.engine.montecarlo.BLOCK` trials summed in order), written out in the test
and compiled with the engine's fast-math flags, serially. On main (commit 8a56dde, before
the split) the engine's sums and traces equaled it bit for bit for every case here; a
change of the engine's loop structure that changed any bit of the line results fails it.
The reference is compiled in the test process without numba's on-disk cache, so it always
follows the current kernel sources.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from uavisac.engine import montecarlo as mc
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.simulation.closed_loop import N_FIELDS, N_STATE, closed_loop_slot, init_trial
from uavisac.simulation.random import trial_key
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.setup import prepare_run


@numba.njit(error_model="numpy", fastmath=mc.FASTMATH)
def _reference_line_loop(n_trials, n_slots, key, policy, alpha, x_star, lq11, lq21, lq22,
                         truth, k, init, gamma, path, traced, trace):
    sums = np.zeros((n_slots + 1, mc.N_ACC))
    S = np.empty(N_STATE)
    out = np.empty(N_FIELDS)
    for lo in range(0, n_trials, mc.BLOCK):
        acc = np.zeros((n_slots + 1, mc.N_ACC))
        for trial in range(lo, min(lo + mc.BLOCK, n_trials)):
            tkey = trial_key(key, np.uint64(trial))
            init_trial(S, out, tkey, init[0], init[1], init[2], init[3], init[4], init[5],
                       init[6], k)
            mc._accumulate(acc[0], out, gamma, k.max_speed_mps)
            if trial == traced:
                trace[0, :] = out
            for n in range(1, n_slots + 1):
                closed_loop_slot(S, out, tkey, n, policy, alpha, x_star, lq11, lq21, lq22, k,
                                 path[n, 0], path[n, 1], truth)
                mc._accumulate(acc[n], out, gamma, k.max_speed_mps)
                if trial == traced:
                    trace[n, :] = out
        sums += acc
    return sums


def reference(scenario, policy, seed, trials, traced):
    run = prepare_run(None, scenario, policy, None, seed)
    trace = np.full((run.slots + 1, N_FIELDS), np.nan)
    sums = _reference_line_loop(
        trials, run.slots, run.key, run.code, float(run.alpha), float(run.x_star), *run.lq,
        run.truth, run.k, np.concatenate([run.init, run.p0]),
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


@pytest.mark.slow  # the reference loop compiles the line kernels once (~12-25 s, not cached)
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
    np.testing.assert_array_equal(res.sums, sums)
    np.testing.assert_array_equal(res.trace(traced), trace)
