"""Write ``contract_8ac7dee.npz``: the engine's per-slot sums and one trace, and one
``simulate`` trace, of every contract case (:mod:`contract_cases`), on the code it is run
with. It was run on commit 8ac7dee (the code before the open core: policies as integer codes
inside the kernels), so the file holds that code's numbers; ``tests/test_contract.py``
requires today's code to reproduce them bit for bit.

Usage, from a checkout of that commit: ``python tests/data/make_contract.py OUT.npz``.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from contract_cases import CASES, scenario_of  # noqa: E402

from uavisac.engine.montecarlo import run_montecarlo  # noqa: E402
from uavisac.params import SystemParams  # noqa: E402
from uavisac.simulation.simulator import simulate  # noqa: E402

out = {}
for name, pol, par, scen, seed in CASES:
    params = SystemParams(**par) if par else None
    sc = scenario_of(scen)
    r = run_montecarlo(params=params, scenario=sc, policy=pol, trials=130, seed=seed,
                       trace_trials=(129,), threads=2)
    s = simulate(params=params, scenario=sc, policy=pol, seed=seed, trial=5)
    out[name + "/sums"] = r.sums[:, :21]
    out[name + "/trace"] = r.trace(129)
    out[name + "/simulate"] = np.asarray(s.trace)
    print(name, flush=True)
np.savez_compressed(sys.argv[1], **out)
