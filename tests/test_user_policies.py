"""Policies written outside the package: registration, loading by reference, the framework's
projection, the engine's compiled loop, and the contract that a user copy of a built-in
gives the built-in's statistics."""

from __future__ import annotations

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
from uavisac.design.p1_plane import project_feasible

@uavisac.policy("my-right-above", geometry="line")
def my_right_above(ctx, state, work):
    return min(max(0.0, ctx.lo), ctx.hi)

@uavisac.policy("my-fixed-angle", geometry="line")
def my_fixed_angle(ctx, state, work):
    t = ctx.x_star if ctx.eta >= 0.0 else -ctx.x_star
    return min(max(t, ctx.lo), ctx.hi)

@uavisac.policy("my-right-above", geometry="plane")
def my_right_above_plane(ctx, state, work):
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
    assert np.isfinite(s.trace[1:, 9]).all()  # designed positions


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
    assert s.summary()["metrics"]["projected_slots"] == int(feasible.sum())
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
            import math  # numba compiles no import statement

            return math.fsum([ctx.lo])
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
    # the built-ins first, in their order; paper-sca is not a plane policy
    assert registry.policy_names("line")[:5] == [n for n, g in registry.BUILTIN_POLICIES.items()
                                                 if "line" in g]
    assert "paper-sca" not in registry.policy_names("plane")


def test_an_installed_package_adds_policies_through_entry_points(tmp_path, monkeypatch):
    """A distribution on sys.path whose entry-point group ``uavisac.policies`` names a
    policy: found by name, loaded on demand, listed by ``uavisac policies``."""
    (tmp_path / "fakepkg_policies.py").write_text(textwrap.dedent('''
        import uavisac

        @uavisac.policy("ep-hover", geometry="line", doc="keep the velocity")
        def hover(ctx, state, work):
            return ctx.eta
    '''))
    dist = tmp_path / "fakepkg-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fakepkg\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[uavisac.policies]\nep-hover = fakepkg_policies:hover\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    importlib.invalidate_caches()
    spec = registry.get_policy("ep-hover", "line")
    assert spec.name == "ep-hover" and spec.ref == "fakepkg_policies:hover"
    assert "ep-hover" in {s.name for s in registry.all_policies()}
    s = simulate(scenario=Scenario(slots=5), policy="ep-hover", seed=0)
    from uavisac.simulation.closed_loop import F_UAV_VEL

    # hovering: the UAV's velocity is 0 in every feasible slot
    assert np.allclose(s.trace[1:, F_UAV_VEL], 0.0, atol=1e-12)


def test_cli_runs_a_user_policy_and_refuses_bad_references(tmp_path, capsys):
    from uavisac.cli.main import main

    main(["simulate", "--policy", f"{EXAMPLE}:cautious", "--slots", "5", "--out",
          str(tmp_path / "s")])
    summary = (tmp_path / "s" / "summary.json").read_text()
    assert "my_policy.py:cautious" in summary
    main(["montecarlo", "--policy", f"{EXAMPLE}:cautious", "--slots", "5", "--trials", "64",
          "--out", str(tmp_path / "m")])
    assert (tmp_path / "m" / "stats.csv").read_text().splitlines()[0].endswith(
        "projected_rate")
    capsys.readouterr()
    for bad in ("hover", f"{tmp_path}/none.py:f", "paper-sca --geometry plane"):
        argv = ["simulate", "--slots", "3", "--out", str(tmp_path / "x"), "--policy",
                *bad.split()]
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err


def test_sweep_policy_axis_with_a_path_relative_to_the_spec(tmp_path):
    from uavisac.sweep.spec import load_spec

    (tmp_path / "mine.py").write_text(EXAMPLE.read_text())
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text('trials = 64\nslots = 5\n[grid]\npolicy = ["proposed", '
                         '"mine.py:cautious"]\n')
    spec = load_spec(spec_file)
    assert spec.point(1).policy == f"{(tmp_path / 'mine.py').resolve()}:cautious"
    assert spec.point(1).values["policy"] == "mine.py:cautious"
    assert "policy_sources" in spec.canonical()
    bad = tmp_path / "bad.toml"
    bad.write_text('trials = 64\nslots = 5\n[grid]\npolicy = ["nothere.py:f"]\n')
    with pytest.raises(ParameterError, match="policy=nothere.py:f"):
        load_spec(bad)
