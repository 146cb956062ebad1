"""Tests of the design policies (uavisac.design.policies) and their numba compilation."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from uavisac.design import registry
from uavisac.design.context import LineContext, LineInfo
from uavisac.design.p1 import feasible_interval, p1_objective, p1_value
from uavisac.design.policies import POLICIES, design_step
from uavisac.design.step import line_design, policy_kernel, work_factory
from uavisac.params import ParameterError, SystemParams

K = SystemParams().constants()
XC = K.qos_radius_m  # 86.02 m
W = K.max_speed_mps * K.slot_s  # 6 m
R = (40.0, -3.0, 1.5)  # a positive-definite prior information


def _prior(rng):
    a = 10.0 ** rng.uniform(-1, 3)
    d = 10.0 ** rng.uniform(-1, 1)
    b = rng.uniform(-0.9, 0.9) * math.sqrt(a * d)
    return a, b, d


def test_policy_names():
    assert POLICIES == ("proposed", "paper-sca", "fixed-angle", "right-above",
                        "receding-horizon")
    for name in POLICIES:
        spec = registry.get_policy(name, "line")
        assert spec.name == name and spec.geometry == "line" and spec.builtin
    with pytest.raises(ParameterError, match=r"'hover'.*proposed, paper-sca, fixed-angle"):
        registry.get_policy("hover", "line")
    with pytest.raises(ParameterError):
        registry.get_policy(None, "line")


@pytest.mark.parametrize(
    ("eta", "x_star", "expected"),
    [
        (10.0, 20.0, 16.0),  # [4, 16]: x* out of reach on the right
        (10.0, 7.0, 7.0),  # reachable
        (-10.0, 7.0, -7.0),  # object on the negative side: -x*
        (-30.0, 20.0, -24.0),  # [-36, -24]
        (0.0, 3.0, 3.0),  # η = 0 → + side
        (0.0, 9.0, 6.0),
        (XC - 2.0, 30.0, XC - 8.0),
        (XC - 2.0, 100.0, XC),  # QoS bound
    ],
)
def test_fixed_angle(eta, x_star, expected):
    x, it, ok = design_step("fixed-angle", eta, 0.0, *R, 0.5, x_star, math.nan, K)
    assert x == pytest.approx(expected, abs=1e-12)
    assert it == 0 and ok


@pytest.mark.parametrize(
    ("eta", "expected"),
    [(3.0, 0.0), (-5.9, 0.0), (10.0, 4.0), (-10.0, -4.0), (6.0, 0.0), (50.0, 44.0)],
)
def test_right_above(eta, expected):
    x, it, ok = design_step("right-above", eta, 1.0, *R, 0.5, 20.0, math.nan, K)
    assert x == pytest.approx(expected, abs=1e-12)
    assert it == 0 and ok


@pytest.mark.parametrize("policy", ["proposed", "paper-sca", "fixed-angle", "right-above"])
@pytest.mark.parametrize(("eta", "expected"), [(XC + 10.0, XC + 4.0), (-XC - 7.0, -XC - 1.0)])
def test_qos_out_of_reach(policy, eta, expected):
    x, it, ok = design_step(policy, eta, eta - 1.0, *R, 0.5, 20.0, 0.0, K)
    assert x == pytest.approx(expected, abs=1e-12)
    assert it == 0 and not ok


def test_unknown_name_refused():
    with pytest.raises(ParameterError, match=r"unknown policy 'hover'; allowed: proposed"):
        design_step("hover", 1.0, 0.0, *R, 0.5, 20.0, 0.0, K)


def _brute_min(eta, xhat, r, a):
    lo, hi = max(-XC, eta - W), min(XC, eta + W)
    xs = np.linspace(lo, hi, 6001)
    fs = p1_value(xs, xhat, *r, a, K)
    best_x, best_f = xs[fs.argmin()], fs.min()
    for j in np.argsort(fs)[:3]:
        res = minimize_scalar(lambda t: p1_value(t, xhat, *r, a, K),
                              bounds=(xs[max(j - 1, 0)], xs[min(j + 1, xs.size - 1)]),
                              method="bounded", options={"xatol": 1e-10})
        if res.fun < best_f:
            best_x, best_f = res.x, res.fun
    return best_x, best_f


def test_proposed_matches_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(100):
        xhat = rng.uniform(-60, 60)
        eta = xhat + rng.uniform(-9, 9)
        r = _prior(rng)
        a = rng.uniform()
        _, fstar = _brute_min(eta, xhat, r, a)
        x, it, ok = design_step("proposed", eta, xhat, *r, a, 20.0, math.nan, K)
        assert ok and max(-XC, eta - W) <= x <= min(XC, eta + W)
        assert p1_value(x, xhat, *r, a, K) <= fstar * (1 + 1e-9)


def _sca_reference(eta, xhat, r, a, x0, tol=1e-6, max_iter=50):
    """The (P1.k) iteration written out: minimise |f''|(y - x)²/2 + f'(y - x) on [lo, hi]
    by comparing the clipped vertex with both end points (the quadratic's exact minimum)."""
    lo, hi = max(-XC, eta - W), min(XC, eta + W)
    x = min(max(x0, lo), hi)
    for it in range(1, max_iter + 1):
        _, f1, f2 = p1_objective(x, xhat, *r, a, K)
        q = lambda y, x=x, f1=f1, f2=f2: abs(f2) * (y - x) ** 2 / 2 + f1 * (y - x)  # noqa: E731
        cands = [lo, hi] + ([min(max(x - f1 / abs(f2), lo), hi)] if f2 != 0 else [])
        y = min(cands, key=q)
        if abs(y - x) <= tol:
            return y, it
        x = y
    return x, max_iter


def test_paper_sca_matches_written_out_iteration():
    rng = np.random.default_rng(8)
    for _ in range(100):
        xhat = rng.uniform(-60, 60)
        eta = xhat + rng.uniform(-9, 9)
        r = _prior(rng)
        a = rng.uniform()
        x0 = eta + rng.uniform(-W, W)
        x_ref, it_ref = _sca_reference(eta, xhat, r, a, x0)
        x, it, ok = design_step("paper-sca", eta, xhat, *r, a, 20.0, x0, K)
        assert ok
        assert x == pytest.approx(x_ref, abs=1e-9)
        assert it == it_ref


def _compiled(name):
    """An njit loop designing one slot per entry with the policy ``name``'s kernel (what the
    engine compiles), one compiled function per policy."""
    spec = registry.get_policy(name, "line")
    kernel = policy_kernel(spec)
    new_work = work_factory(spec)
    n_state = spec.state_length
    options = spec.options_for(SystemParams())

    @numba.njit(error_model="numpy")
    def run(eta, xhat, r11, r12, r22, alpha, x_star, x_init, k):
        n = eta.size
        xs = np.empty(n)
        its = np.empty(n, dtype=np.int64)
        oks = np.empty(n, dtype=np.bool_)
        work = new_work()
        for i in range(n):
            state = np.full(n_state, np.nan)
            lo, hi, feasible = feasible_interval(eta[i], k)
            ctx = LineContext(1, eta[i], xhat[i], np.nan, x_init[i], lo, hi, feasible,
                              alpha[i], x_star, LineInfo(r11[i], r12[i], r22[i]), options, k)
            d = line_design(kernel, ctx, state, work)
            xs[i] = d.x_m
            its[i] = d.iterations
            oks[i] = d.qos_ok
        return xs, its, oks

    return run


def test_numba_compiled_matches_python():
    rng = np.random.default_rng(9)
    n = 200
    names = ("proposed", "paper-sca", "fixed-angle", "right-above")
    pol = np.tile(np.arange(4), n // 4)
    xhat = rng.uniform(-90, 90, n)
    eta = xhat + rng.uniform(-9, 9, n)
    pr = np.array([_prior(rng) for _ in range(n)])
    alpha = rng.uniform(0, 1, n)
    x_init = np.where(rng.uniform(size=n) < 0.2, np.nan, eta + rng.uniform(-W, W, n))
    xs = np.empty(n)
    its = np.empty(n, dtype=np.int64)
    oks = np.empty(n, dtype=np.bool_)
    for c, name in enumerate(names):
        m = pol == c
        xs[m], its[m], oks[m] = _compiled(name)(eta[m], xhat[m], pr[m, 0], pr[m, 1],
                                                pr[m, 2], alpha[m], 21.3, x_init[m], K)
    assert not oks.all() and oks.any()  # both feasible and out-of-reach cases occur
    for i in range(n):
        x, it, ok = design_step(names[pol[i]], eta[i], xhat[i], *pr[i], alpha[i], 21.3,
                                x_init[i], K)
        assert xs[i] == pytest.approx(x, rel=1e-12, abs=1e-12)
        assert its[i] == it and oks[i] == ok
