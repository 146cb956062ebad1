"""Tests of the framework's design step (uavisac.design.step): the projection of a policy's
design onto the feasible set, the E11 rule for an empty set, and the ``projected`` flag.

Expected values are worked out by hand from the constraints of (P1.k) (line: the interval
[max(−x_c, η − v_max ΔT), min(x_c, η + v_max ΔT)]; plane: the speed disc |r̆ − η| <= v_max ΔT
with no QoS disc for γ_C = 0, and the altitude range), with v_max ΔT = 6 m and x_c = 86.02 m
for the default parameters.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavisac.design.context import LineContext, LineInfo, PlaneContext
from uavisac.design.step import line_design, plane_design
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.params import SystemParams
from uavisac.simulation import Scenario, simulate
from uavisac.sym4 import Sym4

K = SystemParams().constants()
W = K.max_speed_mps * K.slot_s  # 6 m
XC = K.qos_radius_m  # 86.02 m
K0 = SystemParams(rate_threshold_bps_hz=0.0).constants()  # no QoS disc
INFO = Sym4(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0)


def _line_kernel(x, it=3):
    def kernel(ctx, state, work):
        state[0] += 1.0  # counts the calls
        return x, it
    return kernel


def _line_ctx(eta, lo, hi, feasible):
    return LineContext(1, eta, eta - 1.0, 0.0, eta, lo, hi, feasible, 0.5, 20.0,
                       LineInfo(40.0, -3.0, 1.5), (), K)


@pytest.mark.parametrize(("x", "expected", "projected"), [
    (12.0, 12.0, False),  # inside [4, 16]
    (16.0, 16.0, False),  # on the boundary
    (4.0, 4.0, False),
    (20.0, 16.0, True),  # beyond the speed limit: the nearest end
    (-3.0, 4.0, True),
    (math.nan, 10.0, True),  # NaN: keep the velocity (η itself, feasible here)
    (math.inf, 16.0, True),
])
def test_line_design_projects_onto_the_interval(x, expected, projected):
    state = np.zeros(1)
    d = line_design(_line_kernel(x), _line_ctx(10.0, 4.0, 16.0, True), state, None)
    assert d.x_m == expected and d.projected is projected
    assert d.qos_ok and d.iterations == 3 and state[0] == 1.0


def test_line_design_nan_far_from_eta_projects_eta():
    # η = 90 beyond x_c: the interval is [84, 86.02]; NaN → η → x_c
    d = line_design(_line_kernel(math.nan), _line_ctx(90.0, 84.0, XC, True), np.zeros(1),
                    None)
    assert d.x_m == XC and d.projected and d.qos_ok


def test_line_design_empty_interval_is_e11_and_still_calls_the_policy():
    state = np.zeros(1)
    e11 = XC + 4.0  # η = x_c + 10: the speed interval's point nearest to the QoS region
    d = line_design(_line_kernel(0.0, 9), _line_ctx(XC + 10.0, e11, e11, False), state, None)
    assert d.x_m == e11 and not d.qos_ok and not d.projected and d.iterations == 0
    assert state[0] == 1.0


def _plane_kernel(x, y, h, it=2):
    def kernel(ctx, state, work):
        return x, y, h, it
    return kernel


def _plane_ctx(k, eta=(10.0, 0.0), alt=(50.0, 50.0), hold=50.0, rq=math.inf, feasible=True):
    return PlaneContext(1, eta[0], eta[1], eta[0], eta[1], 0.0, 0.0, W, rq, 50.0, alt[0],
                        alt[1], hold, feasible, 0.5, 20.0, INFO, math.nan, math.nan, (), k)


@pytest.mark.parametrize(("design", "expected", "projected"), [
    ((10.0, 3.0, 50.0), (10.0, 3.0, 50.0), False),  # inside the speed disc
    ((30.0, 0.0, 50.0), (16.0, 0.0, 50.0), True),  # radially onto the disc
    ((10.0, -20.0, 50.0), (10.0, -6.0, 50.0), True),
    ((10.0, 3.0, 70.0), (10.0, 3.0, 50.0), True),  # altitude out of range
    ((10.0, 3.0, math.nan), (10.0, 3.0, 50.0), True),  # NaN altitude: the hold altitude
    ((math.nan, 0.0, 50.0), (10.0, 0.0, 50.0), True),  # NaN position: η
])
def test_plane_design_projects_onto_the_speed_disc_and_altitudes(design, expected, projected):
    d = plane_design(_plane_kernel(*design), _plane_ctx(K0), None, None)
    assert (d.x_m, d.y_m, d.altitude_m) == pytest.approx(expected, abs=1e-12)
    assert d.projected is projected and d.qos_ok and d.iterations == 2


def test_plane_design_tolerates_rounding_on_the_boundary():
    x = 10.0 + W * (1.0 + 1e-12)  # outside by 6e-12 m: within the tolerance, kept as it is
    d = plane_design(_plane_kernel(x, 0.0, 50.0), _plane_ctx(K0), None, None)
    assert d.x_m == x and not d.projected
    x = 10.0 + W * (1.0 + 1e-6)  # 6e-6 m outside: projected
    d = plane_design(_plane_kernel(x, 0.0, 50.0), _plane_ctx(K0), None, None)
    assert d.x_m == pytest.approx(16.0, abs=1e-12) and d.projected


def test_plane_design_altitude_range_clamps_each_side():
    ctx = _plane_ctx(K0, alt=(45.0, 55.0))
    for h, expected in ((40.0, 45.0), (60.0, 55.0), (52.0, 52.0)):
        d = plane_design(_plane_kernel(10.0, 0.0, h), ctx, None, None)
        assert d.altitude_m == expected and d.projected is (h != expected)


def test_plane_design_empty_set_is_e11():
    e = XC + 10.0
    ctx = _plane_ctx(K, eta=(0.6 * e, -0.8 * e), alt=(50.0, 50.0), rq=XC, feasible=False)
    d = plane_design(_plane_kernel(0.0, 0.0, 50.0, 5), ctx, None, None)
    # full speed towards ρ = 0: η shrunk by w
    assert (d.x_m, d.y_m) == pytest.approx((0.6 * (XC + 4.0), -0.8 * (XC + 4.0)))
    assert d.altitude_m == 50.0 and not d.qos_ok and not d.projected and d.iterations == 0


@pytest.mark.parametrize("geometry", ["line", "plane"])
@pytest.mark.parametrize("policy", ["fixed-angle", "right-above"])
def test_closed_form_builtins_are_never_projected(geometry, policy):
    # the closed forms return a point of the feasible set by construction
    scen = Scenario(geometry=geometry, slots=40)
    r = simulate(SystemParams(), scen, policy, 0.5, seed=3)
    col = r.column("projected")
    assert col.shape == (41,) and (col[1:] == 0.0).all()
    mc = run_montecarlo(SystemParams(), scen, policy, 0.5, trials=70, seed=3)
    rate = mc.stats["projected_rate"].values
    assert rate.shape == (41,) and (rate[1:] == 0.0).all()
    assert mc.summary()["metrics"]["projected_rate"] == 0.0
