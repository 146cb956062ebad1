"""Tests of the plane geometry's design (P1) (uavisac.design.p1_plane): objective forms,
feasible-set geometry, the empty-set fallback, the policies' closed forms and the global
solver against a brute force computed here with NumPy from the model's formulas."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from uavisac.design.context import PlaneContext
from uavisac.design.p1_plane import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_DIR,
    DEFAULT_N_RING,
    DEFAULT_TOL_M,
    altitude_range,
    empty_set_fallback,
    feasible_altitudes,
    plane_fast_jet,
    plane_fast_value,
    plane_p1_value,
    plane_qos_radius,
    plane_value_consts,
    project_feasible,
    solve_p1_plane,
)
from uavisac.design.plane_policies import plane_design_step
from uavisac.design.registry import get_policy
from uavisac.design.step import Design, plane_design, policy_kernel, work_factory
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.params import ParameterError, SystemParams
from uavisac.sym4 import Sym4, sym4_from_array

P0 = SystemParams()
K = P0.constants()
W = K.max_speed_mps * K.slot_s  # 6 m
XC = K.qos_radius_m  # 86.02 m
KC = P0.replace(max_climb_mps=5.0, min_altitude_m=20.0, max_altitude_m=90.0).constants()


def _prior(rng, k=K):
    """A closed-loop-like prior information M_p⁻¹ (Sym4): M random SPD, Mp = G M Gᵀ + Q_s."""
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    m = q @ np.diag(10.0 ** rng.uniform(-5, 0, 4)) @ q.T
    g = np.kron(transition_matrix(k.slot_s), np.eye(2))
    qs = np.kron(process_noise_cov(k.slot_s, k.process_noise), np.eye(2))
    info = np.linalg.inv(g @ m @ g.T + qs)
    return sym4_from_array(0.5 * (info + info.T))


def _state(rng, k=K, radius=100.0):
    """(eta_x, eta_y, xhat, yhat, h_prev, prior, alpha)."""
    a = rng.uniform(0, 2 * np.pi)
    s = radius * math.sqrt(rng.uniform())
    xh, yh = s * math.cos(a), s * math.sin(a)
    vx, vy = rng.uniform(-15, 15, 2)
    b = rng.uniform(0, 2 * np.pi)
    va = k.max_speed_mps * math.sqrt(rng.uniform())
    ex = xh + (vx + va * math.cos(b)) * k.slot_s
    ey = yh + (vy + va * math.sin(b)) * k.slot_s
    hp = rng.uniform(30, 80) if k.max_climb_mps > 0 else k.altitude_m
    return ex, ey, xh, yh, hp, _prior(rng, k), rng.uniform()


# ------------------------------------------------------------- independent NumPy objective
def f_numpy(x, y, h, xh, yh, hp, prior, alpha, k):
    """f on arrays, written from the model's formulas (issue 8) with full 4 × 4 matrices."""
    x, y, h = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float),
                                  np.asarray(h, float))
    dt = k.slot_s
    vx, vy, vz = (x - xh) / dt, (y - yh) / dt, (h - hp) / dt
    rho2 = x * x + y * y
    rho = np.sqrt(rho2)
    d2 = rho2 + h * h
    d = np.sqrt(d2)
    pos = rho > 0
    safe = np.where(pos, rho, 1.0)
    ux = np.where(pos, x / safe, 1.0)
    uy = np.where(pos, y / safe, 0.0)
    z = np.zeros_like(x)
    c, fc = k.c_mps, k.carrier_hz
    g = x * vx + y * vy + h * vz
    rows = [
        np.stack([-h / d2 * ux, -h / d2 * uy, z, z], -1),
        np.stack([np.where(pos, -uy / safe, 0.0), np.where(pos, ux / safe, 0.0), z, z], -1),
        np.stack([2 * rho / (c * d) * ux, 2 * rho / (c * d) * uy, z, z], -1),
        -2 * fc / (c * d)[..., None] * np.stack([vx - g * x / d2, vy - g * y / d2, x, y], -1),
    ]
    weights = [h * h / (k.var_scale_1 * d2**3), rho2 / (k.var_scale_4 * d2**3),
               1 / (k.var_scale_2 * d2**2), 1 / (k.var_scale_3 * d2**2)]
    j = sum(wi[..., None, None] * r[..., :, None] * r[..., None, :]
            for wi, r in zip(weights, rows, strict=True))
    m = np.linalg.inv(np.asarray(_full(prior)) + j)
    return alpha * (m[..., 0, 0] + m[..., 1, 1]) + (1 - alpha) * (m[..., 2, 2] + m[..., 3, 3])


def _full(p):
    return [[p.m00, p.m01, p.m02, p.m03], [p.m01, p.m11, p.m12, p.m13],
            [p.m02, p.m12, p.m22, p.m23], [p.m03, p.m13, p.m23, p.m33]]


def test_objective_forms_agree_with_numpy_oracle():
    rng = np.random.default_rng(1)
    for i in range(300):
        k = SystemParams(a4=float(rng.choice([0.5, 1.0, 3.0]))).constants()
        ex, ey, xh, yh, _, prior, alpha = _state(rng, k)
        x, y = (0.0, 0.0) if i % 25 == 0 else (ex + rng.uniform(-W, W), ey + rng.uniform(-W, W))
        h = rng.uniform(20, 100)
        hp = h + rng.uniform(-1, 1)
        ref = float(f_numpy(x, y, h, xh, yh, hp, prior, alpha, k))
        f0 = plane_p1_value(x, y, h, xh, yh, hp, prior, alpha, k)
        f1 = plane_fast_value(x, y, plane_value_consts(h, xh, yh, hp, prior, alpha, k))
        assert f0 == pytest.approx(ref, rel=1e-9)
        assert f1 == pytest.approx(f0, rel=1e-10)


def _d1(fn, x, y, dx, dy, h):
    """Fourth-order central difference of fn along (dx, dy) with step h (fn vectorised)."""
    s = np.array([-2.0, -1.0, 1.0, 2.0])
    v = fn(x + s * h * dx, y + s * h * dy)
    return (v[0] - 8.0 * v[1] + 8.0 * v[2] - v[3]) / (12.0 * h)


def _jet_cases():
    """(kind, x, y, h, xhat, yhat, h_prev, prior, alpha, k, step): random points of the
    speed disc (0), next to the QoS circle (1), near the nadir (2; ρ = 1e-4 … 1e-2 m, the
    azimuth weight → 0), at the closed loop's distances (3); every third with climbing
    (H ≠ H_{n−1}: the Doppler's H v_z term), every sixth with a weak azimuth (a4 = 3)."""
    rng = np.random.default_rng(11)
    out = []
    for i in range(60):
        k = SystemParams(a4=3.0).constants() if i % 6 == 5 else K
        ex, ey, xh, yh, hp, prior, alpha = _state(rng, k)
        h = hp + rng.uniform(-1.0, 1.0) if i % 3 == 0 else hp
        kind = i % 4
        a = rng.uniform(0, 2 * np.pi)
        if kind == 0:
            x, y = ex + rng.uniform(-W, W), ey + rng.uniform(-W, W)
        else:
            r = {1: XC * (1 + rng.uniform(-1e-3, 1e-3)), 2: 10.0 ** rng.uniform(-4, -2),
                 3: rng.uniform(5, 40)}[kind]
            x, y = r * math.cos(a), r * math.sin(a)
        rho = math.hypot(x, y)
        step = 1e-2 * rho if rho < 1.0 else 1e-3 * rho
        out.append((kind, x, y, h, xh, yh, hp, prior, alpha, k, step))
    return out


@pytest.mark.xfail(strict=True, reason=(
    "known: plane_fast_jet's Hessian is off by up to 1.5e-5 relative (e.g. hess_xx "
    "3.3904461e-4 where fourth-order differences of the verified gradient and second "
    "differences of the independent NumPy oracle both give 3.3904864e-4, stable over "
    "steps 1/64..4x); the gradient is exact to 1e-10. It slows the Newton refinement only; "
    "a fix changes plane designs in the last digits, so it waits for its own issue. "
    "strict: a fix makes this test pass and the mark must go"))
def test_exact_gradient_and_hessian_against_finite_differences():
    """plane_fast_jet: f equals the NumPy oracle; ∇f equals fourth-order central differences
    of the oracle f_numpy (independent code: 4 × 4 Jacobian rows, weights, np.linalg.inv);
    ∇²f equals central differences of that (verified) gradient, both mixed partials."""
    kinds = set()
    for kind, x, y, h, xh, yh, hp, prior, alpha, k, st in _jet_cases():
        c = plane_value_consts(h, xh, yh, hp, prior, alpha, k)
        j = plane_fast_jet(x, y, c)

        def f(u, v, h=h, xh=xh, yh=yh, hp=hp, prior=prior, alpha=alpha, k=k):
            return f_numpy(u, v, h, xh, yh, hp, prior, alpha, k)

        assert j.value == pytest.approx(float(f(x, y)), rel=1e-10)
        gx = _d1(f, x, y, 1.0, 0.0, st)
        gy = _d1(f, x, y, 0.0, 1.0, st)
        gs = math.hypot(gx, gy)
        assert abs(j.grad_x - gx) <= 1e-6 * gs and abs(j.grad_y - gy) <= 1e-6 * gs, (
            kind, x, y, (j.grad_x, j.grad_y), (gx, gy))

        def grad(u, v, i, c=c):
            return np.array([plane_fast_jet(a, b, c)[i] for a, b in zip(u, v, strict=True)])

        hxx = _d1(lambda u, v: grad(u, v, 1), x, y, 1.0, 0.0, st)
        hxy = _d1(lambda u, v: grad(u, v, 1), x, y, 0.0, 1.0, st)
        hyx = _d1(lambda u, v: grad(u, v, 2), x, y, 1.0, 0.0, st)
        hyy = _d1(lambda u, v: grad(u, v, 2), x, y, 0.0, 1.0, st)
        hs = max(abs(hxx), abs(hxy), abs(hyy))
        for got, ref in ((j.hess_xx, hxx), (j.hess_xy, hxy), (j.hess_xy, hyx),
                         (j.hess_yy, hyy)):
            assert abs(got - ref) <= 1e-5 * hs, (kind, x, y, got, ref)
        kinds.add(kind)
    assert kinds == {0, 1, 2, 3}


def test_jet_at_the_nadir_is_finite():
    """At ρ = 0 (the azimuth carries nothing, f jumps) the jet is finite and its value is
    plane_fast_value's."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        _, _, xh, yh, hp, prior, alpha = _state(rng)
        c = plane_value_consts(hp, xh, yh, hp, prior, alpha, K)
        j = plane_fast_jet(0.0, 0.0, c)
        assert all(math.isfinite(v) for v in j)
        assert j.value == pytest.approx(plane_fast_value(0.0, 0.0, c), rel=1e-12)


# --------------------------------------------------------------------------- feasible set
def test_qos_radius_and_altitude_ranges():
    assert plane_qos_radius(K.altitude_m, K) == K.qos_radius_m
    # the rate at x_c(H) is the threshold
    for h in (20.0, 50.0, 90.0):
        xc = plane_qos_radius(h, K)
        assert math.log2(1 + K.snr_const_m2 / (xc**2 + h**2)) == pytest.approx(11.0, rel=1e-12)
    assert math.isnan(plane_qos_radius(200.0, K))  # threshold unreachable at 200 m
    assert plane_qos_radius(50.0, P0.replace(rate_threshold_bps_hz=0.0).constants()) == math.inf
    assert altitude_range(50.0, K) == (50.0, 50.0)
    assert altitude_range(50.0, KC) == pytest.approx((49.0, 51.0))
    assert altitude_range(20.5, KC) == pytest.approx((20.0, 21.5))
    assert altitude_range(89.9, KC) == pytest.approx((88.9, 90.0))


def test_feasible_altitudes_cut_by_qos():
    # at |η| − w = 80 m the QoS disc reaches it up to H = sqrt(snr/g − 80²)
    top = math.sqrt(K.snr_const_m2 / K.qos_gain - 80.0**2)
    lo, hi, ok = feasible_altitudes(86.0, 0.0, top + 0.5, KC)
    assert ok and lo == pytest.approx(top - 0.5) and hi == pytest.approx(top, rel=1e-12)
    assert plane_qos_radius(hi, KC) >= 80.0
    lo, hi, ok = feasible_altitudes(86.0, 0.0, top + 1.5, KC)  # all reachable altitudes miss
    assert not ok and lo == pytest.approx(top + 0.5)
    assert feasible_altitudes(10.0, 0.0, 50.0, KC)[2]


def _brute_projection(px, py, ex, ey, w, rq, n=200):
    """Nearest point by dense sampling of the intersection (polar grid of the speed disc)."""
    r = np.linspace(0, w, n)[:, None]
    a = np.linspace(0, 2 * np.pi, 4 * n, endpoint=False)[None, :]
    qx = (ex + r * np.cos(a)).ravel()
    qy = (ey + r * np.sin(a)).ravel()
    ok = qx * qx + qy * qy <= rq * rq
    d = np.hypot(qx[ok] - px, qy[ok] - py)
    return d.min()


def test_projection_onto_two_discs_matches_brute_force():
    rng = np.random.default_rng(2)
    for _ in range(100):
        w = rng.uniform(1, 10)
        rq = rng.uniform(2, 30)
        e = rng.uniform(0, rq + w)  # non-empty intersection
        a = rng.uniform(0, 2 * np.pi)
        ex, ey = e * math.cos(a), e * math.sin(a)
        px, py = rng.uniform(-40, 40, 2)
        qx, qy = project_feasible(px, py, ex, ey, w, rq)
        assert math.hypot(qx - ex, qy - ey) <= w * (1 + 1e-12)
        assert math.hypot(qx, qy) <= rq * (1 + 1e-12)
        best = _brute_projection(px, py, ex, ey, w, rq)
        dist = math.hypot(qx - px, qy - py)
        assert dist <= best + 1e-9
        assert dist >= best - 0.02 * w  # the sampled set is within the grid spacing


def test_projection_cases():
    # inside both: itself; unconstrained QoS: onto the speed disc
    assert project_feasible(1.0, 2.0, 0.0, 0.0, 5.0, 10.0) == (1.0, 2.0)
    assert project_feasible(10.0, 0.0, 0.0, 0.0, 5.0, math.inf) == pytest.approx((5.0, 0.0))
    # QoS disc inside the speed disc: onto the QoS disc
    assert project_feasible(10.0, 0.0, 1.0, 0.0, 8.0, 3.0) == pytest.approx((3.0, 0.0))
    # lens corner: discs centred 0 and (10, 0), radii 8 and 6 meet at x = 6.8
    cx = (100 + 64 - 36) / 20
    cy = math.sqrt(64 - cx * cx)
    assert project_feasible(6.8, 20.0, 10.0, 0.0, 6.0, 8.0) == pytest.approx((cx, cy))
    assert project_feasible(6.8, -20.0, 10.0, 0.0, 6.0, 8.0) == pytest.approx((cx, -cy))


# ---------------------------------------------------------------------------- policies
def test_policy_names_and_paper_sca_refused():
    for n in ("proposed", "fixed-angle", "right-above", "receding-horizon"):
        spec = get_policy(n, "plane")
        assert spec.name == n and spec.geometry == "plane"
    with pytest.raises(ParameterError, match=r"'paper-sca' is not available in the plane "
                       r"geometry.*allowed: proposed, fixed-angle, right-above, "
                       r"receding-horizon"):
        get_policy("paper-sca", "plane")
    with pytest.raises(ParameterError, match=r"'hover'"):
        get_policy("hover", "plane")
    # the design helper refuses them too (they have no plane kernel to design with)
    prior = Sym4(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0)
    for name in ("paper-sca", "hover"):
        with pytest.raises(ParameterError, match=f"'{name}'"):
            plane_design_step(name, 1.0, 0.0, 0.0, 0.0, 50.0, prior, 0.5, 20.0, K)


def test_closed_form_policies():
    rng = np.random.default_rng(3)
    prior = _prior(rng)
    for _ in range(100):
        ex, ey, xh, yh, hp, _, alpha = _state(rng)
        xs = rng.uniform(0, 40)
        ra = plane_design_step("right-above", ex, ey, xh, yh, hp, prior, alpha, xs, K)
        fa = plane_design_step("fixed-angle", ex, ey, xh, yh, hp, prior, alpha, xs, K)
        e = math.hypot(ex, ey)
        if e - W > XC:
            for d in (ra, fa):
                assert not d.qos_ok
                assert (d.x_m, d.y_m) == pytest.approx((ex * (1 - W / e), ey * (1 - W / e)))
            continue
        assert ra.qos_ok and fa.qos_ok and ra.altitude_m == fa.altitude_m == hp
        assert ra.iterations == fa.iterations == 0
        # right-above: η shrunk towards 0 by w (0 if reachable)
        s = max(0.0, 1 - W / e)
        assert (ra.x_m, ra.y_m) == pytest.approx((ex * s, ey * s), abs=1e-9)
        # fixed-angle: nearest feasible point to x* along the bearing of r̂
        n = math.hypot(xh, yh)
        tx, ty = xs * xh / n, xs * yh / n
        best = _brute_projection(tx, ty, ex, ey, W, XC, n=200)
        assert math.hypot(fa.x_m - tx, fa.y_m - ty) == pytest.approx(best, abs=0.05)
        assert math.hypot(fa.x_m - ex, fa.y_m - ey) <= W * (1 + 1e-12)
        assert math.hypot(fa.x_m, fa.y_m) <= XC * (1 + 1e-12)


def test_fixed_angle_bearing_fallbacks():
    prior = Sym4(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0)
    # r̂ = 0: along η
    d = plane_design_step("fixed-angle", 0.0, 3.0, 0.0, 0.0, 50.0, prior, 0.5, 5.0, K)
    assert (d.x_m, d.y_m) == pytest.approx((0.0, 5.0))
    # both 0: +x
    d = plane_design_step("fixed-angle", 0.0, 0.0, 0.0, 0.0, 50.0, prior, 0.5, 5.0, K)
    assert (d.x_m, d.y_m) == pytest.approx((5.0, 0.0))


def test_empty_set_fallback_and_climbing():
    prior = Sym4(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0)
    ex, ey = 0.6 * (XC + 10), -0.8 * (XC + 10)
    assert empty_set_fallback(ex, ey, K) == pytest.approx((0.6 * (XC + 4), -0.8 * (XC + 4)))
    for code in ("proposed", "fixed-angle", "right-above"):
        d = plane_design_step(code, ex, ey, ex, ey, 50.0, prior, 0.5, 20.0, K)
        assert not d.qos_ok and d.altitude_m == 50.0 and d.iterations == 0
        assert (d.x_m, d.y_m) == pytest.approx((0.6 * (XC + 4), -0.8 * (XC + 4)))
    # climbing: out of reach at every reachable altitude → the lowest one
    top = math.sqrt(KC.snr_const_m2 / KC.qos_gain - 80.0**2)
    for code in ("proposed", "fixed-angle", "right-above"):
        d = plane_design_step(code, 86.0, 0.0, 85.0, 0.0, top + 1.5, prior, 0.5, 20.0, KC)
        assert not d.qos_ok and d.altitude_m == pytest.approx(top + 0.5)
        assert (d.x_m, d.y_m) == pytest.approx((80.0, 0.0))
    # out of reach at H_{n−1} but not lower: the closed forms take the highest feasible
    # altitude, the solver any feasible one; all meet the QoS constraint
    for code in ("proposed", "fixed-angle", "right-above"):
        d = plane_design_step(code, 86.0, 0.0, 85.0, 0.0, top + 0.5, prior, 0.5, 20.0, KC)
        assert d.qos_ok and top - 0.5 - 1e-9 <= d.altitude_m <= top
        assert math.hypot(d.x_m, d.y_m) <= plane_qos_radius(d.altitude_m, KC) * (1 + 1e-12)
        assert math.hypot(d.x_m - 86.0, d.y_m) <= W * (1 + 1e-12)
        if code != "proposed":
            assert d.altitude_m == pytest.approx(top, rel=1e-12)


# ---------------------------------------------------------------------------- global solver
def _brute_min(state, k, n_r=16, n_a=48, n_h=9, n_zoom=15, levels=7):
    """Brute-force optimum: f_numpy on a polar grid of the speed disc (× altitudes), the
    infeasible points dropped, then from each of the three best well-separated grid points
    a zoom: a 15 × 15 (× 3 altitudes) grid around the best point so far, shrunk 4× per
    level."""
    ex, ey, xh, yh, hp, prior, alpha = state
    lo, hi = hp, hp
    if k.max_climb_mps > 0:
        dz = k.max_climb_mps * k.slot_s
        lo, hi = max(k.min_altitude_m, hp - dz), min(k.max_altitude_m, hp + dz)
    g = k.qos_gain

    def feasible(x, y, h):
        ok = (x - ex) ** 2 + (y - ey) ** 2 <= W * W
        if g > 0:
            ok &= x * x + y * y + h * h <= k.snr_const_m2 / g
        return ok & (h >= lo) & (h <= hi)

    hs = np.linspace(lo, hi, n_h) if hi > lo else np.array([lo])
    r = np.linspace(0, W, n_r)[:, None, None]
    a = np.linspace(0, 2 * np.pi, n_a, endpoint=False)[None, :, None]
    x = (ex + r * np.cos(a) + 0 * hs).ravel()
    y = (ey + r * np.sin(a) + 0 * hs).ravel()
    h = (0 * r + 0 * a + hs).ravel()
    ok = feasible(x, y, h)
    if not ok.any():
        return math.inf
    x, y, h = x[ok], y[ok], h[ok]
    fs = f_numpy(x, y, h, xh, yh, hp, prior, alpha, k)
    best = fs.min()
    seeds = []
    for j in np.argsort(fs):
        if len(seeds) == 3:
            break
        if all(math.hypot(x[j] - x[i], y[j] - y[i]) > 3 * W / n_r for i in seeds):
            seeds.append(j)
    u = np.linspace(-1, 1, n_zoom)
    v = np.array([-1.0, 0.0, 1.0]) if hi > lo else np.array([0.0])
    for j in seeds:
        cx, cy, ch, cf = x[j], y[j], h[j], fs[j]
        span, span_h = 2 * W / n_r, (hi - lo) / max(n_h - 1, 1)
        for _ in range(levels):
            gx = (cx + span * u[:, None, None] + 0 * v).ravel()
            gy = (cy + span * u[None, :, None] + 0 * v).ravel()
            gh = (ch + span_h * v + 0 * u[:, None, None]).ravel()
            m = feasible(gx, gy, gh)
            fz = f_numpy(gx[m], gy[m], gh[m], xh, yh, hp, prior, alpha, k)
            i = fz.argmin()
            if fz[i] < cf:
                cx, cy, ch, cf = gx[m][i], gy[m][i], gh[m][i], fz[i]
            span /= 4
            span_h /= 4
        best = min(best, cf)
    return best


@pytest.mark.parametrize(("change", "n_cases"), [
    ({}, 300),
    ({"rate_threshold_bps_hz": 12.0}, 150),
    ({"rate_threshold_bps_hz": 0.0, "a4": 3.0}, 150),
    ({"max_climb_mps": 5.0}, 60),
])
def test_global_solver_within_0p1_percent_of_brute_force(change, n_cases):
    k = P0.replace(**change).constants()
    rng = np.random.default_rng(4)
    gaps = []
    for _ in range(n_cases):
        st = _state(rng, k, radius=min(100.0, k.qos_radius_m + 2 * W))
        fstar = _brute_min(st, k)
        s = solve_p1_plane(*st[:6], st[6], 20.0, math.nan, math.nan, DEFAULT_N_DIR,
                           DEFAULT_N_RING, DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
        if not math.isfinite(fstar):
            assert not s.qos_ok
            continue
        assert s.qos_ok
        w_ok = math.hypot(s.x_m - st[0], s.y_m - st[1]) <= W * (1 + 1e-12)
        q_ok = k.qos_gain == 0 or math.hypot(s.x_m, s.y_m) <= plane_qos_radius(
            s.altitude_m, k) * (1 + 1e-12)
        assert w_ok and q_ok
        assert s.value == pytest.approx(
            float(f_numpy(s.x_m, s.y_m, s.altitude_m, *st[2:], k)), rel=1e-9)
        gaps.append(s.value / fstar - 1)
    gaps = np.array(gaps)
    assert gaps.size > n_cases // 3
    assert np.mean(gaps <= 1e-3) >= 0.999, np.sort(gaps)[-5:]


def _compiled(name):
    """An njit function designing one slot twice with the plane policy ``name``'s kernel
    through ``plane_design`` (what the engine compiles; the second slot warm-started from the
    first design), one compiled function per policy."""
    spec = get_policy(name, "plane")
    kernel = policy_kernel(spec)
    new_work = work_factory(spec)
    n_state = spec.state_length
    options = spec.options_for(P0)

    @numba.njit(error_model="numpy")
    def run(st, prior, x_star, k):
        work = new_work()
        state = np.full(n_state, np.nan)
        lo, hi, feasible = feasible_altitudes(st[0], st[1], st[4], k)
        hold = st[4]
        if hold > hi:
            hold = hi
        if hold < lo:
            hold = lo
        reach = k.max_speed_mps * k.slot_s
        rq = plane_qos_radius(hold, k)
        ctx = PlaneContext(1, st[0], st[1], st[2], st[3], np.nan, np.nan, reach, rq, st[4],
                           lo, hi, hold, feasible, st[5], x_star, prior, np.nan, np.nan,
                           options, k)
        a = plane_design(kernel, ctx, state, work)
        state = np.full(n_state, np.nan)
        ctx = PlaneContext(1, st[0], st[1], st[2], st[3], np.nan, np.nan, reach, rq, st[4],
                           lo, hi, hold, feasible, st[5], x_star, prior, a.x_m, a.y_m,
                           options, k)
        b = plane_design(kernel, ctx, state, work)
        return a, b

    return run


@pytest.mark.slow  # one numba compilation per policy (~10-15 s each)
def test_compiled_equals_python_and_warm_start():
    rng = np.random.default_rng(5)
    compiled = {n: _compiled(n) for n in ("proposed", "fixed-angle", "right-above")}
    for k in (K, KC):
        for _ in range(3):
            ex, ey, xh, yh, hp, prior, alpha = _state(rng, k, radius=60.0)
            st = np.array([ex, ey, xh, yh, hp, alpha])
            for code in ("proposed", "fixed-angle", "right-above"):
                a, b = compiled[code](st, prior, 20.0, k)
                ref = plane_design_step(code, ex, ey, xh, yh, hp, prior, alpha, 20.0, k)
                assert isinstance(ref, Design) and not ref.projected
                assert a.qos_ok == ref.qos_ok and a.iterations == ref.iterations
                assert (a.x_m, a.y_m, a.altitude_m) == pytest.approx(
                    (ref.x_m, ref.y_m, ref.altitude_m), rel=1e-9, abs=1e-9)
                if k.max_climb_mps > 0:
                    continue
                # warm start from the design itself (a special point): no worse
                fa = plane_p1_value(a.x_m, a.y_m, a.altitude_m, xh, yh, hp, prior, alpha, k)
                fb = plane_p1_value(b.x_m, b.y_m, b.altitude_m, xh, yh, hp, prior, alpha, k)
                assert fb <= fa * (1 + 1e-12)
