"""The registry's contract, looped over every registered policy and every geometry it
claims (as scipy's tests loop over the methods of one result type): each runs in
``simulate`` and in the engine, the engine's trial i is ``simulate``'s trial i, the designs
are feasible (a built-in never needs the framework's projection), the statistics are finite,
and ``uavisac policies`` lists it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uavisac.design import registry
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate

SPECS = [s for s in registry.all_policies() if s.builtin]
#: engine vs simulate: rounding (1e-9), except the plane's iterative solvers, whose compiled
#: and NumPy runs stop their Newton refinement ~1e-8 m apart, carried by the closed loop
#: (``tests/test_plane_loop.py``: 1.6e-7 measured over 30 slots; here 3.5e-6 relative at
#: the worst entry, 4e-7 absolute)
TOL = {("plane", "proposed"): 1e-5, ("plane", "receding-horizon"): 1e-5}
IDS = [f"{s.geometry}-{s.name}" for s in SPECS]


def test_every_builtin_is_registered_for_the_geometries_it_claims():
    got = {(s.name, s.geometry) for s in SPECS}
    want = {(n, g) for n, gs in registry.BUILTIN_POLICIES.items() for g in gs}
    assert got == want
    assert ("paper-sca", "plane") not in got


def _scenario(spec):
    if spec.geometry == "objects":
        from uavisac.simulation.objects_loop import default_layout

        return Scenario(geometry="objects", slots=4, objects=default_layout(2))
    if spec.geometry == "plane":
        return Scenario(geometry="plane", slots=12, object_vy_mps=2.0)
    return Scenario(slots=25)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_policy_contract(spec):
    scen = _scenario(spec)
    s = simulate(scenario=scen, policy=spec.name, seed=11, trial=3)
    names = s.schema.names
    tr = s.trace[s.trace[:, 0] >= 1]  # slots 1..N (objects: one row per object)
    assert np.isfinite(tr[:, names.index("pcrb_weighted_actual")]).all()
    assert (tr[:, names.index("projected")] == 0.0).all()
    assert (tr[:, names.index("design_iters")] >= 0).all()
    if spec.geometry == "objects":
        # the engine runs of the objects geometry (one compile each) are in
        # tests/test_objects_loop.py (proposed, fixed-angle, uniform: engine = simulate)
        return
    r = run_montecarlo(scenario=scen, policy=spec.name, trials=64, seed=11, trace_trials=(3,),
                       threads=2)
    assert r.policy == spec.ref == spec.name
    # the bounds at the design are left out: right-above designs exactly the nadir, where the
    # measurement CRB is singular (trace_Mm_pred ~1e28-1e30 compiled, inf in NumPy) and the
    # plane's predicted PCRB ill-conditioned (compiled and NumPy differ there; the same on
    # 8ac7dee); the actual PCRBs, the estimates and the flight are compared
    keep = [i for i, n in enumerate(names) if not n.endswith("_pred")]
    tol = TOL.get((spec.geometry, spec.name), 1e-9)
    np.testing.assert_allclose(r.trace(3)[1:, keep], tr[:, keep], rtol=tol, atol=tol * 1e-3)
    st = r.stats.isel(slot=slice(1, None))
    assert float(st["projected_rate"].max()) == 0.0
    for v in ("rmse_pos_m", "mean_pcrb_weighted_actual", "mean_design_iters", "nees_mean"):
        assert np.isfinite(st[v].values).all(), v
    summary = r.summary()["metrics"]
    assert summary["projected_rate"] == 0.0


def test_policies_command_lists_every_policy(capsys):
    from uavisac.cli.main import main

    main(["policies", "--json"])  # exit 0 (a failure raises SystemExit)
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    by_name = {r["name"]: r for r in rows}
    for s in SPECS:
        assert s.geometry in by_name[s.name]["geometries"]
        assert by_name[s.name]["origin"] == "built-in" and by_name[s.name]["doc"]
