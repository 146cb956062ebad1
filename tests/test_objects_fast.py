"""Tests of the fast joint design of several objects (issue 18; uavisac.design.objects):
the fixed-share objective's cheap value and exact jet against an independent NumPy form,
the joint objective's envelope gradient against finite differences of the exact
allocation, the ``uniform`` design against a brute force, climbing against a scan of the
altitudes, and M = 1 of ``uniform`` being the plane's ``proposed``.

Expected values: the NumPy oracle ``f_numpy`` of tests/test_p1_plane.py (4 × 4 Jacobian
rows, weights, np.linalg.inv) with the noise variances divided by the share written here;
finite differences; brute-force grids over the UAV displacement."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from objects_reference import brute_force, random_state
from test_p1_plane import f_numpy
from uavisac.design import objects as ob
from uavisac.design.p1_plane import feasible_altitudes, plane_qos_radius, project_feasible
from uavisac.params import SystemParams
from uavisac.sym4 import sym4_from_array

P0 = SystemParams()
K = P0.constants()
KC = P0.replace(max_climb_mps=5.0, min_altitude_m=20.0, max_altitude_m=90.0).constants()


def _beam(k, share):
    """The constants of a beam with power share ``share``, written from the model (every
    measurement variance divided by the share; the SNR constant times it)."""
    return k._replace(var_scale_1=k.var_scale_1 / share, var_scale_2=k.var_scale_2 / share,
                      var_scale_3=k.var_scale_3 / share, var_scale_4=k.var_scale_4 / share,
                      snr_const_m2=k.snr_const_m2 * share)


def _full(row):
    a = np.empty((4, 4))
    iu = np.triu_indices(4)
    a[iu] = row
    a.T[iu] = row
    return a


def _numpy_sum(x, y, st, shares, h, hp, k):
    """Σ_k w_k f_k(r̆_s + η_k − η_s) at fixed shares, by f_numpy (arrays x, y)."""
    ex, ey, xh, yh, infos, w, alpha, served, _ = st
    tot = 0.0
    for i in range(ex.size):
        tot = tot + w[i] * f_numpy(x + ex[i] - ex[served], y + ey[i] - ey[served], h, xh[i],
                                   yh[i], hp, sym4_from_array(_full(infos[i])), alpha,
                                   _beam(k, shares[i]))
    return tot


def _d1(fn, x, y, dx, dy, h):
    s = np.array([-2.0, -1.0, 1.0, 2.0])
    v = fn(x + s * h * dx, y + s * h * dy)
    return (v[0] - 8.0 * v[1] + 8.0 * v[2] - v[3]) / (12.0 * h)


def _data(st, shares, h, hp, k, objective=ob.OBJ_SUM):
    ex, ey, xh, yh, infos, w, alpha, served, _ = st
    m = ex.size
    sl = ob.objects_slot_arrays(m, ex, ey, xh, yh, w)
    return ob.design_data(h, hp, infos, alpha, served, objective, m, sl,
                          np.asarray(shares, float), k, np.empty((m, ob.NB)),
                          np.empty((m, ob.NB)))


def test_fixed_share_value_and_jet_against_numpy():
    """At random fixed shares (some 0) the fast value of the sum and the max equal the NumPy
    oracle; the summed jet's gradient equals fourth-order differences of the oracle and its
    Hessian central differences of that gradient (to 1e-4: the plane jet's Hessian has a
    known 1.5e-5 error, tests/test_p1_plane.py)."""
    rng = np.random.default_rng(31)
    for trial in range(24):
        m = 1 + trial % 4
        st = random_state(rng, m, K)
        shares = rng.dirichlet(np.ones(m))
        if m > 1 and trial % 3 == 0:
            shares[trial % m] = 0.0
            shares /= shares.sum()
        h = K.altitude_m
        hp = h + (rng.uniform(-1, 1) if trial % 2 else 0.0)
        d = _data(st, shares, h, hp, K)
        ex, ey = st[0], st[1]
        s = st[7]
        x = ex[s] + rng.uniform(-5, 5)
        y = ey[s] + rng.uniform(-5, 5)
        ref = float(_numpy_sum(np.array(x), np.array(y), st, np.where(shares > 0, shares, 1e-300),
                               h, hp, K))
        assert ob.objects_fast_value(x, y, d) == pytest.approx(ref, rel=1e-9)
        j = ob.objects_fast_jet(x, y, d)
        assert j.value == pytest.approx(ref, rel=1e-9)
        dm = _data(st, shares, h, hp, K, ob.OBJ_MAX)
        per = [st[5][i] * float(_numpy_sum(np.array(x), np.array(y),
                                           (*st[:5], np.eye(m)[i], *st[6:]),
                                           np.where(shares > 0, shares, 1e-300), h, hp, K))
               for i in range(m)]
        assert ob.objects_fast_value(x, y, dm) == pytest.approx(max(per), rel=1e-9)
        step = 1e-3 * max(1.0, math.hypot(x, y))

        def f(u, v, st=st, sh=np.where(shares > 0, shares, 1e-300), h=h, hp=hp):
            return _numpy_sum(u, v, st, sh, h, hp, K)

        gx = _d1(f, x, y, 1.0, 0.0, step)
        gy = _d1(f, x, y, 0.0, 1.0, step)
        gs = math.hypot(gx, gy)
        assert abs(j.grad_x - gx) <= 1e-6 * gs and abs(j.grad_y - gy) <= 1e-6 * gs

        def grad(u, v, i, d=d):
            return np.array([ob.objects_fast_jet(a, b, d)[i]
                             for a, b in zip(u, v, strict=True)])

        hxx = _d1(lambda u, v: grad(u, v, 1), x, y, 1.0, 0.0, step)
        hxy = _d1(lambda u, v: grad(u, v, 1), x, y, 0.0, 1.0, step)
        hyy = _d1(lambda u, v: grad(u, v, 2), x, y, 0.0, 1.0, step)
        hs = max(abs(hxx), abs(hxy), abs(hyy))
        for got, want in ((j.hess_xx, hxx), (j.hess_xy, hxy), (j.hess_yy, hyy)):
            assert abs(got - want) <= 1e-4 * hs


def _joint_F(st, x, y, h, hp, k):
    """F(r̆_s): the exact allocation at D = η_s − r̆_s (objects_value; tested against cvxpy
    in tests/test_objects_design.py)."""
    ex, ey, xh, yh, infos, w, alpha, served, objective = st
    m = ex.size
    sl = ob.objects_slot_arrays(m, ex, ey, xh, yh, w)
    return ob.objects_value(ex[served] - x, ey[served] - y, h, hp, infos, alpha, served,
                            objective, m, sl, k, False), sl


def _state_and_point(rng, m, objective, near_qos):
    """A random slot state with the given objective and a point r̆_s: with ``near_qos`` the
    served object moved near the QoS circle and the point on 0.75..0.97 of its radius (the
    QoS bound active), else the point within 5 m of η_s."""
    st = list(random_state(rng, m, K))
    st[8] = objective
    s = st[7]
    ex, ey = st[0].copy(), st[1].copy()
    if near_qos:
        a = rng.uniform(0, 2 * np.pi)
        r = K.qos_radius_m * rng.uniform(0.75, 0.97)
        x, y = r * math.cos(a), r * math.sin(a)
        ex[s], ey[s] = x + rng.uniform(-3, 3), y + rng.uniform(-3, 3)
    else:
        x = ex[s] + rng.uniform(-5, 5)
        y = ey[s] + rng.uniform(-5, 5)
    st[0], st[1] = ex, ey
    return tuple(st), x, y


@pytest.mark.parametrize("objective", [ob.OBJ_SUM, ob.OBJ_MAX])
def test_joint_gradient_is_the_envelope_gradient(objective):
    """joint_jet's value is the exact allocation's F and its gradient (the multipliers of
    the allocation) equals central differences of F, also where the served object's QoS
    share is the active bound (points near the QoS circle)."""
    rng = np.random.default_rng(41 + objective)
    n_qos = 0
    n = 0
    for trial in range(60):
        m = 2 + trial % 3
        st, x, y = _state_and_point(rng, m, objective, trial % 3 == 0)
        s = st[7]
        ex = st[0]
        h = K.altitude_m
        f0, sl = _joint_F(st, x, y, h, h, K)
        if not f0 < np.inf:
            continue
        m_ = ex.size
        d = ob.design_data(h, h, st[4], st[6], s, objective, m_, sl, np.ones(m_) / m_, K,
                           np.empty((m_, ob.NB)), np.empty((m_, ob.NB)))
        j = ob.joint_jet(x, y, d)
        # joint_jet's allocation is fast_allocate's (4 x 4 algebra), F's the rational forms':
        # both are within ~1e-11 of 40-digit arithmetic (test_share_jet_against_mpmath)
        assert j.value == pytest.approx(f0, rel=1e-10)
        eps = 1e-4 * max(1.0, math.hypot(x, y))
        fx = [_joint_F(st, x + e, y, h, h, K)[0] for e in (-eps, eps)]
        fy = [_joint_F(st, x, y + e, h, h, K)[0] for e in (-eps, eps)]
        gx = (fx[1] - fx[0]) / (2 * eps)
        gy = (fy[1] - fy[0]) / (2 * eps)
        # skip stencils across a change of the active set (F is not differentiable there)
        gxl = (f0 - fx[0]) / eps
        gxr = (fx[1] - f0) / eps
        if abs(gxl - gxr) > 1e-3 * max(abs(gxl), abs(gxr), 1e-12) * 10:
            continue
        gs = math.hypot(gx, gy)
        tol = 1e-5 * gs + 1e-12
        assert abs(j.grad_x - gx) <= tol and abs(j.grad_y - gy) <= tol, (
            trial, (j.grad_x, j.grad_y), (gx, gy))
        n += 1
        lo = sl.lo[s]
        n_qos += lo > 0 and sl.beta[s] <= lo * (1 + 1e-12)
    assert n >= 40
    assert n_qos >= 3


@numba.njit(error_model="numpy")
def _solve(ex, ey, xh, yh, infos, w, alpha, served, objective, k, fixed, h_prev):
    m = ex.size
    sl = ob.ObjectsSlot(ex, ey, xh, yh, w, np.zeros((m, 4)), np.zeros((m, 4)), np.zeros(m),
                        np.zeros(m), np.zeros(m))
    d = ob.solve_objects(h_prev, infos, alpha, served, objective, m, sl, np.nan, np.nan, k,
                         fixed)
    return d.dx_m, d.dy_m, d.altitude_m, d.value, d.qos_ok, d.evaluations


def test_uniform_design_against_brute_force():
    """``uniform`` (β = 1/M): the design's value within 0.1 % of the brute force of F_β in
    >= 99 % of random states (sum: grid + Newton on the summed jet; max: grid + pattern
    search on the fast values)."""
    rng = np.random.default_rng(77)
    good = 0
    n = 0
    for trial in range(160):
        m = 2 + trial % 3
        # within ~35 m: the QoS disc at share 1/M (radius 50 m at M = 3) mostly in reach
        ex, ey, xh, yh, infos, w, alpha, served, objective = random_state(rng, m, K, 35.0)
        kf = _beam(K, 1.0 / m)
        dx, dy, h, v, ok, _ = _solve(ex, ey, xh, yh, infos, w, alpha, served, objective, kf,
                                     True, K.altitude_m)
        _, _, bv = brute_force(ex, ey, xh, yh, infos, w, alpha, served, objective, kf, 0.25,
                               True)
        if not ok:
            assert math.isnan(bv)
            continue
        assert dx * dx + dy * dy <= (K.max_speed_mps * K.slot_s) ** 2 * (1 + 1e-12)
        n += 1
        good += v <= bv * (1 + 1e-3)
    assert n >= 100
    assert good >= 0.99 * n, (good, n)


@numba.njit(error_model="numpy")
def _brute_climb(ex, ey, xh, yh, infos, w, alpha, served, objective, k, h_prev, n_alt,
                 step_m):
    """min over n_alt altitudes of the feasible range of the joint F (exact allocation,
    objects_value) on a Cartesian grid of the speed disc (projected onto the lens at that
    altitude) refined by a compass search to 1e-4 m. Returns the value (NaN: infeasible)."""
    m = ex.size
    sl = ob.ObjectsSlot(ex, ey, xh, yh, w, np.zeros((m, 4)), np.zeros((m, 4)), np.zeros(m),
                        np.zeros(m), np.zeros(m))
    r = k.max_speed_mps * k.slot_s
    es_x = ex[served]
    es_y = ey[served]
    hl, hu, ok = feasible_altitudes(es_x, es_y, h_prev, k)
    if not ok:
        return np.nan
    n = int(np.ceil(r / step_m))
    best = np.inf
    for ia in range(n_alt):
        h = hl + (hu - hl) * ia / (n_alt - 1)
        rq = plane_qos_radius(h, k)
        bf = np.inf
        bx = es_x
        by = es_y
        for i in range(-n, n + 1):
            for j in range(-n, n + 1):
                dx = i * step_m
                dy = j * step_m
                if dx * dx + dy * dy > r * r:
                    continue
                px, py = project_feasible(es_x - dx, es_y - dy, es_x, es_y, r, rq)
                f = ob.objects_value(es_x - px, es_y - py, h, h_prev, infos, alpha, served,
                                     objective, m, sl, k, False)
                if f < bf:
                    bf, bx, by = f, px, py
        s = step_m
        while s > 1e-4:
            moved = False
            for d in range(4):
                ddx = (s, -s, 0.0, 0.0)[d]
                ddy = (0.0, 0.0, s, -s)[d]
                px, py = project_feasible(bx + ddx, by + ddy, es_x, es_y, r, rq)
                v = ob.objects_value(es_x - px, es_y - py, h, h_prev, infos, alpha, served,
                                     objective, m, sl, k, False)
                if v < bf:
                    bx, by, bf = px, py, v
                    moved = True
            if not moved:
                s *= 0.5
        if bf < best:
            best = bf
    return best


def test_climbing_joint_design_against_altitude_scan():
    """With climbing (±1 m per slot) the joint design (outer altitude grid + golden section)
    is within 0.1 % of the best of 9 altitudes × a 0.5 m grid refined by a compass search
    in >= 97 % of random states, and its altitude is reachable."""
    rng = np.random.default_rng(91)
    good = 0
    n = 0
    for trial in range(40):
        m = 2 + trial % 3
        ex, ey, xh, yh, infos, w, alpha, served, objective = random_state(rng, m, KC)
        hp = float(rng.uniform(30, 80))
        dx, dy, h, v, ok, _ = _solve(ex, ey, xh, yh, infos, w, alpha, served, objective, KC,
                                     False, hp)
        bv = _brute_climb(ex, ey, xh, yh, infos, w, alpha, served, objective, KC, hp, 9, 0.5)
        if not ok:
            assert math.isnan(bv)
            continue
        assert abs(h - hp) <= KC.max_climb_mps * KC.slot_s * (1 + 1e-12)
        n += 1
        good += v <= bv * (1 + 1e-3)
    assert n >= 25
    assert good >= 0.97 * n, (good, n)


def test_uniform_with_one_object_is_the_plane_proposed():
    """M = 1: ``uniform`` is the plane's ``proposed`` (simulate's trace equal to 1e-12)."""
    from uavisac.simulation import objects_loop as ol
    from uavisac.simulation import plane_loop as pl
    from uavisac.simulation.scenario import Scenario
    from uavisac.simulation.setup import prepare_run
    from uavisac.simulation.simulator import run_trial

    sp = Scenario(geometry="plane", slots=12, object_turn_rate_dps=3.0)
    so = Scenario(geometry="objects", slots=12,
                  objects=({"x_m": 0.0, "y_m": 0.0, "vx_mps": 10.0, "vy_mps": 0.0,
                            "turn_rate_dps": 3.0},))
    a = run_trial(prepare_run(None, sp, "proposed", None, 5), 3)
    rows = run_trial(prepare_run(None, so, "uniform", None, 5), 3)[:, ol.R_HEAD:ol.R_HEAD
                                                                    + pl.NP_FIELDS]
    assert np.array_equal(np.isnan(a), np.isnan(rows))
    ok = ~np.isnan(a)
    np.testing.assert_allclose(rows[ok], a[ok], rtol=1e-12, atol=1e-12)


def test_joint_design_with_the_served_object_at_the_qos_circle():
    """The served object's η_s near the QoS circle (|η_s| − x_c in [−3, 5] m): the grid's
    rim points there have β_s = q = 1 (every other object starved), where the QoS
    multiplier must come from the first object to get power; the joint design is within
    0.1 % of the brute force (tests/objects_reference.py) in every feasible state."""
    from objects_reference import solve

    rng = np.random.default_rng(123)
    n = 0
    for trial in range(40):
        m = 2 + trial % 3
        st = list(random_state(rng, m, K))
        s = st[7]
        ex, ey, xh, yh = (a.copy() for a in st[:4])
        r = K.qos_radius_m + rng.uniform(-3.0, 5.0)
        scale = r / math.hypot(ex[s], ey[s])
        ox, oy = ex[s] * (scale - 1), ey[s] * (scale - 1)  # move the served object only
        ex[s] += ox
        ey[s] += oy
        xh[s] += ox
        yh[s] += oy
        st[:4] = ex, ey, xh, yh
        st = tuple(st)
        _, _, v, ok, _ = solve(*st, K)
        _, _, bv = brute_force(*st, K, 0.25)
        if not ok:
            assert math.isnan(bv)
            continue
        n += 1
        assert v <= bv * (1 + 1e-3), (trial, v, bv)
    assert n >= 20


# ------------------------------------------------------- the allocation without eigenvectors
def test_share_jet_against_mpmath():
    """share_jet's f(β) = tr W (M_p⁻¹ + β J)⁻¹, g = −f' and g' = −f'' against 40-digit
    arithmetic (mpmath: the inverse and the traces tr W M J M, tr W M J M J M formed
    directly), at random slot states, positions and shares."""
    import mpmath as mp

    from uavisac.bounds.plane import plane_fisher_information
    from uavisac.sym4 import sym4_to_array

    mp.mp.dps = 40
    rng = np.random.default_rng(7)
    err = []
    for _ in range(60):
        ex, ey, xh, yh, infos, w, alpha, served, objective = random_state(rng, 1, K)
        x, y = ex[0] - rng.uniform(-5, 5), ey[0] - rng.uniform(-5, 5)
        j = plane_fisher_information(x, y, (x - xh[0]) / K.slot_s, (y - yh[0]) / K.slot_s,
                                     K.altitude_m, 0.0, K)
        info = ob.row_sym4(infos, 0)
        beta = float(rng.uniform(1e-3, 1.0))
        f, g, dg = ob.share_jet(info, j, alpha, beta, np.empty((4, 4, 4)))
        a = mp.matrix(sym4_to_array(info).tolist())
        jm = mp.matrix(sym4_to_array(j).tolist())
        mi = (a + mp.mpf(beta) * jm) ** -1
        wm = mp.diag([alpha, alpha, 1 - alpha, 1 - alpha])
        x1 = mi * jm * mi
        fe = sum((wm * mi)[i, i] for i in range(4))
        ge = sum((wm * x1)[i, i] for i in range(4))
        dge = -2 * sum((wm * x1 * jm * mi)[i, i] for i in range(4))
        err.append([abs(f / fe - 1), abs(g / ge - 1), abs(dg / dge - 1)])
    err = np.array(err, dtype=float)
    # the conditioning of M_p⁻¹ + β J (the rational forms of object_terms do no better)
    assert err[:, 0].max() < 1e-10 and err[:, 2].max() < 1e-9 and err[:, 1].max() < 1e-7
    assert np.median(err[:, 1]) < 1e-11


@numba.njit(error_model="numpy")
def _fast_and_exact(infos, fish, alpha, w, lo, m, objective, start):
    """fast_allocate from ``start`` and the rational forms' allocate (the cvxpy-checked
    one): (value, shares) of each."""
    c = np.zeros((m, 4))
    lam = np.zeros((m, 4))
    for i in range(m):
        ob.object_terms(ob.row_sym4(infos, i), ob.row_sym4(fish, i), alpha, c, lam, i)
    b1 = np.zeros(m)
    v1 = ob.allocate(objective, c, lam, w, lo, m, b1, np.zeros(m))
    b2 = start.copy()
    v2 = ob.fast_allocate(objective, infos, fish, alpha, w, lo, m, b2, np.zeros((3, m)),
                          np.zeros((m, 4)), np.zeros((4, 4, 4)))
    return v1, b1, v2, b2


@pytest.mark.parametrize("objective", [0, 1])
def test_fast_allocation_is_the_exact_allocation(objective):
    """fast_allocate (Newton on the KKT conditions, 4 × 4 algebra) gives the allocation of
    allocate_sum / allocate_max (tested against cvxpy in test_objects_design): cold (NaN
    start: uniform above the bounds) and warm (from the exact shares perturbed by up to 2 %),
    with and without an active QoS bound, M = 2..6; where it declines (NaN) the joint design
    uses those solvers, so it must decline in few cases."""
    from uavisac.bounds.plane import plane_fisher_information

    rng = np.random.default_rng(90 + objective)
    n = 0
    declined = 0
    for trial in range(300):
        m = 2 + trial % 5
        ex, ey, xh, yh, infos, w, alpha, served, _ = random_state(rng, m, K)
        dx, dy = rng.uniform(-5, 5, 2)
        fish = np.empty((m, 10))
        for i in range(m):
            x, y = ex[i] - dx, ey[i] - dy
            j = plane_fisher_information(x, y, (x - xh[i]) / K.slot_s, (y - yh[i]) / K.slot_s,
                                         K.altitude_m, 0.0, K)
            fish[i] = [j.m00, j.m01, j.m02, j.m03, j.m11, j.m12, j.m13, j.m22, j.m23, j.m33]
        lo = np.zeros(m)
        if trial % 3 == 0:
            lo[served] = rng.uniform(0.05, 0.6)
        for start in ("cold", "warm"):
            if start == "cold":
                s0 = np.full(m, np.nan)
            else:
                _, b_exact, _, _ = _fast_and_exact(infos, fish, alpha, w, lo, m, objective,
                                                   np.full(m, np.nan))
                s0 = np.maximum(lo, b_exact * (1 + rng.uniform(-0.02, 0.02, m)))
                s0 /= s0.sum()
            v1, b1, v2, b2 = _fast_and_exact(infos, fish, alpha, w, lo, m, objective, s0)
            if not v2 == v2:
                declined += 1
                continue
            n += 1
            assert v2 == pytest.approx(v1, rel=1e-10), (trial, start, v1, v2)
            assert np.abs(b2 - b1).max() < 1e-7, (trial, start, b1, b2)
            assert abs(b2.sum() - 1.0) < 1e-12 and np.all(b2 >= lo)
    assert n >= 570 and declined <= 30


@pytest.mark.parametrize("objective", [0, 1], ids=["sum", "max"])
def test_joint_hessian_is_F_s_hessian(objective):
    """The joint jet's Hessian is F's where F is smooth (the fixed-share Hessian plus the
    shares' response through the KKT conditions and the QoS bound; ``sum``: joint_jet,
    ``max``: joint_jet_max on a fresh ``d``, no remembered piece): against central
    differences of the envelope gradient (itself checked against differences of F above),
    with the served object's QoS bound active (near the QoS circle) and inactive; stencils
    across a change of the active set skipped."""
    rng = np.random.default_rng(77)
    n = n_qos = 0
    jetf = ob.joint_jet if objective == 0 else ob.joint_jet_max
    for trial in range(60):
        m = 2 + trial % 3
        st, x, y = _state_and_point(rng, m, objective, trial % 2 == 0)
        s = st[7]
        ex = st[0]
        h = K.altitude_m
        m_ = ex.size

        def jet(px, py, st=st, h=h, s=s, m_=m_):
            f0, sl = _joint_F(st, px, py, h, h, K)
            if not f0 < np.inf:
                return None, None
            d = ob.design_data(h, h, st[4], st[6], s, objective, m_, sl, np.ones(m_) / m_,
                               K, np.empty((m_, ob.NB)), np.empty((m_, ob.NB)))
            return jetf(px, py, d), sl

        j, sl = jet(x, y)
        if j is None:
            continue
        lo_active = sl.lo[s] > 0 and sl.beta[s] <= sl.lo[s] * (1 + 1e-12)
        eps = 1e-3
        gs = []
        for dx, dy in ((-eps, 0), (eps, 0), (0, -eps), (0, eps)):
            jj, sl2 = jet(x + dx, y + dy)
            if jj is None:
                break
            same = (sl2.lo[s] > 0 and sl2.beta[s] <= sl2.lo[s] * (1 + 1e-12)) == lo_active
            same = same and np.array_equal(sl2.beta > 0, sl.beta > 0)
            if not same:
                break
            gs.append((jj.grad_x, jj.grad_y))
        if len(gs) < 4:
            continue
        hxx = (gs[1][0] - gs[0][0]) / (2 * eps)
        hxy = 0.5 * ((gs[1][1] - gs[0][1]) + (gs[3][0] - gs[2][0])) / (2 * eps)
        hyy = (gs[3][1] - gs[2][1]) / (2 * eps)
        scale = max(abs(hxx), abs(hyy))
        tol = 2e-3 * scale
        assert abs(j.hess_xx - hxx) <= tol and abs(j.hess_xy - hxy) <= tol and (
            abs(j.hess_yy - hyy) <= tol), (trial, lo_active, (j.hess_xx, j.hess_xy, j.hess_yy),
                                           (hxx, hxy, hyy))
        n += 1
        n_qos += lo_active
    assert n >= 40 and n_qos >= 10


def test_two_piece_minimax_against_cvxpy():
    """two_piece_minimax (the kink step of joint_jet_max) against cvxpy on min max(m₀, m₁)
    of two random positive-definite quadratic models: where it returns a point (the minimum
    on the models' crossing) its value is cvxpy's to 1e-7 and it is cvxpy's minimiser to
    1e-3 (the conditioning); where it declines, one model's own minimum lies in its own
    region (checked directly)."""
    cp = pytest.importorskip("cvxpy")
    rng = np.random.default_rng(5)
    kinks = declined = 0
    for _ in range(120):
        a = np.full(ob.WARM_LEN, np.nan)
        mats = {}
        for o in (3, 12):
            lmat = rng.normal(size=(2, 2))
            hm = lmat @ lmat.T + 0.1 * np.eye(2)
            mats[o] = hm
            a[o: o + 9] = (o, *rng.uniform(-5, 5, 2), rng.uniform(0, 3),
                           *rng.normal(size=2) * 3, hm[0, 0], hm[0, 1], hm[1, 1])

        def model(z, o, a=a, mats=mats):
            dz = z - a[o + 1: o + 3]
            return a[o + 3] + a[o + 4: o + 6] @ dz + 0.5 * dz @ mats[o] @ dz

        zx, zy, *_ = ob.two_piece_minimax(a)
        if math.isnan(zx):
            declined += 1
            own = []
            for o, p in ((3, 12), (12, 3)):
                z = a[o + 1: o + 3] - np.linalg.solve(mats[o], a[o + 4: o + 6])
                own.append(model(z, o) >= model(z, p))
            assert any(own)
            continue
        kinks += 1
        zv = cp.Variable(2)
        terms = [a[o + 3] + a[o + 4: o + 6] @ (zv - a[o + 1: o + 3])
                 + 0.5 * cp.quad_form(zv - a[o + 1: o + 3], mats[o]) for o in (3, 12)]
        prob = cp.Problem(cp.Minimize(cp.maximum(*terms)))
        prob.solve()
        z = np.array([zx, zy])
        ours = max(model(z, 3), model(z, 12))
        assert ours == pytest.approx(prob.value, rel=1e-7, abs=1e-9)
        assert ours <= prob.value + 1e-9
        assert np.hypot(*(z - zv.value)) < 1e-3
    assert kinks >= 80 and declined >= 10
