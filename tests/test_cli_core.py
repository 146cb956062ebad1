"""Tests of ``uavisac optimal-state`` and ``uavisac params`` (uavisac.cli.core)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import lightness
from uavisac.cli.main import main
from uavisac.params import PARAM_SPECS, SystemParams

_SCRIPT = Path(sys.executable).with_name("uavisac")
UAVISAC = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "uavisac.cli.main"]
KEYS = ["x_star_m", "v_star_mps", "phi_star_deg", "crb_pos_m2", "crb_vel_m2ps2",
        "rate_bps_hz"]


def _run(args):
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run([*UAVISAC, *args], capture_output=True, text=True, env=env,
                          timeout=60)


def _json(capsys, args):
    main(args)
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    return json.loads(out)


def test_optimal_state_json_keys_and_alpha0_values(capsys):
    d = _json(capsys, ["optimal-state", "--alpha", "0", "--json"])
    assert list(d)[:6] == KEYS
    assert d["x_star_m"] == pytest.approx(50 / math.sqrt(2), rel=1e-12)
    assert d["v_star_mps"] == 0.0
    assert d["phi_star_deg"] == pytest.approx(math.degrees(math.atan(math.sqrt(2))), rel=1e-12)
    # CRB_v(x, 0) = σ_3²/ν² = a_3² c² d⁶ / (4 K f_c² x²), K by hand from the paper's table
    k = 10.0 * 1e4 * 1024 * (1e-4 * 100 / (64 * math.pi**3)) / 1e-11
    x = 50 / math.sqrt(2)
    d2 = x * x + 2500
    assert d["crb_vel_m2ps2"] == pytest.approx(600**2 * 9e16 * d2**3 / (4 * k * 9e20 * x * x),
                                               rel=1e-10)
    snr = 10 * 32 * 1e-4 / (16 * math.pi**2 * 1e-11 * d2)
    assert d["rate_bps_hz"] == pytest.approx(math.log2(1 + snr), rel=1e-12)


def test_optimal_state_options_and_params(capsys):
    d = _json(capsys, ["optimal-state", "--altitude", "120", "--param", "alpha=1", "--json"])
    assert d["altitude_m"] == 120.0 and d["alpha"] == 1.0
    # α = 1, ξ > 0: x* = H / sqrt(χ_1); check stationarity of the CRB_x cubic here
    xi = 4 * 120.0**2 - 5 * 36.0**2
    chi = (120.0 / d["x_star_m"]) ** 2
    assert xi * chi**3 - 12 * 120.0**2 * chi - 8 * 120.0**2 == pytest.approx(0, abs=1e-6 * xi)
    # --alpha and --param alpha are one level: the same value is accepted, another refused
    d2 = _json(capsys, ["optimal-state", "--param", "alpha=0", "--alpha", "0", "--json"])
    assert d2["alpha"] == 0.0
    with pytest.raises(SystemExit) as exc:
        main(["optimal-state", "--param", "alpha=1", "--alpha", "0", "--json"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "given twice" in err and "--param alpha=1" in err and "(--alpha)" in err
    # x* = 0 gives CRB_v = +inf, written as null (strict JSON)
    d3 = _json(capsys, ["optimal-state", "--altitude", "30", "--alpha", "1", "--json"])
    assert d3["x_star_m"] == 0.0 and d3["crb_vel_m2ps2"] is None
    assert d3["phi_star_deg"] == 90.0


def test_optimal_state_human_readable(capsys):
    main(["optimal-state", "--altitude", "60", "--alpha", "0.25"])
    out = capsys.readouterr().out
    for token in ("x*", "v*", "phi*", "CRB_x", "CRB_v", "rate", " m ", "deg", "m^2",
                  "m^2/s^2", "bps/Hz"):
        assert token in out, token
    from uavisac.design.sp1 import optimal_state

    s = optimal_state(SystemParams(altitude_m=60.0, rate_threshold_bps_hz=0.0), 0.25)
    assert f"{s.x_star_m:.6f}" in out and f"{s.phi_star_deg:.6f}" in out


def test_params_lists_every_parameter(capsys):
    main(["params"])
    out = capsys.readouterr().out
    params_part, _, scenario_part = out.strip().partition("\n\n")
    lines = params_part.splitlines()
    assert len(lines) == len(PARAM_SPECS) + 1
    for name, spec in PARAM_SPECS.items():
        line = next(ln for ln in lines if ln.split()[0] == name)
        default = SystemParams().to_dict()[name]
        assert float(line.split()[1]) == pytest.approx(default)
        assert spec.unit in line and spec.meaning in line
    # the second table: every scenario key with its default and how to set it
    import dataclasses

    from uavisac.simulation.scenario import Scenario

    rows = scenario_part.splitlines()[2:]
    fields = dataclasses.fields(Scenario)
    assert [r.split()[0] for r in rows] == [f.name for f in fields]
    for row, f in zip(rows, fields, strict=True):
        if isinstance(f.default, float):
            assert float(row.split()[1]) == f.default
    tau = next(r for r in rows if r.startswith("object_speed_tau_s"))
    assert "--scenario-param" in tau and " s " in tau


@pytest.mark.parametrize("args,needle", [
    (["optimal-state", "--alpha", "1.5"], "alpha"),
    (["optimal-state", "--alpha", "nan"], "alpha"),
    (["optimal-state", "--altitude", "-5"], "altitude_m"),
    (["optimal-state", "--param", "altitud_m=3"], "altitude_m"),
    (["optimal-state", "--param", "a1"], "NAME=VALUE"),
    (["optimal-state", "--param", "a1=abc"], "a1"),
    (["optimal-state", "--altitude", "200", "--param", "rate_threshold_bps_hz=11"],
     "rate_threshold_bps_hz"),
    (["optimal-state", "--altitude", "xyz"], "--altitude"),
    (["optimal-state", "--bogus"], "--bogus"),
])
def test_bad_input_exit_2_one_line(args, needle):
    r = _run(args)
    assert r.returncode == 2, r
    assert r.stderr.count("\n") == 1 and r.stderr.strip(), r.stderr
    assert needle in r.stderr
    assert "Traceback" not in r.stderr + r.stdout


def test_subprocess_light_and_valid_json():
    """optimal-state stays quick (~0.5 s with interpreter start) by what it does not do: it
    imports no plotting, array-store, cluster or engine stack and compiles no numba code
    (no wall-clock threshold: speed targets live in benchmarks/)."""
    r = _run(["optimal-state", "--json"])
    assert r.returncode == 0 and r.stderr == ""
    d = json.loads(r.stdout)
    assert list(d)[:6] == KEYS
    got = lightness.report(
        "import contextlib, io\n"
        "from uavisac.cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        main(['optimal-state', '--json'])\n"
        "    except SystemExit as e:\n"
        "        assert not e.code, e.code\n")
    assert got == {"heavy": [], "compiled": []}


def test_entry_point_script():
    exe = Path(sys.executable).with_name("uavisac")
    if not exe.exists():
        pytest.skip("console script not installed")
    r = subprocess.run([str(exe), "optimal-state", "--alpha", "0", "--json"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    assert json.loads(r.stdout)["phi_star_deg"] == pytest.approx(54.7356103, abs=1e-6)


def test_version_flag():
    import subprocess
    import sys

    import uavisac

    r = subprocess.run([sys.executable, "-m", "uavisac", "--version"], capture_output=True,
                       text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"uavisac {uavisac.__version__}"
