"""Tests of the several-objects allocation and joint design (uavisac.design.objects, issue
18): the exact allocation against cvxpy and against a brute force over the simplex, the
symmetric case, the QoS share, and the joint design against a fine grid × exact allocation.

Expected values come from independent computations: cvxpy on the rational form of f_k built
here by scipy's generalized eigen-solver (and direct 4 × 4 inverses with NumPy for the
objective values), brute-force grids over the simplex and over the UAV displacement."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.linalg

from uavisac.bounds.plane import plane_fisher_information
from uavisac.design import objects as ob
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.params import SystemParams
from uavisac.sym4 import sym4_from_array, sym4_to_array

P0 = SystemParams()
K = P0.constants()
W = np.diag([1.0, 1.0, 0.0, 0.0])


def _prior(rng, k=K):
    """A closed-loop-like prior information M_p⁻¹ (4 × 4 array)."""
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    m = q @ np.diag(10.0 ** rng.uniform(-3, 0, 4)) @ q.T
    g = np.kron(transition_matrix(k.slot_s), np.eye(2))
    qs = np.kron(process_noise_cov(k.slot_s, k.process_noise), np.eye(2))
    info = np.linalg.inv(g @ m @ g.T + qs)
    return 0.5 * (info + info.T)


def _fisher(rng, k=K):
    x, y = rng.uniform(-90, 90, 2)
    vx, vy = rng.uniform(-20, 20, 2)
    return sym4_to_array(plane_fisher_information(x, y, vx, vy, k.altitude_m, 0.0, k))


def _weights(alpha):
    return np.diag([alpha, alpha, 1.0 - alpha, 1.0 - alpha])


def f_direct(p, j, alpha, beta):
    """f_k(β) by a direct 4 × 4 inverse (NumPy)."""
    return float(np.trace(_weights(alpha) @ np.linalg.inv(p + beta * j)))


def _case(rng, m):
    ps = [_prior(rng) for _ in range(m)]
    js = [_fisher(rng) for _ in range(m)]
    alpha = float(rng.uniform())
    w = rng.uniform(0.2, 2.0, m)
    return ps, js, alpha, w


def _terms(ps, js, alpha):
    m = len(ps)
    c = np.zeros((m, 4))
    lam = np.zeros((m, 4))
    for i in range(m):
        ob.object_terms(sym4_from_array(ps[i]), sym4_from_array(js[i]), alpha, c, lam, i)
    return c, lam


def _rational_scipy(p, j, alpha):
    """(c, λ) of f(β) = Σ c_i/(1 + β λ_i) by scipy's generalized eigenproblem J v = λ P v
    (Vᵀ P V = I: (P + βJ)⁻¹ = V (I + βΛ)⁻¹ Vᵀ)."""
    lam, v = scipy.linalg.eigh(j, p)
    c = np.einsum("ji,jk,ki->i", v, _weights(alpha), v)
    return np.clip(c, 0, None), np.clip(lam, 0, None)


def _rational_value(rat, w, beta):
    """w_k f_k(β_k) per object from the rational forms ``rat`` (list of (c, λ))."""
    return np.array([w[i] * np.sum(c / (1.0 + lam * beta[i])) for i, (c, lam) in
                     enumerate(rat)])


def _cvxpy_solve(rat, w, lo, objective, scale, kappa, tol):
    """One Clarabel solve of the allocation: each object's w_k f_k divided by ``scale``
    (the objective at uniform shares, so that it is ~1) and each term c/(1 + λβ) written
    (c/κ) / ((1 + λβ)/κ), κ = ``kappa[k, q]`` (so that the argument of inv_pos is ~1 at the
    optimum); the epigraph (t) for "max". Returns (value, shares, status)."""
    cp = pytest.importorskip("cvxpy")
    m = len(rat)
    b = cp.Variable(m)
    cons = [cp.sum(b) == 1, b >= lo]
    fs = []
    for i, (c, lam) in enumerate(rat):
        terms = [w[i] * c[lam <= 0].sum() / scale]  # directions without information
        for q in range(4):
            if lam[q] > 0 and c[q] > 0:
                k = kappa[i, q]
                terms.append(w[i] * c[q] / (scale * k) * cp.inv_pos((1.0 + lam[q] * b[i]) / k))
        fs.append(sum(terms))
    if objective == "sum":
        prob = cp.Problem(cp.Minimize(sum(fs)), cons)
    else:
        t = cp.Variable()
        prob = cp.Problem(cp.Minimize(t), cons + [f <= t for f in fs])
    with warnings.catch_warnings():
        # "optimal_inaccurate" at the tight tolerances: the result is checked by the test
        warnings.filterwarnings("ignore", "Solution may be inaccurate")
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol,
                   max_iter=400)
    return float(prob.value) * scale, np.clip(np.array(b.value), 0.0, 1.0), prob.status


def _cvxpy(ps, js, alpha, w, lo, objective):
    """cvxpy's optimum of the allocation (value, shares), on the rational form built by
    scipy (independent of design.objects).

    Conditioning. The eigenvalues λ reach ~1e5 (closed-loop-like priors against the
    full-power Fisher information), so the terms c/(1 + λβ) span [1e-5 c, c] and, for
    "max", objects with tiny optimal shares (1e-6..1e-4, f_k steep there: |f_k'| ~ cλ)
    have epigraph multipliers ~1e-5 of the others: Clarabel on the plain formulation
    reports "inaccurate" and its optimum is off by up to 1e-4 relative (4 of 12 "max" cases
    beyond 1e-6 with seed 12, tightening its tolerances makes it worse; SCS is off by
    10-70 %). Each term rescaled by κ = 1 + λ β̂ at cvxpy's own previous solution β̂ (so
    that every inv_pos argument is ~1 at the optimum), solved three times (β̂ = 0, then
    twice the previous shares; tolerance 1e-10, the last 1e-12), agrees with the exact
    allocation to 6e-11 relative ("max") and 1.2e-12 ("sum") in all 12 cases of each test;
    over 60 cases (three seeds for "max", two for "sum") to 3.4e-10 at most."""
    m = len(ps)
    rat = [_rational_scipy(ps[i], js[i], alpha) for i in range(m)]
    fu = _rational_value(rat, w, np.full(m, 1.0 / m))
    scale = fu.sum() if objective == "sum" else fu.max()
    beta = np.zeros(m)
    for tol in (1e-10, 1e-10, 1e-12):
        kappa = np.array([1.0 + lam * beta[i] for i, (_, lam) in enumerate(rat)])
        value, beta, status = _cvxpy_solve(rat, w, lo, objective, scale, kappa, tol)
        assert status in ("optimal", "optimal_inaccurate"), status
    return value, beta


def _sum_curvature(ps, js, alpha, w, beta):
    """w_k f_k''(β_k) per object (the scipy rational form), for the sum's share bound."""
    out = []
    for i in range(len(ps)):
        c, lam = _rational_scipy(ps[i], js[i], alpha)
        out.append(w[i] * np.sum(2.0 * c * lam ** 2 / (1.0 + lam * beta[i]) ** 3))
    return np.array(out)


def _alloc(objective, ps, js, alpha, w, lo):
    m = len(ps)
    c, lam = _terms(ps, js, alpha)
    beta = np.zeros(m)
    code = ob.OBJ_SUM if objective == "sum" else ob.OBJ_MAX
    v = ob.allocate(code, c, lam, np.asarray(w, float), np.asarray(lo, float), m, beta,
                    np.zeros(m))
    return v, beta


def _value(objective, ps, js, alpha, w, beta):
    vals = [w[i] * f_direct(ps[i], js[i], alpha, beta[i]) for i in range(len(ps))]
    return sum(vals) if objective == "sum" else max(vals)


def test_rational_form_matches_direct_inverse():
    rng = np.random.default_rng(3)
    for _ in range(20):
        ps, js, alpha, _ = _case(rng, 1)
        c, lam = _terms(ps, js, alpha)
        for beta in (0.0, 0.01, 0.3, 1.0):
            ref = f_direct(ps[0], js[0], alpha, beta)
            got = ob.share_value(c, lam, 0, beta)
            assert got == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("objective", ["sum", "max"])
def test_allocation_against_cvxpy(objective):
    """All 12 cases agree with cvxpy's optimum to 1e-6 relative (the oracle's conditioning:
    :func:`_cvxpy`). The shares: "max" to 1e-6 (unique: every object's w_k f_k is strictly
    decreasing, so the optimal level fixes each binding object's least share and the others
    sit at their bounds; measured 1e-10); "sum" (unique: each f_k strictly convex) within
    what cvxpy's own suboptimality allows — its value is flat near the optimum (f_k'' ~
    2c/(λβ³) for large shares), so a gap ε leaves the shares free by sqrt(2ε/h_k),
    h_k = w_k f_k''(β_k): |Δβ_k| <= 2 sqrt(2 ε/h_k) with ε the gap of cvxpy's shares (direct
    inverses; at least 1e-12 of the value, the rounding of the inverses), measured
    |Δβ| <= 1e-6."""
    rng = np.random.default_rng(11 if objective == "sum" else 12)
    for trial in range(12):
        m = 2 + trial % 4
        ps, js, alpha, w = _case(rng, m)
        lo = np.zeros(m)
        if trial % 2:
            lo[trial % m] = rng.uniform(0.0, 0.6)  # the served object's QoS share
        v, beta = _alloc(objective, ps, js, alpha, w, lo)
        assert beta.sum() == pytest.approx(1.0, abs=1e-14)
        assert np.all(beta >= lo - 1e-15)
        # the value is the objective at these shares (direct inverses)
        assert v == pytest.approx(_value(objective, ps, js, alpha, w, beta), rel=1e-9)
        ref, b = _cvxpy(ps, js, alpha, w, lo, objective)
        assert abs(v - ref) <= 1e-6 * ref, (trial, v, ref)
        # cvxpy's shares (projected on the bounds), by direct inverses: none better than ours
        b = np.maximum(b, lo)
        b = b / b.sum()
        achieved = _value(objective, ps, js, alpha, w, b)
        assert v <= achieved * (1 + 1e-9), (trial, v, achieved)
        if objective == "max":
            np.testing.assert_allclose(beta, b, rtol=0, atol=1e-6)
        else:
            h = _sum_curvature(ps, js, alpha, w, beta)
            gap = max(achieved - v, 1e-12 * v)  # below 1e-12 v: rounding of the inverses
            assert np.all(np.abs(beta - b) <= 2 * np.sqrt(2 * gap / h)), (trial, beta, b)


def test_identical_objects_get_uniform_shares():
    rng = np.random.default_rng(5)
    for m in (2, 3, 7, 16):
        ps, js, alpha, _ = _case(rng, 1)
        v, beta = _alloc("sum", ps * m, js * m, alpha, np.ones(m), np.zeros(m))
        np.testing.assert_allclose(beta, np.full(m, 1.0 / m), rtol=1e-9)
        v, beta = _alloc("max", ps * m, js * m, alpha, np.ones(m), np.zeros(m))
        np.testing.assert_allclose(beta, np.full(m, 1.0 / m), rtol=1e-9)


@pytest.mark.parametrize("objective", ["sum", "max"])
def test_allocation_against_simplex_grid(objective):
    """M = 3 on a 1/400 grid of the simplex: none better than the exact allocation; the
    grid's best within its resolution of it."""
    rng = np.random.default_rng(21)
    g = np.linspace(0, 1, 401)
    b1, b2 = np.meshgrid(g, g, indexing="ij")
    ok = b1 + b2 <= 1 + 1e-12
    grid = np.stack([b1[ok], b2[ok], np.clip(1 - b1[ok] - b2[ok], 0, None)], axis=1)
    for _ in range(4):
        ps, js, alpha, w = _case(rng, 3)
        v, _ = _alloc(objective, ps, js, alpha, w, np.zeros(3))
        fs = []
        for i in range(3):
            c, lam = _rational_scipy(ps[i], js[i], alpha)
            fs.append(w[i] * (c / (1.0 + grid[:, i:i + 1] * lam)).sum(axis=1))
        fs = np.array(fs)
        vals = fs.sum(axis=0) if objective == "sum" else fs.max(axis=0)
        assert v <= vals.min() * (1 + 1e-9)
        assert vals.min() <= v * 1.01


def test_served_lower_bound_and_qos_share():
    h = K.altitude_m
    # the QoS share is 1 on the boundary of the plane's QoS disc (radius x_c at full power)
    assert ob.qos_share(K.qos_radius_m, 0.0, h, K) == pytest.approx(1.0, rel=1e-12)
    assert ob.qos_share(0.0, 0.0, h, K) == pytest.approx(K.qos_gain * h * h / K.snr_const_m2)
    rng = np.random.default_rng(8)
    ps, js, alpha, w = _case(rng, 3)
    _, free = _alloc("sum", ps, js, alpha, w, np.zeros(3))
    i = int(np.argmin(free))
    lo = np.zeros(3)
    lo[i] = min(0.9, free[i] + 0.3)
    _, beta = _alloc("sum", ps, js, alpha, w, lo)
    assert beta[i] == pytest.approx(lo[i], rel=1e-12)  # the bound is active


def test_zero_share_is_the_prior():
    rng = np.random.default_rng(9)
    ps, js, alpha, _ = _case(rng, 1)
    c, lam = _terms(ps, js, alpha)
    ref = float(np.trace(_weights(alpha) @ np.linalg.inv(ps[0])))
    assert ob.share_value(c, lam, 0, 0.0) == pytest.approx(ref, rel=1e-10)


# ------------------------------------------------------------------------- joint design
def test_joint_design_against_brute_force():
    """The joint design within 0.1 % of the brute force (fine grid × exact allocation,
    tests/objects_reference.py) in >= 99 % of 300 random states with M = 1..4 (the 99.9 %
    count over 10⁴ states: benchmarks/objects_design_gaps.py, docs/objects.md)."""
    from objects_reference import brute_force, random_state, solve

    rng = np.random.default_rng(2026)
    n = 0
    good = 0
    for trial in range(300):
        m = 1 + trial % 4
        st = random_state(rng, m, K)
        dx, dy, v, ok, _ = solve(*st, K)
        bdx, bdy, bv = brute_force(*st, K, 0.25)
        if not ok:
            assert math.isnan(bv)
            continue
        assert dx * dx + dy * dy <= (K.max_speed_mps * K.slot_s) ** 2 * (1 + 1e-12)
        n += 1
        good += v <= bv * (1 + 1e-3)
    assert n >= 200
    assert good >= 0.99 * n, (good, n)
