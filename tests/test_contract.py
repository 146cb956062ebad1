"""The results contract: every built-in policy's engine statistics and simulate traces are
bit for bit those of the code before the open core (commit 8ac7dee).

The reference numbers (``tests/data/contract_8ac7dee.npz``) were computed by that commit's
code, which ran policies as integer codes inside the kernels, by
``tests/data/make_contract.py``; today's code runs them as registered policy kernels through
the design framework (``design.step``). 26 cases: the five line and four plane built-ins
under CV, bounded-speed, given-path, turning and climbing truths.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "data"))
from contract_cases import CASES, scenario_of  # noqa: E402

from uavisac.engine.montecarlo import ACC_FIELDS, run_montecarlo  # noqa: E402
from uavisac.params import SystemParams  # noqa: E402
from uavisac.simulation.simulator import simulate  # noqa: E402

REF = np.load(Path(__file__).parent / "data" / "contract_8ac7dee.npz")
#: The per-slot sums of 8ac7dee (the 21 columns before ``projected``).
N_OLD = 21


def _inputs(case):
    name, pol, par, scen, seed = case
    return name, pol, (SystemParams(**par) if par else None), scenario_of(scen), seed


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_engine_statistics_bit_for_bit(case):
    name, pol, params, scen, seed = _inputs(case)
    r = run_montecarlo(params=params, scenario=scen, policy=pol, trials=130, seed=seed,
                       trace_trials=(129,), threads=2)
    assert ACC_FIELDS[N_OLD] == "projected"
    np.testing.assert_array_equal(r.sums[:, :N_OLD], REF[name + "/sums"])
    ref_trace = REF[name + "/trace"]
    np.testing.assert_array_equal(r.trace(129)[:, :ref_trace.shape[1]], ref_trace)
    assert (r.sums[1:, 0] > 0).all()  # a real run
    assert (r.sums[1:, N_OLD] == 0).all()  # built-ins design inside the feasible set


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_simulate_trace_bit_for_bit(case):
    name, pol, params, scen, seed = _inputs(case)
    tr = simulate(params=params, scenario=scen, policy=pol, seed=seed, trial=5).trace
    ref = REF[name + "/simulate"]
    np.testing.assert_array_equal(tr[:, :ref.shape[1]], ref)
