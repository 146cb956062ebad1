"""Tests of the plane geometry's receding-horizon policy (uavisac.design.receding_plane).

References written here: the plane Fisher information from issue 8's measurement model
(hand-differentiated, NumPy arrays), the planned 4 × 4 PCRB recursion with np.linalg.inv on
stacks (G and Q_s typed in), a brute force over the two feasible discs of K = 2 plans
(dense polar grids + scipy.optimize polish), the line geometry's plan cost for the reduction
check, and a Monte Carlo comparison with the other plane policies.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavisac.bounds.plane import plane_fisher_information
from uavisac.design import receding_plane as rp
from uavisac.design.plane_policies import plane_receding_horizon
from uavisac.design.receding import HOLD_EXPLICIT, plan_cost, receding_options
from uavisac.design.registry import PLANE_POLICIES, check_plane_policy, get_policy
from uavisac.design.sp1 import optimal_state
from uavisac.engine.montecarlo import run_montecarlo
from uavisac.engine.realtime import PlaneRealTimeTracker
from uavisac.model.plane import plane_noise_variances
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.schema import PLANE_TRACE
from uavisac.simulation.simulator import simulate
from uavisac.sym4 import sym4_from_array, sym4_to_array


def _params(**kw):
    kw.setdefault("rate_threshold_bps_hz", 0.0)
    return SystemParams(**kw)


# ------------------------------------------------------------------------- references
def _fisher(x, y, vx, vy, h, vz, p):
    """J(s) = Σ h_iᵀ h_i / σ_i² (arrays), the Jacobian of issue 8's φ, θ, τ, μ by hand."""
    c, fc = 3e8, p.carrier_hz
    rho2 = x * x + y * y
    rho = np.sqrt(rho2)
    d2 = rho2 + h * h
    d = np.sqrt(d2)
    g = x * vx + y * vy + h * vz
    zero = np.zeros_like(x)
    rows = [
        np.stack([-h * x / (rho * d2), -h * y / (rho * d2), zero, zero], -1),   # φ
        np.stack([-y / rho2, x / rho2, zero, zero], -1),                        # θ
        np.stack([2 * x / (c * d), 2 * y / (c * d), zero, zero], -1),           # τ
        np.stack([-2 * fc / c * (vx / d - g * x / d**3), -2 * fc / c * (vy / d - g * y / d**3),
                  -2 * fc * x / (c * d), -2 * fc * y / (c * d)], -1),           # μ
    ]
    var = plane_noise_variances(x, y, h, p.constants())
    return sum(r[..., :, None] * r[..., None, :] / v[..., None, None]
               for r, v in zip(rows, var, strict=True))


def _gq(p):
    dt, q = p.slot_s, p.process_noise
    g = np.kron(np.array([[1.0, dt], [0.0, 1.0]]), np.eye(2))
    qs = np.kron(q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]), np.eye(2))
    return g, qs


def _reference_cost(px, py, xhat, yhat, info, h, vz, alpha, p):
    """Cost of each plan (rows of px, py: shape (N, K)) by NumPy 4 × 4 matrix algebra."""
    g, qs = _gq(p)
    px = np.atleast_2d(px)
    py = np.atleast_2d(py)
    n, kk = px.shape
    w = np.array([alpha, alpha, 1.0 - alpha, 1.0 - alpha])
    prior = np.broadcast_to(info, (n, 4, 4))
    xp = np.full(n, xhat)
    yp = np.full(n, yhat)
    cost = np.zeros(n)
    m = None
    for i in range(kk):
        x, y = px[:, i], py[:, i]
        jm = _fisher(x, y, (x - xp) / p.slot_s, (y - yp) / p.slot_s, h,
                     vz if i == 0 else 0.0, p)
        a = prior if i == 0 else np.linalg.inv(g @ m @ g.T + qs)
        m = np.linalg.inv(a + jm)
        cost += np.einsum("nii,i->n", m, w)
        xp, yp = x, y
    jm = _fisher(xp, yp, 0.0 * xp, 0.0 * xp, h, 0.0, p)
    b = 0.0
    for _ in range(min(p.horizon_hold_slots, HOLD_EXPLICIT)):
        m = np.linalg.inv(np.linalg.inv(g @ m @ g.T + qs) + jm)
        b = np.einsum("nii,i->n", m, w)
        cost += b
    return cost + max(p.horizon_hold_slots - HOLD_EXPLICIT, 0) * b


def _case(rng, p):
    """A closed-loop-like planning state: M_p⁻¹ (4 × 4 array), r̂_{n−1}, η."""
    h = p.altitude_m
    r = rng.uniform(0.1, 1.5) * h
    th = rng.uniform(-np.pi, np.pi)
    xhat, yhat = r * math.cos(th), r * math.sin(th)
    w = p.max_speed_mps * p.slot_s
    dr, dth = rng.uniform(0.0, 1.2) * w, rng.uniform(-np.pi, np.pi)
    sd = np.sqrt([10 ** rng.uniform(-4, -1), 10 ** rng.uniform(-4, -1),
                  10 ** rng.uniform(-3, 0), 10 ** rng.uniform(-3, 0)])
    m = np.diag(sd) @ np.corrcoef(rng.normal(size=(4, 8))) @ np.diag(sd)
    g, qs = _gq(p)
    info = np.linalg.inv(g @ m @ g.T + qs)
    info = 0.5 * (info + info.T)
    return info, xhat, yhat, xhat + dr * math.cos(dth), yhat + dr * math.sin(dth)


def _plan(p, info, xhat, yhat, eta_x, eta_y, alpha, plan=None):
    """The policy's plan (the kernel run by NumPy, as ``simulate`` runs it; the compiled
    engine is compared with ``simulate`` below): (result, plan array (K, 2))."""
    buf = np.full(rp.PLAN_LEN, np.nan) if plan is None else plan
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r = rp.plan_receding_plane(eta_x, eta_y, xhat, yhat, p.altitude_m,
                                   sym4_from_array(info), alpha,
                                   optimal_state(p, alpha).x_star_m, buf, p.constants(),
                                   receding_options(p))
    return r, buf[:2 * p.horizon_slots].reshape(-1, 2)


# ------------------------------------------------------------------------------ tests
def test_reference_fisher_matches_the_kernel():
    p = _params(a4=3.0)
    k = p.constants()
    rng = np.random.default_rng(0)
    for _ in range(5):
        s = rng.normal(size=4) * [40, 40, 8, 8]
        got = sym4_to_array(plane_fisher_information(*s, 60.0, 1.5, k))
        ref = _fisher(*(np.array([v]) for v in s), 60.0, 1.5, p)[0]
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("hold", [0, 2, 20])
def test_plan_cost_matches_numpy_recursion(hold):
    rng = np.random.default_rng(1)
    for h, alpha, vz in ((50.0, 0.5, 0.0), (120.0, 0.0, 2.0), (20.0, 1.0, -1.0)):
        p = _params(altitude_m=h, horizon_slots=4, horizon_hold_slots=hold)
        k = p.constants()
        for _ in range(3):
            info, xhat, yhat, _, _ = _case(rng, p)
            px = xhat + np.cumsum(rng.uniform(-6, 6, size=(3, 4)), axis=1)
            py = yhat + np.cumsum(rng.uniform(-6, 6, size=(3, 4)), axis=1)
            ref = _reference_cost(px, py, xhat, yhat, info, h, vz, alpha, p)
            got = [rp.plane_plan_cost(a, b, 4, xhat, yhat, sym4_from_array(info), h, vz,
                                      alpha, k, float(hold))
                   for a, b in zip(px, py, strict=True)]
            np.testing.assert_allclose(got, ref, rtol=1e-8)


def test_reduction_to_the_line_plan_cost():
    """y = v_y = 0, a4 → ∞, a plan on the x-axis: the (x, v_x) part of the plane cost is the
    line's plan cost; the y axis gets no information (its part is the prior propagated)."""
    rng = np.random.default_rng(2)
    p = _params(a4=1e12, horizon_slots=3, horizon_hold_slots=20)
    k = p.constants()
    g, qs = _gq(p)
    for alpha in (0.0, 0.3, 1.0):
        info, xhat, _, eta_x, _ = _case(rng, p)
        # block-diagonal prior: the x block of the random one, y independent
        rx = info[np.ix_([0, 2], [0, 2])]
        ry = np.array([[3.0, -0.5], [-0.5, 0.4]])
        full = np.zeros((4, 4))
        full[np.ix_([0, 2], [0, 2])] = rx
        full[np.ix_([1, 3], [1, 3])] = ry
        xs = xhat + np.cumsum(rng.uniform(-6, 6, size=3))
        got = rp.plane_plan_cost(xs, np.zeros(3), 3, xhat, 0.0, sym4_from_array(full),
                                 p.altitude_m, 0.0, alpha, k, 20.0)
        line = plan_cost(xs, 3, xhat, rx[0, 0], rx[0, 1], rx[1, 1], alpha, k, 20.0)
        # the y axis: M_1 = Mp_y, then prediction only (G, Q_s of one axis)
        gy, qy = g[np.ix_([0, 2], [0, 2])], qs[np.ix_([0, 2], [0, 2])]
        m = np.linalg.inv(ry)
        wy = alpha * m[0, 0] + (1 - alpha) * m[1, 1]
        for _ in range(2 + HOLD_EXPLICIT):
            m = gy @ m @ gy.T + qy
            b = alpha * m[0, 0] + (1 - alpha) * m[1, 1]
            wy += b
        wy += (p.horizon_hold_slots - HOLD_EXPLICIT) * b
        assert got == pytest.approx(line + wy, rel=1e-9)


def _brute_force_k2(p, info, xhat, yhat, eta_x, eta_y, alpha, n_r=6, n_a=16):
    """Minimum cost over K = 2 plans: polar grids over the step-1 feasible set and, for each
    step-1 point, over its step-2 set, then scipy SLSQP from the best 2 grid plans."""
    from scipy.optimize import minimize

    w = p.max_speed_mps * p.slot_s
    rq = p.qos_radius_m if p.rate_threshold_bps_hz > 0 else np.inf
    h = p.altitude_m
    dx, dy = eta_x - xhat, eta_y - yhat
    rad = w * np.sqrt((np.arange(n_r) + 0.5) / n_r)
    ang = np.linspace(0, 2 * np.pi, n_a, endpoint=False)
    ox = np.concatenate([[0.0], (rad[:, None] * np.cos(ang)).ravel(), w * np.cos(ang)])
    oy = np.concatenate([[0.0], (rad[:, None] * np.sin(ang)).ravel(), w * np.sin(ang)])
    x1, y1 = eta_x + ox, eta_y + oy
    ok = x1**2 + y1**2 <= rq**2
    x1, y1 = x1[ok], y1[ok]
    px = np.stack([np.repeat(x1, ox.size), (x1[:, None] + dx + ox).ravel()], 1)
    py = np.stack([np.repeat(y1, oy.size), (y1[:, None] + dy + oy).ravel()], 1)
    ok = px[:, 1] ** 2 + py[:, 1] ** 2 <= rq**2
    px, py = px[ok], py[ok]
    cost = _reference_cost(px, py, xhat, yhat, info, h, 0.0, alpha, p)
    best = float(cost.min())

    def f(z):
        return float(_reference_cost(z[None, :2], z[None, 2:], xhat, yhat, info, h, 0.0,
                                     alpha, p)[0])

    cons = [{"type": "ineq", "fun": lambda z: w**2 - (z[0] - eta_x)**2 - (z[2] - eta_y)**2},
            {"type": "ineq",
             "fun": lambda z: w**2 - (z[1] - z[0] - dx)**2 - (z[3] - z[2] - dy)**2}]
    if rq < np.inf:
        cons += [{"type": "ineq", "fun": lambda z: rq**2 - z[0]**2 - z[2]**2},
                 {"type": "ineq", "fun": lambda z: rq**2 - z[1]**2 - z[3]**2}]
    for i in np.argsort(cost)[:2]:
        z0 = np.array([px[i, 0], px[i, 1], py[i, 0], py[i, 1]])
        r = minimize(f, z0, method="SLSQP", constraints=cons,
                     options={"ftol": 1e-13, "maxiter": 100})
        if r.success and min(c["fun"](r.x) for c in cons) >= -1e-9:
            best = min(best, float(r.fun))
    return best


def brute_force_gaps(n_cases, seed=10, hold=20):
    """Relative gaps cost(policy) / cost(brute force) − 1 of K = 2 plans on random states
    (also used by ``benchmarks/receding_plane_gaps.py``)."""
    rng = np.random.default_rng(seed)
    settings_ = ((50.0, 0.5, 0.0), (100.0, 0.0, 0.0), (30.0, 1.0, 0.0), (50.0, 0.25, 11.0))
    gaps = []
    for i in range(n_cases):
        h, alpha, gamma = settings_[i % len(settings_)]
        p = _params(altitude_m=h, horizon_slots=2, horizon_hold_slots=hold,
                    rate_threshold_bps_hz=gamma)
        info, xhat, yhat, eta_x, eta_y = _case(rng, p)
        if gamma > 0:  # keep the state inside the QoS region
            s = min(1.0, 0.9 * p.qos_radius_m / math.hypot(eta_x, eta_y))
            xhat, yhat, eta_x, eta_y = xhat * s, yhat * s, eta_x * s, eta_y * s
        r, plan = _plan(p, info, xhat, yhat, eta_x, eta_y, alpha)
        ref = _brute_force_k2(p, info, xhat, yhat, eta_x, eta_y, alpha)
        got = _reference_cost(plan[None, :, 0], plan[None, :, 1], xhat, yhat, info, h, 0.0,
                              alpha, p)[0]
        assert got == pytest.approx(r.cost, rel=1e-8)
        gaps.append(got / ref - 1.0)
    return np.array(gaps)


def test_k2_plans_against_brute_force():
    # the distribution on more states: benchmarks/receding_plane_gaps.py (quoted in the
    # receding_plane module docstring); here a sample of 8
    gaps = brute_force_gaps(8)
    assert np.median(gaps) <= 1e-4, gaps
    assert np.mean(gaps <= 0.01) >= 7 / 8, gaps
    assert gaps.max() <= 0.03, gaps


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), gamma=st.sampled_from([0.0, 11.0, 12.0]),
       kk=st.integers(1, 6), warm=st.booleans(), climb=st.booleans())
def test_plans_are_always_feasible(seed, gamma, kk, warm, climb):
    rng = np.random.default_rng(seed)
    extra = {"max_climb_mps": 4.0, "min_altitude_m": 20.0, "max_altitude_m": 90.0} if climb \
        else {}
    p = _params(rate_threshold_bps_hz=gamma, horizon_slots=kk, **extra)
    info, xhat, yhat, eta_x, eta_y = _case(rng, p)
    w = p.max_speed_mps * p.slot_s
    buf = np.full(rp.PLAN_LEN, np.nan)
    if warm:
        buf[:2 * kk] = rng.normal(size=2 * kk) * 60.0
    r, plan = _plan(p, info, xhat, yhat, eta_x, eta_y, 0.4, buf)
    k = p.constants()
    from uavisac.design.p1_plane import plane_qos_radius

    if not r.qos_ok:
        assert np.isnan(buf[0]) and r.evaluations == 0
        return
    rq = plane_qos_radius(r.altitude_m, k)
    assert abs(r.altitude_m - p.altitude_m) <= p.max_climb_mps * p.slot_s + 1e-12
    assert (r.x_m, r.y_m) == (plan[0, 0], plan[0, 1])
    cx, cy = eta_x, eta_y
    for i in range(kk):
        assert math.hypot(plan[i, 0] - cx, plan[i, 1] - cy) <= w * (1 + 1e-12) + 1e-9
        if math.hypot(cx, cy) - w <= rq:  # the QoS disc is reachable at this step
            assert math.hypot(*plan[i]) <= rq * (1 + 1e-12) + 1e-9
        cx, cy = plan[i, 0] + eta_x - xhat, plan[i, 1] + eta_y - yhat
    assert math.isfinite(r.cost) and r.evaluations > 0


def test_warm_start_is_used_and_carried():
    """The carried plan is a candidate: replanning with a previous plan whose shift is
    feasible as it stands never ends above that shifted plan's cost (reference recursion)."""
    p = _params(horizon_slots=4)
    rng = np.random.default_rng(5)
    done = 0
    while done < 8:
        info, xhat, yhat, eta_x, eta_y = _case(rng, p)
        if math.hypot(eta_x - xhat, eta_y - yhat) > p.max_speed_mps * p.slot_s:
            continue  # holding the last point must be feasible
        cold, plan = _plan(p, info, xhat, yhat, eta_x, eta_y, 0.5)
        cost = _reference_cost(plan[None, :, 0], plan[None, :, 1], xhat, yhat, info,
                               p.altitude_m, 0.0, 0.5, p)[0]
        assert cost == pytest.approx(cold.cost, rel=1e-9)
        # a previous plan (r̂, r̆_1, r̆_2, r̆_3): shifted it is (r̆_1, r̆_2, r̆_3, r̆_3)
        buf = np.full(rp.PLAN_LEN, np.nan)
        buf[0:2] = xhat, yhat
        buf[2:8] = plan[:3].ravel()
        shifted = np.concatenate([plan[:3], plan[2:3]])
        ref = _reference_cost(shifted[None, :, 0], shifted[None, :, 1], xhat, yhat, info,
                              p.altitude_m, 0.0, 0.5, p)[0]
        warm, new = _plan(p, info, xhat, yhat, eta_x, eta_y, 0.5, buf)
        assert warm.cost <= ref * (1 + 1e-12)
        assert warm.evaluations >= 1 and (new[0] == (warm.x_m, warm.y_m)).all()
        done += 1


def test_registered_in_the_plane():
    assert "receding-horizon" in PLANE_POLICIES
    check_plane_policy("receding-horizon")
    spec = get_policy("receding-horizon", "plane")
    assert spec.function is plane_receding_horizon and spec.options is receding_options
    assert spec.state_length == rp.PLAN_LEN and rp.PLAN_LEN == 2 * 50


def _scaled_diff(a, b):
    scale = np.nanmax(np.abs(b), axis=0)
    scale[~np.isfinite(scale) | (scale == 0)] = 1.0
    return np.abs(np.nan_to_num(a) - np.nan_to_num(b)) / np.maximum(
        np.abs(np.nan_to_num(b)), scale)


#: Engine (and tracker) vs simulate for the plane receding-horizon. The plan search is
#: ill-conditioned along flat directions of the plan cost: a relative change of 1e-13 in η
#: moves the plan found by up to ~1e-7 m (measured on 200 random states), so the rounding
#: differences of compiled and NumPy arithmetic (fused multiply-adds) grow from slot to
#: slot: ~1e-10 m after the first slot, ~1e-7 m after a few, and after tens of slots a near
#: tie between two plans can flip (traces then differ at 1e-2 of their scale). Compared
#: here: the first SHORT_SLOTS slots. The engine itself is bit-identical across threads and
#: chunk sizes (asserted over 25 slots).
ENGINE_RTOL = 1e-6
SHORT_SLOTS = 6


def test_engine_equals_simulate_and_is_thread_and_chunk_invariant():
    p = SystemParams()
    scen = Scenario(geometry="plane", slots=25, object_turn_rate_dps=8.0)
    kw = dict(params=p, scenario=scen, policy="receding-horizon", alpha=0.5, trials=70, seed=5,
              trace_trials=(0, 69))
    a = run_montecarlo(threads=1, chunk=64, **kw)
    b = run_montecarlo(threads=min(2, numba.config.NUMBA_NUM_THREADS), chunk=128, **kw)
    np.testing.assert_array_equal(a.sums, b.sums)
    np.testing.assert_array_equal(a.traces, b.traces)
    short = scen.replace(slots=SHORT_SLOTS)
    for t in (0, 69):
        ref = simulate(p, short, "receding-horizon", 0.5, seed=5, trial=t).trace
        got = a.trace(t)[:SHORT_SLOTS + 1]
        assert _scaled_diff(got, ref).max() <= ENGINE_RTOL
        it = PLANE_TRACE.index("design_iters")
        np.testing.assert_array_equal(got[:, it], ref[:, it])
        assert np.all(got[1:, it] > 0)


def test_tracker_reproduces_simulate():
    p = SystemParams()
    r = simulate(p, Scenario(geometry="plane", slots=SHORT_SLOTS), "receding-horizon", 0.5,
                 seed=2)
    c = r.column
    s0 = [c("est_x_m")[0], c("est_y_m")[0], c("est_vx_mps")[0], c("est_vy_mps")[0]]
    trk = PlaneRealTimeTracker(p, "receding-horizon", 0.5, s0, np.eye(4),
                               (c("uav_x_m")[0], 0.0), (c("uav_vx_mps")[0], 0.0))
    wp = trk.plan()
    for n in range(1, SHORT_SLOTS + 1):
        assert wp.uav_x_m == pytest.approx(c("uav_x_m")[n], rel=ENGINE_RTOL)
        assert wp.uav_y_m == pytest.approx(c("uav_y_m")[n], rel=ENGINE_RTOL, abs=1e-6)
        assert wp.design_iters == c("design_iters")[n]
        y = [c("meas_elev_rad")[n], c("meas_azim_rad")[n], c("meas_delay_s")[n],
             c("meas_doppler_hz")[n]]
        _, wp = trk.step(y)


@pytest.mark.parametrize("h, alpha", [(50.0, 0.5), (100.0, 0.0)])
def test_monte_carlo_not_worse_than_proposed_and_fixed_angle(h, alpha):
    """Mean weighted actual PCRB over slots 1..60 (4 batches of 128 trials, batch-means
    standard error below 0.5 %): receding-horizon <= 1.01 × min(proposed, fixed-angle)."""
    p = _params(altitude_m=h)
    scen = Scenario(geometry="plane", slots=60)
    mean = {}
    for pol in ("proposed", "fixed-angle", "receding-horizon"):
        ms = [float(run_montecarlo(p, scen, pol, alpha, trials=128, seed=s)
                    .stats["mean_pcrb_weighted_actual"][1:].mean()) for s in range(4)]
        mean[pol] = np.mean(ms)
        assert np.std(ms, ddof=1) / 2.0 < 0.005 * mean[pol], (pol, ms)
    assert mean["receding-horizon"] <= 1.01 * min(mean["proposed"], mean["fixed-angle"]), mean
