"""Issue 17, defects 4, 5, 6 and the newcomer items: one precedence rule for values given
twice, plane-only parameters on the line, sweep geometry conflicts, ``--scenario-param``,
``simulate --quiet`` and the order of ``uavisac --help``.

In-process (``main([...])``) and small: every refusal happens before any run starts; the few
runs are line ``simulate`` runs of a few slots (NumPy, no engine compile).
"""

from __future__ import annotations

import json

import pytest

from uavisac.cli.common import resolve_run_inputs
from uavisac.cli.main import COMMAND_ORDER, main
from uavisac.params import PLANE_ONLY_PARAMS, ParameterError, SystemParams, merge_sources
from uavisac.sweep import parse_spec
from uavisac.sweep.views import parse_sel


def _run(capsys, args):
    """(exit status, stdout, stderr lines) of ``uavisac ARGS`` in this process."""
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.out, cap.err.splitlines()


def _refused(capsys, args, *needles):
    code, _, err = _run(capsys, args)
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("uavisac: error: "), err
    for n in needles:
        assert n in err[0], (n, err[0])
    return err[0]


# ------------------------------------------------------------------- defect 4: precedence
@pytest.mark.parametrize("command", ["optimal-state", "steady-state"])
def test_flag_and_param_with_different_values_refused_naming_both(capsys, command):
    line = _refused(capsys, [command, "--alpha", "0.2", "--param", "alpha=0.9"],
                    "alpha", "given twice", "0.2", "0.9")
    assert "--alpha" in line and "--param alpha=0.9" in line
    _refused(capsys, [command, "--altitude", "40", "--param", "altitude_m=60"],
             "altitude_m", "--altitude", "--param altitude_m=60")


@pytest.mark.parametrize("command", ["optimal-state", "steady-state"])
def test_flag_and_param_with_the_same_value_accepted(capsys, command):
    code, out, _ = _run(capsys, [command, "--alpha", "0.2", "--param", "alpha=0.20",
                                 "--json"])
    assert code == 0 and json.loads(out)["alpha"] == 0.2


@pytest.mark.parametrize("args,option", [
    (["optimal-state", "--alpha", "0.2", "--alpha", "0.9"], "--alpha"),
    (["optimal-state", "--alpha=0.2", "--alpha", "0.9"], "--alpha"),
    (["steady-state", "--altitude", "40", "--altitude=60"], "--altitude"),
    (["steady-state", "--geometry", "line", "--geometry", "plane"], "--geometry"),
])
def test_repeated_option_with_different_values_refused(capsys, args, option):
    _refused(capsys, args, f"option {option} is given twice", "give it once")


def test_repeated_option_refused_before_anything_is_written(capsys, tmp_path):
    out = tmp_path / "run"
    _refused(capsys, ["simulate", "--policy", "proposed", "--policy", "right-above",
                      "--slots", "2", "--out", out], "--policy", "proposed", "right-above")
    assert not out.exists()
    _refused(capsys, ["montecarlo", "--trials", "64", "--trials", "128", "--out", out],
             "--trials")
    assert not out.exists()


def test_repeated_option_with_the_same_value_accepted(capsys):
    code, out, _ = _run(capsys, ["optimal-state", "--alpha", "0.5", "--alpha", ".5",
                                 "--json"])
    assert code == 0 and json.loads(out)["alpha"] == 0.5


def test_repeated_sel_refused_same_accepted():
    assert parse_sel(["altitude_m=30", "altitude_m=30.0"]) == {"altitude_m": "30"}
    with pytest.raises(ParameterError, match="--sel altitude_m is given twice"):
        parse_sel(["altitude_m=30", "altitude_m=50"])
    with pytest.raises(ParameterError, match="--sel policy is given twice"):
        parse_sel(["policy=proposed", "policy=right-above"])


def test_scenario_file_top_level_and_params_same_value_accepted(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text("alpha = 0.3\n[params]\nalpha = 0.3\n")
    assert resolve_run_inputs(cfg, None, None, None, None, None).alpha == 0.3
    cfg.write_text("alpha = 0.3\n[params]\nalpha = 0.4\n")
    with pytest.raises(ParameterError) as exc:
        resolve_run_inputs(cfg, None, None, None, None, None)
    msg = str(exc.value)
    assert "given twice" in msg and "top level" in msg and "[params]" in msg
    assert "0.3" in msg and "0.4" in msg
    # the same slip in a sweep spec's scenario file
    with pytest.raises(ParameterError, match="given twice"):
        parse_spec({"trials": 1, "scenario": str(cfg), "grid": {"altitude_m": [50]}})


def test_command_line_overrides_the_file(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text("alpha = 0.3\nobject_speed_tau_s = 2.0\n[params]\naltitude_m = 70\n")
    inputs = resolve_run_inputs(cfg, ["altitude_m=80"], None, 0.6, None, None,
                                scenario_param=["object_speed_tau_s=5"])
    assert (inputs.alpha, inputs.params.altitude_m) == (0.6, 80.0)
    assert inputs.scenario.object_speed_tau_s == 5.0


def test_merge_sources_rule():
    file_level = [("file top", {"alpha": 0.3}), ("file [params]", {"alpha": 0.3, "a1": 2})]
    cli_level = [("--alpha", {"alpha": 0.7})]
    assert merge_sources(file_level, cli_level) == {"alpha": 0.7, "a1": 2}
    with pytest.raises(ParameterError, match=r"0.7 \(--alpha\) and 0.8 \(--param alpha=0.8\)"):
        merge_sources(file_level, [*cli_level, ("--param alpha=0.8", {"alpha": 0.8})])


# ------------------------------------------------------- defect 5: plane-only on the line
@pytest.mark.parametrize("name,value", [("max_climb_mps", 2.0), ("a4", 3.0),
                                        ("min_altitude_m", 20.0), ("max_altitude_m", 200.0)])
def test_plane_only_parameter_on_the_line_refused(capsys, tmp_path, name, value):
    out = tmp_path / "r"
    _refused(capsys, ["simulate", "--slots", "2", "--param", f"{name}={value:g}", "--out",
                      out], name, "plane geometry only", "geometry='line'")
    assert not out.exists()
    _refused(capsys, ["optimal-state", "--param", f"{name}={value:g}"], name, "plane")
    _refused(capsys, ["steady-state", "--param", f"{name}={value:g}"], name, "plane")
    cfg = tmp_path / "s.toml"
    cfg.write_text(f"[params]\n{name} = {value}\n")
    with pytest.raises(ParameterError, match=f"{name}.*plane geometry only"):
        resolve_run_inputs(cfg, None, None, None, None, None)
    # the same in the plane geometry is a valid input
    inputs = resolve_run_inputs(cfg, None, None, None, None, None, geometry="plane",
                                altitude=60.0)
    assert getattr(inputs.params, name) == value


def test_plane_only_defaults_may_be_given_explicitly(capsys, tmp_path):
    defaults = SystemParams()
    items = [f"{n}={getattr(defaults, n)!r}" for n in PLANE_ONLY_PARAMS]
    inputs = resolve_run_inputs(None, items, None, None, None, None)
    assert inputs.params == defaults
    code, out, _ = _run(capsys, ["steady-state", "--json",
                                 *[a for i in items for a in ("--param", i)]])
    assert code == 0, out


def test_plane_only_axis_on_the_line_sweep_refused():
    with pytest.raises(ParameterError, match=r"a4=2: parameter a4=2.0 applies to the plane"):
        parse_spec({"trials": 1, "grid": {"a4": [1.0, 2.0]}})
    with pytest.raises(ParameterError, match=r"geometry=line, max_climb_mps=1"):
        parse_spec({"trials": 1, "grid": {"geometry": ["line", "plane"],
                                          "max_climb_mps": [0.0, 1.0]}})
    # on the plane the same axis is a sweep, and its default alone is fine on the line
    spec = parse_spec({"trials": 1, "geometry": "plane", "grid": {"a4": [1.0, 2.0]}})
    assert spec.n_points == 2
    parse_spec({"trials": 1, "grid": {"a4": [1.0], "altitude_m": [40, 50]}})


# ------------------------------------------------------------ defect 6: sweep geometry
def test_sweep_geometry_conflicts_refused(capsys, tmp_path):
    spec = tmp_path / "g.toml"
    spec.write_text('trials = 1\nslots = 2\n[grid]\ngeometry = ["line", "plane"]\n')
    line = _refused(capsys, ["sweep", spec, "--geometry", "line", "--out",
                             tmp_path / "s.zarr"], "--geometry 'line'", "contradicts",
                    "[line, plane]")
    assert "Traceback" not in line and not (tmp_path / "s.zarr").exists()
    with pytest.raises(ParameterError, match="spec geometry 'plane' contradicts"):
        parse_spec({"trials": 1, "geometry": "plane", "grid": {"geometry": ["line"]}})
    # agreeing values are no conflict
    assert parse_spec({"trials": 1, "geometry": "line",
                       "grid": {"geometry": ["line"]}}).n_points == 1


# ------------------------------------------------------------------ --scenario-param
def test_scenario_param_sets_scenario_keys(capsys, tmp_path):
    out = tmp_path / "run"
    code, _, err = _run(capsys, ["simulate", "--slots", "3", "--scenario-param",
                                 "object_speed_tau_s=5", "--scenario-param", "uav_pos_m=-10",
                                 "--out", out])
    assert code == 0, err
    scen = json.loads((out / "summary.json").read_text())["scenario"]
    assert scen["object_speed_tau_s"] == 5.0 and scen["uav_pos_m"] == -10.0
    assert scen["object_vel_mps"] == 10.0  # the others keep their defaults


@pytest.mark.parametrize("item,needles", [
    ("object_speed_tau=5", ("unknown scenario key", "object_speed_tau_s")),
    ("object_speed_tau_s=fast", ("object_speed_tau_s", "not a number")),
    ("object_speed_tau_s=-1", ("object_speed_tau_s=-1", "allowed")),
    ("object_turn_rate_dps=5", ("object_turn_rate_dps", "plane geometry only")),
    ("slots=5", ("--slots",)),
    ("object_speed_tau_s", ("NAME=VALUE",)),
])
def test_scenario_param_validated(capsys, tmp_path, item, needles):
    out = tmp_path / "run"
    _refused(capsys, ["simulate", "--slots", "2", "--scenario-param", item, "--out", out],
             *needles)
    assert not out.exists()


def test_scenario_param_twice_refused_naming_both(capsys, tmp_path):
    _refused(capsys, ["montecarlo", "--trials", "1", "--scenario-param", "prior_std_pos_m=1",
                      "--scenario-param", "prior_std_pos_m=2", "--out", tmp_path / "m"],
             "scenario key prior_std_pos_m is given twice", "prior_std_pos_m=1",
             "prior_std_pos_m=2")


def test_outrun_warning_says_how_to_set_the_key():
    import numpy as np

    from uavisac.checks import assess

    n = 5
    h = assess(np.ones(n), np.ones(n), np.ones(n), np.ones(n), np.full(n, 2.0), 100,
               outrun=(0.5, "the trials", 30.0))
    assert any("--scenario-param object_speed_tau_s=" in w for w in h.warnings)


# ------------------------------------------------------------- simulate --quiet, --help
def test_simulate_quiet_drops_the_notes(capsys, tmp_path, monkeypatch):
    from uavisac import checks

    monkeypatch.setattr(checks, "LONG_JOB_S", 0.0)  # every run gets the duration note
    code, _, err = _run(capsys, ["simulate", "--slots", "2", "--out", tmp_path / "a"])
    assert code == 0 and any("note:" in ln for ln in err), err
    code, out, err = _run(capsys, ["simulate", "--slots", "2", "--quiet", "--out",
                                   tmp_path / "b"])
    assert code == 0 and err == [] and "summary.json" in out


def test_help_lists_commands_in_the_declared_order(capsys):
    code, out, _ = _run(capsys, ["--help"])
    assert code == 0
    rows = out.split("Commands:")[1].splitlines()
    names = [r.split()[0] for r in rows if r.startswith("  ") and not r.startswith("   ")]
    assert names == list(COMMAND_ORDER)
    assert names != sorted(names)  # deliberate, not alphabetical


def test_steady_state_of_a_geometry_without_one_refused(capsys):
    """The objects geometry has no steady-state bound (its descriptor has none): one line
    naming the geometries that have one."""
    _refused(capsys, ["steady-state", "--geometry", "objects"], "'objects'",
             "no steady-state bound", "allowed: line, plane")
