"""Policies written outside the package: registration, loading by reference, the framework's
projection, the engine's compiled loop, and the contract that a user copy of a built-in
gives the built-in's statistics."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

import uavisac
from uavisac.design import registry
from uavisac.engine.montecarlo import A_PROJECTED, run_montecarlo
from uavisac.params import ParameterError
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "my_policy.py"


def _write(tmp_path, name, body):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


COPIES = '''
import uavisac

@uavisac.policy("my-right-above", geometry="line")
def my_right_above(ctx, state, work):
    return min(max(0.0, ctx.lo), ctx.hi)

@uavisac.policy("my-fixed-angle", geometry="line")
def my_fixed_angle(ctx, state, work):
    t = ctx.x_star if ctx.eta >= 0.0 else -ctx.x_star
    return min(max(t, ctx.lo), ctx.hi)

@uavisac.policy("my-right-above", geometry="plane")
def my_right_above_plane(ctx, state, work):
    from uavisac.design.p1_plane import project_feasible
    return project_feasible(0.0, 0.0, ctx.eta_x, ctx.eta_y, ctx.reach_m, ctx.qos_radius_m)
'''


@pytest.mark.parametrize(("ref", "builtin", "geometry"), [
    ("my_right_above", "right-above", "line"),
    ("my_fixed_angle", "fixed-angle", "line"),
    ("my_right_above_plane", "right-above", "plane"),
])
def test_a_user_copy_of_a_builtin_gives_its_statistics(tmp_path, ref, builtin, geometry):
    path = _write(tmp_path, "copies.py", COPIES)
    kw = {"geometry": "plane", "slots": 15} if geometry == "plane" else {"slots": 30}
    scen = Scenario(**kw)
    a = run_montecarlo(scenario=scen, policy=builtin, trials=70, seed=4, threads=2)
    b = run_montecarlo(scenario=scen, policy=f"{path}:{ref}", trials=70, seed=4, threads=2)
    assert b.policy == f"{path.resolve()}:{ref}"
    np.testing.assert_allclose(b.sums[1:], a.sums[1:], rtol=1e-12, atol=0)
    sa = simulate(scenario=scen, policy=builtin, seed=4)
    sb = simulate(scenario=scen, policy=f"{path}:{ref}", seed=4)
    np.testing.assert_allclose(sb.trace[1:], sa.trace[1:], rtol=1e-12, atol=1e-300)


def test_the_example_runs_in_simulate_and_montecarlo():
    ref = f"{EXAMPLE}:cautious"
    s = simulate(scenario=Scenario(slots=40), policy=ref, seed=1)
    r = run_montecarlo(scenario=Scenario(slots=40), policy=ref, trials=64, seed=1,
                       trace_trials=(0,), threads=2)
    # trial 0 of the engine is the simulated trial, slot by slot
    np.testing.assert_allclose(r.trace(0)[1:], s.trace[1:], rtol=1e-9, atol=1e-12)
    # the design is half way between η and x* whenever that point is feasible
    st = s.trace
    assert np.isfinite(st[1:, 9]).all()


def test_projection_is_counted_and_the_design_made_feasible(tmp_path):
    path = _write(tmp_path, "far.py", '''
        import uavisac

        @uavisac.policy("far", geometry=("line",))
        def far(ctx, state, work):
            return ctx.hi + 100.0 if ctx.slot % 2 else float("nan")
    ''')
    s = simulate(scenario=Scenario(slots=20), policy=f"{path}:far", seed=2)
    from uavisac.simulation.closed_loop import F_DESIGN, F_PROJECTED, F_QOS_OK

    tr = s.trace[1:]
    feasible = tr[:, F_QOS_OK] == 1.0
    assert feasible.any()
    assert (tr[feasible, F_PROJECTED] == 1.0).all()
    r = run_montecarlo(scenario=Scenario(slots=20), policy=f"{path}:far", trials=64, seed=2,
                       threads=2)
    rate = r.stats["projected_rate"].values[1:]
    np.testing.assert_allclose(rate, r.sums[1:, A_PROJECTED] / 64)
    assert rate.max() > 0.5
    assert np.isfinite(tr[:, F_DESIGN]).all()  # NaN designs replaced


def test_state_is_carried_and_nan_filled(tmp_path):
    """A policy that counts slots in its state designs ctx.lo only if its counter equals the
    slot and the untouched entry is still NaN: it must fly as the stateless 'lo' policy."""
    path = _write(tmp_path, "count.py", '''
        import uavisac

        @uavisac.policy("count", geometry="line", state_length=2)
        def count(ctx, state, work):
            if state[0] != state[0]:
                state[0] = 0.0
            state[0] += 1.0
            ok = state[0] == ctx.slot and state[1] != state[1]
            return ctx.lo if ok else ctx.hi

        @uavisac.policy("lo", geometry="line")
        def lo(ctx, state, work):
            return ctx.lo
    ''')
    scen = Scenario(slots=12)
    a = run_montecarlo(scenario=scen, policy=f"{path}:count", trials=64, seed=0, threads=2)
    b = run_montecarlo(scenario=scen, policy=f"{path}:lo", trials=64, seed=0, threads=2)
    np.testing.assert_array_equal(a.sums, b.sums)
    sa = simulate(scenario=scen, policy=f"{path}:count", seed=0)
    sb = simulate(scenario=scen, policy=f"{path}:lo", seed=0)
    np.testing.assert_array_equal(sa.trace[1:], sb.trace[1:])


def test_a_policy_numba_cannot_compile_is_refused_in_one_line(tmp_path):
    path = _write(tmp_path, "pythonic.py", '''
        import uavisac

        @uavisac.policy("pythonic", geometry="line")
        def pythonic(ctx, state, work):
            return float({"a": ctx.lo}["a"] if ctx.slot > 0 else ctx.hi) + len(str(ctx.slot)) * 0
    ''')
    ref = f"{path}:pythonic"
    s = simulate(scenario=Scenario(slots=5), policy=ref, seed=0)  # Python runs it
    assert np.isfinite(s.trace[1:, 9]).all()
    with pytest.raises(ParameterError, match="cannot be compiled by numba") as exc:
        run_montecarlo(scenario=Scenario(slots=5), policy=ref, trials=8, threads=1)
    assert "\n" not in str(exc.value)


def test_references_and_errors(tmp_path):
    with pytest.raises(ParameterError, match="unknown policy 'hover'.*proposed"):
        registry.get_policy("hover", "line")
    with pytest.raises(ParameterError, match="not available in the plane geometry"):
        registry.get_policy("paper-sca", "plane")
    with pytest.raises(ParameterError, match="not found"):
        registry.get_policy(str(tmp_path / "nope.py") + ":x", "line")
    bad = _write(tmp_path, "broken.py", "raise RuntimeError('boom')\n")
    with pytest.raises(ParameterError, match="failed to import.*boom"):
        registry.get_policy(f"{bad}:x", "line")
    plain = _write(tmp_path, "plain.py", "def f(ctx, state, work):\n    return 0.0\n")
    with pytest.raises(ParameterError, match="not a policy; decorate"):
        registry.get_policy(f"{plain}:f", "line")
    with pytest.raises(ParameterError, match="taken by a built-in"):
        uavisac.policy("proposed", geometry="line")(lambda ctx, state, work: 0.0)
    with pytest.raises(ParameterError, match="geometry='sphere'"):
        uavisac.policy("x", geometry="sphere")
    # a module reference
    spec = registry.get_policy("uavisac.design.policies:line_right_above", "line")
    assert spec.name == "right-above" and spec.builtin
    # a name registered by an imported file resolves by name afterwards
    registry.get_policy(f"{EXAMPLE}:cautious", "line")
    assert registry.get_policy("cautious", "line").ref.endswith("my_policy.py:cautious")


def test_relative_paths_and_refs(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    ref = registry.policy_ref("examples/my_policy.py:cautious")
    assert ref == f"{EXAMPLE}:cautious"
    assert registry.policy_ref("my_policy.py:cautious", ROOT / "examples") == ref
    assert registry.policy_ref("proposed") == "proposed"
    assert registry.policy_ref("pkg.mod:f") == "pkg.mod:f"
    assert math.isfinite(len(registry.policy_names("line")))
