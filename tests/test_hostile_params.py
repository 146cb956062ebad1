"""Parameter bounds, declared once (``PARAM_SPECS``), keep every kernel finite.

Every parameter at each end of its allowed range (the others at their defaults) runs the
single-trial simulator and the Monte Carlo engine for every policy with finite results; just
outside the range it is refused with a message naming the parameter, the value and the
range; ``uavisac params`` shows the same ranges.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from uavisac.checks import assess_montecarlo_stats, assess_simulation
from uavisac.cli.main import main
from uavisac.params import PARAM_SPECS, ParameterError, ParamSpec, SystemParams

POLICIES = ("proposed", "paper-sca", "fixed-angle", "right-above")
PLANE_POLICIES = ("proposed", "fixed-angle", "right-above")


#: Companions that a coupling rule needs at some bounds (min <= max altitude).
COMPANIONS = {("min_altitude_m", "hi"): {"max_altitude_m": PARAM_SPECS["max_altitude_m"].hi},
              ("max_altitude_m", "lo"): {"min_altitude_m": PARAM_SPECS["min_altitude_m"].lo}}


def _at(name, end):
    """Parameters with ``name`` at its ``end`` bound; γ_C = 0 where the QoS cannot be met."""
    kw = {name: getattr(PARAM_SPECS[name], end), **COMPANIONS.get((name, end), {})}
    try:
        return SystemParams(**kw)
    except ParameterError as exc:
        if "cannot be met" not in str(exc) or name == "rate_threshold_bps_hz":
            raise
        return SystemParams(**kw, rate_threshold_bps_hz=0.0)


BOUNDS = [(name, end) for name in PARAM_SPECS for end in ("lo", "hi")
          if name != "rate_threshold_bps_hz" or end == "lo"]


@pytest.mark.parametrize("name, end", BOUNDS)
def test_each_bound_keeps_every_kernel_finite(name, end):
    from uavisac.design.sp1 import optimal_state
    from uavisac.engine import run_montecarlo
    from uavisac.params import PLANE_ONLY_PARAMS
    from uavisac.simulation import Scenario, simulate

    value = getattr(PARAM_SPECS[name], end)
    p = _at(name, end)
    assert getattr(p, name) == value
    # a plane-only parameter is refused on the line (issue 17, defect 5): its bounds are
    # checked where it acts, in the plane geometry with the plane's policies
    plane = name in PLANE_ONLY_PARAMS
    scen = Scenario(slots=15, geometry="plane") if plane else Scenario(slots=15)
    for policy in (PLANE_POLICIES if plane else POLICIES):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no overflow / invalid-value warnings either
            res = simulate(p, scen, policy, None, seed=2)
        assert assess_simulation(res).ok, (name, value, policy)
        mc = run_montecarlo(p, scen, policy, None, trials=64, seed=2, threads=1)
        assert assess_montecarlo_stats(mc.stats, 64).ok, (name, value, policy)
    s = optimal_state(p.replace(rate_threshold_bps_hz=0.0))
    assert math.isfinite(s.x_star_m) and math.isfinite(s.phi_star_deg)


@pytest.mark.parametrize("name", list(PARAM_SPECS))
def test_just_outside_the_range_is_refused(name):
    spec = PARAM_SPECS[name]
    for value in (spec.lo - max(abs(spec.lo), 1.0) * 0.5 - (1 if spec.kind is int else 0),
                  spec.hi * 2 + 1, 1e300, -1e300):
        if spec.lo <= value <= spec.hi:
            continue
        with pytest.raises(ParameterError) as e:
            SystemParams(**{name: value})
        msg = str(e.value)
        assert f"{name}=" in msg and "allowed" in msg and spec.allowed() in msg, msg


def test_rate_threshold_upper_bound_is_its_own_range():
    with pytest.raises(ParameterError, match=r"rate_threshold_bps_hz=101.0 out of range; "
                                             r"allowed: \[0, 100\]"):
        SystemParams(rate_threshold_bps_hz=101.0)


def test_params_table_shows_the_declared_ranges(capsys):
    main(["params"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:4] == ["name", "default", "unit", "allowed"]
    for name, spec in PARAM_SPECS.items():
        line = next(ln for ln in lines if ln.split()[0] == name)
        assert spec.allowed() in line


def test_huge_integer_is_refused_not_overflowing():
    with pytest.raises(ParameterError, match="n_tx=.* is not finite"):
        SystemParams(n_tx=10**400)


def test_declaration_is_checked_at_import(monkeypatch):
    from uavisac import params

    monkeypatch.setitem(params.PARAM_SPECS, "a9", ParamSpec("a_9", "m", "new", lo=0, hi=1))
    with pytest.raises(RuntimeError, match="entries without a field: \\['a9'\\]"):
        params._check_declarations()


def test_spec_check_converts_kinds():
    spec = ParamSpec("N", "1", "count", int, lo=1, hi=10)
    assert spec.check("n", 3.0) == 3 and isinstance(spec.check("n", 3.0), int)
    assert np.isclose(ParamSpec("x", "m", "len", lo=0, hi=1).check("x", 1), 1.0)
    with pytest.raises(ParameterError, match="not an integer"):
        spec.check("n", 2.5)
