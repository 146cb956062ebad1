"""Tests of the receding-horizon policy (uavisac.design.receding, issue 9).

References written here: the planned PCRB recursion with NumPy 2×2 matrices (np.linalg.inv
on stacks, G and Q_s typed in), and a brute force over every plan on a grid of the feasible
set for K = 2 and 3.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from uavisac.bounds import fisher_information
from uavisac.design import receding, registry
from uavisac.design.p1 import feasible_interval
from uavisac.design.policies import design_step, line_receding_horizon
from uavisac.design.receding import (
    HOLD_EXPLICIT,
    RecedingOptions,
    plan_cost,
    plan_receding,
    receding_options,
)
from uavisac.design.sp1 import optimal_state
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation import Scenario, simulate


def _params(**kw):
    kw.setdefault("rate_threshold_bps_hz", 0.0)
    return SystemParams(**kw)


def _reference_cost(plans, xhat_prev, r, alpha, p):
    """Cost of each row of ``plans`` (shape (N, K)) by NumPy matrix algebra."""
    k = p.constants()
    dt, q = p.slot_s, p.process_noise
    g = np.array([[1.0, dt], [0.0, 1.0]])
    qs = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    plans = np.atleast_2d(plans)
    n, kk = plans.shape
    w = np.array([alpha, 1.0 - alpha])

    def info(x, v):
        j11, j12, j22 = fisher_information(x, v, k)
        jm = np.empty((x.size, 2, 2))
        jm[:, 0, 0], jm[:, 0, 1], jm[:, 1, 0], jm[:, 1, 1] = j11, j12, j12, j22
        return jm

    prior = np.broadcast_to(np.array([[r[0], r[1]], [r[1], r[2]]]), (n, 2, 2))
    x_prev = np.full(n, xhat_prev)
    cost = np.zeros(n)
    m = None
    for i in range(kk):
        x = plans[:, i]
        jm = info(x, (x - x_prev) / dt)
        y = prior if i == 0 else np.linalg.inv(g @ m @ g.T + qs)
        m = np.linalg.inv(y + jm)
        cost += m[:, 0, 0] * w[0] + m[:, 1, 1] * w[1]
        x_prev = x
    n_hold = p.horizon_hold_slots
    jm = info(x_prev, 0.0 * x_prev)
    b = 0.0
    for _ in range(min(n_hold, HOLD_EXPLICIT)):
        m = np.linalg.inv(np.linalg.inv(g @ m @ g.T + qs) + jm)
        b = m[:, 0, 0] * w[0] + m[:, 1, 1] * w[1]
        cost += b
    cost += max(n_hold - HOLD_EXPLICIT, 0) * b
    return cost


def _case(rng, p):
    """A closed-loop-like planning state: prior information, x̂_{n−1}, η."""
    h = p.altitude_m
    xhat = rng.uniform(-0.2, 1.5) * h
    d = rng.uniform(-1.2, 1.2) * p.max_speed_mps * p.slot_s
    # prior information of a posterior near the steady state, scaled randomly
    m11 = 10.0 ** rng.uniform(-6, -2)
    m22 = 10.0 ** rng.uniform(-5, 0)
    m12 = rng.uniform(-0.5, 0.5) * math.sqrt(m11 * m22)
    dt, q = p.slot_s, p.process_noise
    p11 = m11 + 2 * dt * m12 + dt * dt * m22 + q * dt**3 / 3
    p12 = m12 + dt * m22 + q * dt * dt / 2
    p22 = m22 + q * dt
    det = p11 * p22 - p12 * p12
    return (p22 / det, -p12 / det, p11 / det), xhat, xhat + d


@pytest.mark.parametrize("hold", [0, 2, 20])
def test_plan_cost_matches_numpy_recursion(hold):
    rng = np.random.default_rng(1)
    for h, alpha in ((50.0, 0.5), (120.0, 0.0), (20.0, 1.0)):
        p = _params(altitude_m=h, horizon_slots=4, horizon_hold_slots=hold)
        k = p.constants()
        for _ in range(5):
            r, xhat, _ = _case(rng, p)
            plans = xhat + np.cumsum(rng.uniform(-6, 6, size=(3, 4)), axis=1)
            ref = _reference_cost(plans, xhat, r, alpha, p)
            got = [plan_cost(pl, 4, xhat, *r, alpha, k, float(hold)) for pl in plans]
            np.testing.assert_allclose(got, ref, rtol=1e-9)


def _brute_force(p, xhat, eta, r, alpha, n_grid):
    """Minimum cost over a grid of every feasible K-step plan (K = p.horizon_slots)."""
    w = p.max_speed_mps * p.slot_s
    xc = p.qos_radius_m
    d = eta - xhat
    t = np.linspace(0.0, 1.0, n_grid)
    prev = np.array([xhat])
    plans = np.empty((1, 0))
    for _ in range(p.horizon_slots):
        lo = np.maximum(prev + d - w, -xc)
        hi = np.minimum(prev + d + w, xc)
        x = lo[:, None] + (hi - lo)[:, None] * t[None, :]
        plans = np.concatenate([np.repeat(plans, n_grid, axis=0), x.reshape(-1, 1)], axis=1)
        prev = plans[:, -1]
    cost = _reference_cost(plans, xhat, r, alpha, p)
    i = int(np.argmin(cost))
    return cost[i], plans[i]


@pytest.mark.parametrize("kk, n_grid, hold", [(2, 161, 0), (2, 161, 20), (3, 41, 20),
                                              (3, 41, 0)])
def test_plans_against_brute_force(kk, n_grid, hold, monkeypatch):
    rng = np.random.default_rng(10 + kk + hold)
    worst = 0.0
    worst_kept = 0.0
    gaps = []
    for h, alpha in ((50.0, 0.5), (100.0, 0.0), (200.0, 1.0), (30.0, 0.25)):
        p = _params(altitude_m=h, horizon_slots=kk, horizon_hold_slots=hold)
        k = p.constants()
        opts = receding_options(p)
        xs = optimal_state(p, alpha).x_star_m
        for _ in range(4):
            r, xhat, eta = _case(rng, p)
            ref, _ = _brute_force(p, xhat, eta, r, alpha, n_grid)
            x1, evals, cost = plan_receding(eta, xhat, *r, alpha, xs, k, None, opts)
            assert evals > 0
            lo, hi, _ = feasible_interval(eta, k)
            assert lo <= x1 <= hi
            worst_kept = max(worst_kept, cost / ref - 1.0)
            # the search itself, without the preference for the steer-and-hold plan
            monkeypatch.setattr(receding, "STEER_PREFERENCE", 0.0)
            x1, evals, cost = plan_receding(eta, xhat, *r, alpha, xs, k, None, opts)
            monkeypatch.undo()
            worst = max(worst, cost / ref - 1.0)
            gaps.append(cost / ref - 1.0)
    # the grid is coarse (spacing 12/160 and 12/40 m, on the first and every later step's
    # interval): the search matches or beats it; measured worst gap 5.1e-4, median ~0
    assert worst <= 2e-3, worst
    assert np.median(gaps) <= 1e-5
    assert worst_kept <= receding.STEER_PREFERENCE + 2e-3, worst_kept


def test_plan_is_feasible_and_qos_constrained():
    p = _params(rate_threshold_bps_hz=11.0, horizon_slots=5)  # x_c = 86 m at H = 50 m
    k = p.constants()
    rng = np.random.default_rng(3)
    for _ in range(20):
        r, xhat, eta = _case(rng, p)
        eta = float(np.clip(eta, -80.0, 80.0))
        xhat = eta - rng.uniform(-5, 5)
        x1, _, cost = plan_receding(eta, xhat, *r, 0.3, 30.0, k, None, receding_options(p))
        lo, hi, ok = feasible_interval(eta, k)
        assert ok and lo <= x1 <= hi and abs(x1) <= k.qos_radius_m
        assert math.isfinite(cost)


def test_design_step_dispatch_and_qos_out_of_reach():
    p = _params(horizon_slots=3)
    k = p.constants()
    r = (4e4, -3e2, 40.0)
    opts = receding_options(p)
    x, it, ok = design_step("receding-horizon", 30.0, 28.0, *r, 0.5, 28.4, np.nan, k,
                            options=opts)
    x1, ev, _ = plan_receding(30.0, 28.0, *r, 0.5, 28.4, k, None, opts)
    assert ok and x == x1 and it == ev
    kq = SystemParams().constants()
    x, it, ok = design_step("receding-horizon", kq.qos_radius_m + 10.0, 0.0, *r, 0.5, 28.4,
                            np.nan, kq)
    assert not ok and it == 0 and x == pytest.approx(kq.qos_radius_m + 4.0)
    spec = registry.get_policy("receding-horizon", "line")
    assert spec.function is line_receding_horizon
    assert spec.state_length == receding.MAX_HORIZON and spec.options is receding_options


def test_horizon_parameters_validated():
    for name, bad in (("horizon_slots", 0), ("horizon_slots", 51), ("horizon_hold_slots", -1),
                      ("horizon_hold_slots", 2.5)):
        with pytest.raises(ParameterError, match=name):
            SystemParams(**{name: bad})
    # the defaults reach the policy as its options (no longer as model constants)
    assert receding_options(SystemParams()) == RecedingOptions(4.0, 20.0)
    assert receding_options(SystemParams()) == (4.0, 20.0)
    assert not hasattr(SystemParams().constants(), "horizon_slots")


def test_numba_compiled_matches_python():
    p = _params(altitude_m=80.0, horizon_slots=4)
    k = p.constants()
    opts = receding_options(p)

    @numba.njit(error_model="numpy")
    def run(eta, xhat, r11, r12, r22, alpha, xs, k, opts):
        return plan_receding(eta, xhat, r11, r12, r22, alpha, xs, k, None, opts)

    rng = np.random.default_rng(7)
    for _ in range(10):
        r, xhat, eta = _case(rng, p)
        a = run(eta, xhat, *r, 0.5, 50.0, k, opts)
        b = plan_receding(eta, xhat, *r, 0.5, 50.0, k, None, opts)
        assert a[1] == b[1]
        assert a[0] == pytest.approx(b[0], rel=1e-9, abs=1e-9)


def test_closed_loop_beats_the_myopic_design_at_alpha_0():
    # issue 9: at H = 100 m, α = 0 the myopic (P1) keeps ~68° instead of the ~55° optimum
    p = _params(altitude_m=100.0)
    sc = Scenario(slots=60)
    w = {}
    for pol in ("proposed", "receding-horizon"):
        runs = [simulate(p, sc, pol, 0.0, seed=5, trial=t) for t in range(3)]
        w[pol] = np.mean([r.column("pcrb_weighted_actual")[1:].mean() for r in runs])
        if pol == "receding-horizon":
            elev = np.degrees(np.mean([r.column("elev_rad")[-10:].mean() for r in runs]))
    assert w["receding-horizon"] < 0.8 * w["proposed"]
    assert abs(elev - optimal_state(p, 0.0).phi_star_deg) < 2.0


def test_module_constants():
    assert receding.N_PASSES >= 1 and receding.STEER_FRACTIONS[0] == 0.0


def test_warm_start_never_worse_and_writes_the_plan_flown():
    # the warm start only adds a candidate: the plan's cost with it is never above the cost
    # without it; the plan written back is the one flown (first step = the design), feasible
    # step by step, and its cost (NumPy recursion) is the cost returned
    rng = np.random.default_rng(21)
    for h, alpha in ((50.0, 0.5), (100.0, 0.0), (30.0, 1.0), (150.0, 0.25)):
        p = _params(altitude_m=h, horizon_slots=4)
        k = p.constants()
        opts = receding_options(p)
        xs = optimal_state(p, alpha).x_star_m
        w = p.max_speed_mps * p.slot_s
        for _ in range(6):
            r, xhat, eta = _case(rng, p)
            d = eta - xhat
            cold = plan_receding(eta, xhat, *r, alpha, xs, k, None, opts)
            # a previous plan: a perturbed version of the cold one, one slot earlier
            plan = np.full(receding.MAX_HORIZON, np.nan)
            plan[1:5] = xhat + np.cumsum(rng.uniform(-0.5, 0.5, 4) * w + d)
            plan[0] = xhat
            warm = plan_receding(eta, xhat, *r, alpha, xs, k, plan, opts)
            assert warm[2] <= cold[2] * (1 + 1e-12)
            assert plan[0] == warm[0]
            prev = xhat
            for x in plan[:4]:
                assert abs(x - prev - d) <= w * (1 + 1e-12)
                prev = x
            ref = _reference_cost(plan[:4], xhat, r, alpha, p)[0]
            assert warm[2] == pytest.approx(ref, rel=1e-9)


def test_warm_start_none_or_nan_is_the_cold_search():
    p = _params(altitude_m=60.0, horizon_slots=3)
    k = p.constants()
    opts = receding_options(p)
    rng = np.random.default_rng(2)
    r, xhat, eta = _case(rng, p)
    plan = np.full(receding.MAX_HORIZON, np.nan)
    a = plan_receding(eta, xhat, *r, 0.5, 30.0, k, None, opts)
    b = plan_receding(eta, xhat, *r, 0.5, 30.0, k, plan, opts)
    assert a == b and np.isfinite(plan[:3]).all()
