"""Micro-benchmark of the plane geometry's filter kernels beside the line geometry's, in one
run (compiled, ns per call, medians over repeats, ratios).

Measured, each over the same N random slots (predictions near the reference set-up, 1σ-off
truths, measurements with noise; inputs read from arrays, outputs summed, so nothing is
hoisted or folded):

1. line ``iekf_update`` (2 linearisations, ``estimation.ekf.UPDATE_ITERATIONS``);
2. plane ``plane_iekf_update_info`` (2 linearisations and the plane loop's
   ``PLANE_UPDATE_ITERATIONS``, M_p⁻¹ given: the closed loop's call);
3. plane ``plane_iekf_update_tol`` (at most ``PLANE_UPDATE_ITERATIONS``, stopping at steps
   below 1e-2 σ);
4. plane ``plane_iekf_update`` (2 linearisations, M_p⁻¹ computed inside);
5. plane ``plane_ekf_predict``; line ``ekf_predict``.

Usage: ``.venv/bin/python benchmarks/bench_plane_update.py [--n 1000000] [--repeats 7]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numba
import numpy as np

from uavisac.estimation.ekf import ekf_predict, iekf_update
from uavisac.estimation.ekf_plane import (
    PLANE_UPDATE_ITERATIONS,
    PlaneEstimate,
    plane_ekf_predict,
    plane_iekf_update,
    plane_iekf_update_info,
    plane_iekf_update_tol,
)
from uavisac.model.plane import plane_measurement, plane_noise_variances
from uavisac.model.radar import measurement, noise_variances
from uavisac.params import SystemParams
from uavisac.sym4 import Sym4, sym4_from_array, sym4_inverse

ITER = 2


def make_inputs(n, seed, k):
    """Rows: line [xp, vp, p11, p12, p22, y1, y2, y3], plane [s̆ (4), M_p (10), M_p⁻¹ (10),
    y (4)]."""
    rng = np.random.default_rng(seed)
    line = np.empty((n, 8))
    plane = np.empty((n, 28))
    h = k.altitude_m
    for i in range(n):
        s = np.array([rng.uniform(10, 60), rng.uniform(-20, 20), rng.uniform(-3, 3),
                      rng.uniform(-3, 3)])
        sd = np.array([0.3, 0.3, 1.0, 1.0]) * rng.uniform(0.5, 2.0, 4)
        c = np.eye(4)
        c[0, 2] = c[2, 0] = 0.5
        c[1, 3] = c[3, 1] = 0.5
        P = c * np.outer(sd, sd)
        t = s + sd * rng.standard_normal(4)
        z = rng.standard_normal(4)
        y = (np.array(plane_measurement(*t, h, 0.0, k))
             + np.sqrt(plane_noise_variances(t[0], t[1], h, k)) * z)
        plane[i] = [*s, *sym4_from_array(P), *sym4_inverse(sym4_from_array(P)), *y]
        yl = np.array(measurement(t[0], t[2], k)) + np.sqrt(noise_variances(t[0], k)) * z[[0, 2, 3]]
        line[i] = [s[0], s[2], P[0, 0], P[0, 2], P[2, 2], *yl]
    return line, plane


@numba.njit(error_model="numpy")
def bench_line_update(inp, k):
    acc = 0.0
    for i in range(inp.shape[0]):
        r = inp[i]
        x, v, m11, m12, m22 = iekf_update(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], ITER, k)
        acc += x + v + m11 + m12 + m22
    return acc


@numba.njit(error_model="numpy")
def bench_line_predict(inp, k):
    acc = 0.0
    for i in range(inp.shape[0]):
        r = inp[i]
        dv = 0.1 * r[1]
        x, v, m11, m12, m22 = ekf_predict(r[0], r[1], r[2], r[3], r[4], dv * k.slot_s, dv, k)
        acc += x + v + m11 + m12 + m22
    return acc


@numba.njit(error_model="numpy")
def _pred(r):
    return PlaneEstimate(r[0], r[1], r[2], r[3], Sym4(r[4], r[5], r[6], r[7], r[8], r[9],
                                                      r[10], r[11], r[12], r[13]))


@numba.njit(error_model="numpy")
def _sum(e):
    c = e.cov
    return (e.x_m + e.y_m + e.vx_mps + e.vy_mps + c.m00 + c.m01 + c.m02 + c.m03 + c.m11 + c.m12
            + c.m13 + c.m22 + c.m23 + c.m33)


@numba.njit(error_model="numpy")
def bench_plane_update_info(inp, k, iterations, step_tol):
    """plane_iekf_update_info (step_tol < 0) or plane_iekf_update_tol, M_p⁻¹ given."""
    acc = 0.0
    h = k.altitude_m
    for i in range(inp.shape[0]):
        r = inp[i]
        info = Sym4(r[14], r[15], r[16], r[17], r[18], r[19], r[20], r[21], r[22], r[23])
        if step_tol < 0.0:
            e = plane_iekf_update_info(_pred(r), info, r[24], r[25], r[26], r[27], h, 0.0,
                                       iterations, k)
        else:
            e = plane_iekf_update_tol(_pred(r), info, r[24], r[25], r[26], r[27], h, 0.0,
                                      iterations, step_tol, k)
        acc += _sum(e)
    return acc


@numba.njit(error_model="numpy")
def bench_plane_update(inp, k):
    acc = 0.0
    h = k.altitude_m
    for i in range(inp.shape[0]):
        r = inp[i]
        acc += _sum(plane_iekf_update(_pred(r), r[24], r[25], r[26], r[27], h, 0.0, ITER, k))
    return acc


@numba.njit(error_model="numpy")
def bench_plane_predict(inp, k):
    acc = 0.0
    for i in range(inp.shape[0]):
        r = inp[i]
        dvx = 0.1 * r[2]
        dvy = 0.1 * r[3]
        acc += _sum(plane_ekf_predict(_pred(r), dvx * k.slot_s, dvx, dvy * k.slot_s, dvy, k))
    return acc


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    k = SystemParams().constants()
    line, plane = make_inputs(args.n, 0, k)
    n_loop = PLANE_UPDATE_ITERATIONS
    cases = [
        ("line iekf_update (2 lin.)", bench_line_update, line, ()),
        ("plane plane_iekf_update_info (2 lin.)", bench_plane_update_info, plane, (2, -1.0)),
        (f"plane plane_iekf_update_info ({n_loop} lin.)", bench_plane_update_info, plane,
         (n_loop, -1.0)),
        (f"plane plane_iekf_update_tol (<= {n_loop} lin., 1e-2 σ)", bench_plane_update_info,
         plane, (n_loop, 1e-2)),
        ("plane plane_iekf_update (2 lin.)", bench_plane_update, plane, ()),
        ("line ekf_predict", bench_line_predict, line, ()),
        ("plane plane_ekf_predict", bench_plane_predict, plane, ()),
    ]
    for _, fn, inp, extra in cases:  # compile and warm up
        fn(inp[:10], k, *extra)
    times = {name: [] for name, _, _, _ in cases}
    for _ in range(args.repeats):  # interleaved, so that drifts of a shared VM hit all alike
        for name, fn, inp, extra in cases:
            t = time.perf_counter()
            fn(inp, k, *extra)
            times[name].append((time.perf_counter() - t) / inp.shape[0] * 1e9)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, "
          f"numba {numba.__version__}, one thread, N = {args.n}, {args.repeats} repeats")
    base = statistics.median(times[cases[0][0]])
    for name, _, _, _ in cases:
        med = statistics.median(times[name])
        print(f"{name:48s} median {med:7.1f} ns  (min {min(times[name]):7.1f})  "
              f"x{med / base:5.2f} of the line update")


if __name__ == "__main__":
    main()
