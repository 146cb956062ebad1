"""Tests of the design policies (uavisac.design.policies) and their numba compilation."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from uavisac.design.p1 import p1_objective, p1_value
from uavisac.design.policies import POLICIES, design_step, policy_code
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


def test_policy_codes():
    assert POLICIES == {"proposed": 0, "paper-sca": 1, "fixed-angle": 2, "right-above": 3,
                        "receding-horizon": 4}
    for name, code in POLICIES.items():
        assert policy_code(name) == code
    with pytest.raises(ParameterError, match=r"'hover'.*proposed, paper-sca, fixed-angle"):
        policy_code("hover")
    with pytest.raises(ParameterError):
        policy_code(None)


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
    x, it, ok = design_step(2, eta, 0.0, *R, 0.5, x_star, math.nan, K)
    assert x == pytest.approx(expected, abs=1e-12)
    assert it == 0 and ok


@pytest.mark.parametrize(
    ("eta", "expected"),
    [(3.0, 0.0), (-5.9, 0.0), (10.0, 4.0), (-10.0, -4.0), (6.0, 0.0), (50.0, 44.0)],
)
def test_right_above(eta, expected):
    x, it, ok = design_step(3, eta, 1.0, *R, 0.5, 20.0, math.nan, K)
    assert x == pytest.approx(expected, abs=1e-12)
    assert it == 0 and ok


@pytest.mark.parametrize("policy", [0, 1, 2, 3])
@pytest.mark.parametrize(("eta", "expected"), [(XC + 10.0, XC + 4.0), (-XC - 7.0, -XC - 1.0)])
def test_qos_out_of_reach(policy, eta, expected):
    x, it, ok = design_step(policy, eta, eta - 1.0, *R, 0.5, 20.0, 0.0, K)
    assert x == pytest.approx(expected, abs=1e-12)
    assert it == 0 and not ok


def test_unknown_code_is_nan():
    x, it, ok = design_step(7, 1.0, 0.0, *R, 0.5, 20.0, 0.0, K)
    assert math.isnan(x) and it == 0 and not ok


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
        x, it, ok = design_step(0, eta, xhat, *r, a, 20.0, math.nan, K)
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
        x, it, ok = design_step(1, eta, xhat, *r, a, 20.0, x0, K)
        assert ok
        assert x == pytest.approx(x_ref, abs=1e-9)
        assert it == it_ref


@numba.njit(error_model="numpy")
def _compiled(policies, eta, xhat, r11, r12, r22, alpha, x_star, x_init, k):
    n = eta.size
    xs = np.empty(n)
    its = np.empty(n, dtype=np.int64)
    oks = np.empty(n, dtype=np.bool_)
    for i in range(n):
        xs[i], its[i], oks[i] = design_step(policies[i], eta[i], xhat[i], r11[i], r12[i],
                                            r22[i], alpha[i], x_star, x_init[i], k)
    return xs, its, oks


def test_numba_compiled_matches_python():
    rng = np.random.default_rng(9)
    n = 200
    pol = np.tile(np.arange(4), n // 4)
    xhat = rng.uniform(-90, 90, n)
    eta = xhat + rng.uniform(-9, 9, n)
    pr = np.array([_prior(rng) for _ in range(n)])
    alpha = rng.uniform(0, 1, n)
    x_init = np.where(rng.uniform(size=n) < 0.2, np.nan, eta + rng.uniform(-W, W, n))
    xs, its, oks = _compiled(pol, eta, xhat, pr[:, 0], pr[:, 1], pr[:, 2], alpha, 21.3,
                             x_init, K)
    assert not oks.all() and oks.any()  # both feasible and out-of-reach cases occur
    for i in range(n):
        x, it, ok = design_step(int(pol[i]), eta[i], xhat[i], *pr[i], alpha[i], 21.3,
                                x_init[i], K)
        assert xs[i] == pytest.approx(x, rel=1e-12, abs=1e-12)
        assert its[i] == it and oks[i] == ok
