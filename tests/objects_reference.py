"""Random slot states of several objects and a brute-force joint design (issue 18), shared by
tests/test_objects_design.py and benchmarks/objects_design_gaps.py.

The brute force (:func:`brute_force`): F(D) (the exact allocation at the UAV displacement D,
``design.objects.objects_value``) on a Cartesian grid of spacing ``step_m`` over the speed
disc plus 720 points of its circle, projected onto the feasible set (the QoS disc of the
served object), then a compass search (step halving to 1e-4 m) from the three best grid
points. Only the fixed-altitude case (``max_climb_mps`` = 0)."""

from __future__ import annotations

import math

import numba
import numpy as np

from uavisac.design import objects as ob
from uavisac.design.p1_plane import feasible_altitudes, plane_qos_radius, project_feasible
from uavisac.model.motion import process_noise_cov, transition_matrix


def random_prior(rng, k):
    """A closed-loop-like prior information (Sym4 order, 10 floats)."""
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    m = q @ np.diag(10.0 ** rng.uniform(-3, 0, 4)) @ q.T
    g = np.kron(transition_matrix(k.slot_s), np.eye(2))
    qs = np.kron(process_noise_cov(k.slot_s, k.process_noise), np.eye(2))
    a = np.linalg.inv(g @ m @ g.T + qs)
    a = 0.5 * (a + a.T)
    return np.array([a[0, 0], a[0, 1], a[0, 2], a[0, 3], a[1, 1], a[1, 2], a[1, 3], a[2, 2],
                     a[2, 3], a[3, 3]])


def random_state(rng, m, k, radius_m=100.0):
    """One slot: (eta_x, eta_y, xhat, yhat, infos, weights, alpha, served, objective)."""
    dt = k.slot_s
    a = rng.uniform(0, 2 * np.pi, m)
    s = radius_m * np.sqrt(rng.uniform(size=m))
    xh, yh = s * np.cos(a), s * np.sin(a)
    v = rng.uniform(-15, 15, (2, m))
    b = rng.uniform(0, 2 * np.pi)
    va = k.max_speed_mps * math.sqrt(rng.uniform())
    ex = xh + (v[0] + va * math.cos(b)) * dt
    ey = yh + (v[1] + va * math.sin(b)) * dt
    infos = np.array([random_prior(rng, k) for _ in range(m)])
    return (ex, ey, xh, yh, infos, rng.uniform(0.2, 2.0, m), float(rng.uniform()),
            int(rng.integers(m)), int(rng.integers(2)))


@numba.njit(error_model="numpy")
def solve(ex, ey, xh, yh, infos, w, alpha, served, objective, k):
    """The joint design (``design.objects.solve_objects``), compiled: (dx, dy, value, ok,
    evaluations)."""
    m = ex.size
    sl = ob.ObjectsSlot(ex, ey, xh, yh, w, np.zeros((m, 4)), np.zeros((m, 4)), np.zeros(m),
                        np.zeros(m), np.zeros(m))
    d = ob.solve_objects(k.altitude_m, infos, alpha, served, objective, m, sl, np.nan, np.nan,
                         k, False)
    return d.dx_m, d.dy_m, d.value, d.qos_ok, d.evaluations


@numba.njit(error_model="numpy")
def brute_force(ex, ey, xh, yh, infos, w, alpha, served, objective, k, step_m, fixed=False):
    """The brute force of the module docstring: (dx, dy, value); NaN when infeasible. With
    ``fixed`` it minimises F_β instead (the shares fixed, every β_k = 1 under ``k``:
    ``objects_value``'s ``fixed``; the ``uniform`` policy's objective)."""
    m = ex.size
    sl = ob.ObjectsSlot(ex, ey, xh, yh, w, np.zeros((m, 4)), np.zeros((m, 4)), np.zeros(m),
                        np.zeros(m), np.zeros(m))
    h = k.altitude_m
    r = k.max_speed_mps * k.slot_s
    es_x = ex[served]
    es_y = ey[served]
    _, _, ok = feasible_altitudes(es_x, es_y, h, k)
    if not ok:
        return np.nan, np.nan, np.nan
    rq = plane_qos_radius(h, k)
    n = int(np.ceil(r / step_m))
    bx = np.full(3, np.nan)
    by = np.full(3, np.nan)
    bf = np.full(3, np.inf)
    for q in range(-(2 * n + 1) * (2 * n + 1) - 720, 0):
        if q < -720:
            i = (q + 720 + (2 * n + 1) * (2 * n + 1)) // (2 * n + 1) - n
            j = (q + 720 + (2 * n + 1) * (2 * n + 1)) % (2 * n + 1) - n
            dx = i * step_m
            dy = j * step_m
            if dx * dx + dy * dy > r * r:
                continue
        else:
            a = 2.0 * np.pi * (q + 720) / 720.0
            dx = r * np.cos(a)
            dy = r * np.sin(a)
        px, py = project_feasible(es_x - dx, es_y - dy, es_x, es_y, r, rq)
        f = ob.objects_value(es_x - px, es_y - py, h, h, infos, alpha, served, objective, m,
                             sl, k, fixed)
        if f < bf[2]:
            # keep three well-separated best points
            far = True
            for t in range(3):
                if (px - bx[t]) ** 2 + (py - by[t]) ** 2 < (4 * step_m) ** 2:
                    far = False
                    if f < bf[t]:
                        bx[t], by[t], bf[t] = px, py, f
                    break
            if far:
                bx[2], by[2], bf[2] = px, py, f
            for t in (1, 0):
                if bf[t + 1] < bf[t]:
                    bx[t], bx[t + 1] = bx[t + 1], bx[t]
                    by[t], by[t + 1] = by[t + 1], by[t]
                    bf[t], bf[t + 1] = bf[t + 1], bf[t]
    best = np.inf
    rx = 0.0
    ry = 0.0
    for t in range(3):
        if not bf[t] < np.inf:
            continue
        x = bx[t]
        y = by[t]
        f = bf[t]
        s = step_m
        while s > 1e-4:
            moved = False
            for d in range(4):
                ddx = s if d == 0 else (-s if d == 1 else 0.0)
                ddy = s if d == 2 else (-s if d == 3 else 0.0)
                px, py = project_feasible(x + ddx, y + ddy, es_x, es_y, r, rq)
                v = ob.objects_value(es_x - px, es_y - py, h, h, infos, alpha, served,
                                     objective, m, sl, k, fixed)
                if v < f:
                    x, y, f = px, py, v
                    moved = True
            if not moved:
                s *= 0.5
        if f < best:
            best, rx, ry = f, x, y
    return es_x - rx, es_y - ry, best
