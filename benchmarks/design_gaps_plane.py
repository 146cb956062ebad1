"""Optimality gaps and cost of the plane geometry's (P1) solver (issue 8) on random prior states.

The plane counterpart of ``benchmarks/design_gaps.py``. For each case a random filter state
is drawn: r̂_{n−1} uniform in the disc of radius ``--radius`` (default 100 m, beyond the QoS
radius so that the QoS disc is active or out of reach in part of the cases), v̂_{n−1} ~
U(±15 m/s)² and v_{A,n−1} uniform in the disc of radius v_max, M = R diag(λ) Rᵀ with λ_i
log-uniform in [1e-5, 1] and a random rotation R of R⁴, Mp = G M Gᵀ + Q_s (per axis),
α ~ U[0, 1], and with climbing H_{n−1} ~ U(30, 80) m. The reference optimum is a brute force
(:func:`brute_force`): f (the reference form :func:`~uavisac.design.p1_plane.plane_p1_value`)
on a Cartesian grid of the speed disc (and, with climbing, a grid of altitudes), the
infeasible points dropped by direct tests of the two constraints, then a compass search from
the three best well-separated grid points. For the solver the table gives the fraction of
cases within 0.1 % / 1 % / 10 % of the optimum, the worst relative gap, the median iteration
count (vectorised evaluation batches of the refinement) and the CPU time per call (numba
loop over all cases, median of repeats of the process time, which other load on a shared
machine inflates less than the wall clock; empty sets included, they cost almost nothing).
For the default parameters the CPU time of the plane ``proposed`` design (its policy kernel
through ``design.step.plane_design``, as the closed loop compiles it, scratch memory made
once) on the feasible cases is printed beside the line geometry's ``proposed`` design on
its own random cases (``benchmarks/design_gaps.py``), measured in the same run.

Usage: ``.venv/bin/python benchmarks/design_gaps_plane.py [--cases 4000] [--seed 1]``.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from uavisac.design.context import PlaneContext
from uavisac.design.p1_plane import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_DIR,
    DEFAULT_N_RING,
    DEFAULT_TOL_M,
    feasible_altitudes,
    plane_p1_value,
    plane_qos_radius,
    solve_p1_plane,
)
from uavisac.design.registry import get_policy
from uavisac.design.step import plane_design, policy_kernel, work_factory
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.params import SystemParams
from uavisac.sym4 import Sym4

try:  # shared with the line geometry's benchmark when run as a script from the repo
    from design_gaps import _median_ns, random_cases
    from design_gaps import _run_policy as _run_line_policy
except ImportError:  # pragma: no cover - imported as benchmarks.design_gaps_plane
    from benchmarks.design_gaps import _median_ns, random_cases
    from benchmarks.design_gaps import _run_policy as _run_line_policy


def _cpu_ns(fn, args, n, repeats):
    """Median CPU time per call, ns (process time: robust to other load on a shared VM)."""
    return _median_ns(fn, args, n, repeats, clock=time.process_time)


def random_plane_cases(n: int, seed: int, k, radius_m: float = 100.0) -> dict[str, np.ndarray]:
    """Random prior states of the plane (see module docstring) for the constants ``k``."""
    rng = np.random.default_rng(seed)
    dt = k.slot_s

    def disc(r, size):
        a = rng.uniform(0.0, 2.0 * np.pi, size)
        s = r * np.sqrt(rng.uniform(0.0, 1.0, size))
        return s * np.cos(a), s * np.sin(a)

    xh, yh = disc(radius_m, n)
    vx, vy = rng.uniform(-15.0, 15.0, (2, n))
    ax, ay = disc(k.max_speed_mps, n)
    lam = 10.0 ** rng.uniform(-5.0, 0.0, (n, 4))
    q, r = np.linalg.qr(rng.standard_normal((n, 4, 4)))
    q = q * np.sign(np.diagonal(r, axis1=-2, axis2=-1))[:, None, :]
    m = q @ (lam[:, :, None] * np.swapaxes(q, -1, -2))
    g = np.kron(transition_matrix(dt), np.eye(2))
    qs = np.kron(process_noise_cov(dt, k.process_noise), np.eye(2))
    info = np.linalg.inv(g @ m @ g.T + qs)
    info = 0.5 * (info + np.swapaxes(info, -1, -2))
    iu = np.triu_indices(4)
    return {
        "eta_x": xh + (vx + ax) * dt,
        "eta_y": yh + (vy + ay) * dt,
        "xhat": xh,
        "yhat": yh,
        "h_prev": (rng.uniform(30.0, 80.0, n) if k.max_climb_mps > 0
                   else np.full(n, k.altitude_m)),
        "info": info[:, iu[0], iu[1]].copy(),
        "alpha": rng.uniform(0.0, 1.0, n),
    }


def case_args(c: dict[str, np.ndarray], i: int):
    """(eta_x, eta_y, xhat, yhat, h_prev, prior_info, alpha) of case i."""
    return (c["eta_x"][i], c["eta_y"][i], c["xhat"][i], c["yhat"][i], c["h_prev"][i],
            Sym4(*c["info"][i]), c["alpha"][i])


@numba.njit(error_model="numpy")
def _feasible(x, y, h, ex, ey, w, k):
    if (x - ex) ** 2 + (y - ey) ** 2 > w * w:
        return False
    if k.qos_gain > 0.0 and x * x + y * y + h * h > k.snr_const_m2 / k.qos_gain:
        return False
    return True


@numba.njit(error_model="numpy")
def _brute_case(ex, ey, xh, yh, hp, pinfo, alpha, n_side, n_alt, k):
    """Brute-force minimum of f for one case; +inf if no grid point is feasible."""
    w = k.max_speed_mps * k.slot_s
    hl = hp
    hu = hp
    if k.max_climb_mps > 0.0:
        hl = max(k.min_altitude_m, hp - k.max_climb_mps * k.slot_s)
        hu = min(k.max_altitude_m, hp + k.max_climb_mps * k.slot_s)
    na = n_alt if hu > hl else 1
    sp = 2.0 * w / (n_side - 1)
    xs = np.empty(n_side * n_side * na + na)
    ys = np.empty_like(xs)
    hs = np.empty_like(xs)
    fs = np.empty_like(xs)
    m = 0
    for a in range(na):
        h = hl if na == 1 else hl + (hu - hl) * a / (na - 1)
        for i in range(n_side):
            for j in range(n_side):
                x = ex - w + i * sp
                y = ey - w + j * sp
                if i == n_side - 1:
                    x = ex + w
                if j == n_side - 1:
                    y = ey + w
                if _feasible(x, y, h, ex, ey, w, k):
                    xs[m] = x
                    ys[m] = y
                    hs[m] = h
                    fs[m] = plane_p1_value(x, y, h, xh, yh, hp, pinfo, alpha, k)
                    m += 1
    # the speed disc's point nearest to ρ = 0 (in a lens too thin for the grid), each altitude
    en = np.sqrt(ex * ex + ey * ey)
    sh = max(0.0, 1.0 - w / en) if en > 0.0 else 0.0
    for a in range(na):
        h = hl if na == 1 else hl + (hu - hl) * a / (na - 1)
        if _feasible(ex * sh, ey * sh, h, ex, ey, w * (1.0 + 1e-12), k):
            xs[m] = ex * sh
            ys[m] = ey * sh
            hs[m] = h
            fs[m] = plane_p1_value(ex * sh, ey * sh, h, xh, yh, hp, pinfo, alpha, k)
            m += 1
    if m == 0:
        return np.inf
    order = np.argsort(fs[:m])
    best = fs[order[0]]
    hsp = (hu - hl) / max(na - 1, 1)
    seeds = 0
    sx = np.empty(3)
    sy = np.empty(3)
    for o in order:
        if seeds == 3:
            break
        far = True
        for s in range(seeds):
            if (xs[o] - sx[s]) ** 2 + (ys[o] - sy[s]) ** 2 < (3.0 * sp) ** 2:
                far = False
        if not far:
            continue
        sx[seeds] = xs[o]
        sy[seeds] = ys[o]
        seeds += 1
        # compass search in (x, y, h) from this point, steps halved down to 1e-9 w
        x = xs[o]
        y = ys[o]
        h = hs[o]
        f = fs[o]
        st = sp
        sh = hsp
        while st > 1e-9 * w:
            moved = False
            for d in range(10):
                dx = 0.0
                dy = 0.0
                dh = 0.0
                if d < 8:
                    ang = d * np.pi / 4.0
                    dx = st * np.cos(ang)
                    dy = st * np.sin(ang)
                elif na > 1:
                    dh = sh if d == 8 else -sh
                else:
                    continue
                tx = x + dx
                ty = y + dy
                th = h + dh
                if th < hl or th > hu or not _feasible(tx, ty, th, ex, ey, w, k):
                    continue
                ft = plane_p1_value(tx, ty, th, xh, yh, hp, pinfo, alpha, k)
                if ft < f:
                    x, y, h, f = tx, ty, th, ft
                    moved = True
            if not moved:
                st *= 0.5
                sh *= 0.5
        if f < best:
            best = f
    return best


def brute_force(cases: dict[str, np.ndarray], k, n_side: int = 121, n_alt: int = 21
                ) -> np.ndarray:
    """Reference optimum f* per case (+inf where the feasible set is empty)."""
    n = cases["xhat"].size
    return np.array([_brute_case(*case_args(cases, i), n_side, n_alt, k) for i in range(n)])


@numba.njit(error_model="numpy")
def _run(ex, ey, xh, yh, hp, info, alpha, n_dir, n_ring, k):
    n = ex.size
    out = np.empty((n, 4))
    for i in range(n):
        p = info[i]
        s = solve_p1_plane(ex[i], ey[i], xh[i], yh[i], hp[i],
                           Sym4(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9]),
                           alpha[i], 0.0, np.nan, np.nan, n_dir, n_ring, DEFAULT_TOL_M,
                           DEFAULT_MAX_ITER, k)
        out[i, 0] = s.value
        out[i, 1] = s.iterations
        out[i, 2] = s.qos_ok
        out[i, 3] = s.x_m
    return out


def _plane_policy_loop(name: str):
    """An njit loop designing every case with the plane policy ``name`` (its kernel through
    ``plane_design``, the context built as ``plane_loop.plane_plan_slot`` builds it; x* = 0,
    no previous design)."""
    spec = get_policy(name, "plane")
    kernel = policy_kernel(spec)
    new_work = work_factory(spec)
    n_state = spec.state_length
    options = spec.options_for(SystemParams())

    @numba.njit(error_model="numpy")
    def run(ex, ey, xh, yh, hp, info, alpha, k):
        acc = 0.0
        state = np.full(n_state, np.nan)
        work = new_work()
        for i in range(ex.size):
            p = info[i]
            lo, hi, feasible = feasible_altitudes(ex[i], ey[i], hp[i], k)
            hold = hp[i]
            if hold > hi:
                hold = hi
            if hold < lo:
                hold = lo
            ctx = PlaneContext(1, ex[i], ey[i], xh[i], yh[i], np.nan, np.nan,
                               k.max_speed_mps * k.slot_s, plane_qos_radius(hold, k), hp[i],
                               lo, hi, hold, feasible, alpha[i], 0.0,
                               Sym4(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9]),
                               np.nan, np.nan, options, k)
            acc += plane_design(kernel, ctx, state, work).x_m
        return acc

    return run


_run_policy = _plane_policy_loop("proposed")


def _arrays(c):
    return (c["eta_x"], c["eta_y"], c["xhat"], c["yhat"], c["h_prev"], c["info"], c["alpha"])


GRIDS = ((DEFAULT_N_DIR, DEFAULT_N_RING), (6, 2), (8, 1), (12, 1), (12, 2), (8, 3))


def evaluate(cases, fstar, k, repeats: int = 5):
    """Rows (name, within 0.1 %, 1 %, 10 %, worst gap, median iterations, ns per call)."""
    rows = []
    ok = np.isfinite(fstar)
    for n_dir, n_ring in GRIDS:
        args = (*_arrays(cases), n_dir, n_ring, k)
        out = _run(*args)
        mismatch = int(np.sum(out[:, 2] != ok))
        if mismatch:
            print(f"  {mismatch} cases where the solver's qos_ok differs from the brute force")
        gap = out[ok, 0] / fstar[ok] - 1.0
        ns = _cpu_ns(_run, args, cases["xhat"].size, repeats)
        rows.append((f"star {n_dir}x{n_ring}", np.mean(gap <= 1e-3), np.mean(gap <= 1e-2),
                     np.mean(gap <= 1e-1), gap.max(), float(np.median(out[ok, 1])), ns))
    return rows


SETTINGS = (("default (H=50 m)", {}),
            ("H=30 m", {"altitude_m": 30.0}),
            ("H=80 m", {"altitude_m": 80.0}),
            ("γ_C=12 bps/Hz", {"rate_threshold_bps_hz": 12.0}),
            ("no QoS (γ_C=0)", {"rate_threshold_bps_hz": 0.0}),
            ("a4=3 (weak azimuth)", {"a4": 3.0}),
            ("climbing 5 m/s", {"max_climb_mps": 5.0}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--radius", type=float, default=100.0)
    args = ap.parse_args()
    for title, change in SETTINGS:
        params = SystemParams().replace(**change)
        k = params.constants()
        cases = random_plane_cases(args.cases, args.seed, k, args.radius)
        t0 = time.perf_counter()
        fstar = brute_force(cases, k)
        tb = time.perf_counter() - t0
        en = np.hypot(cases["eta_x"], cases["eta_y"])
        w = k.max_speed_mps * k.slot_s
        binding = np.mean((en + w > k.qos_radius_m) & np.isfinite(fstar))
        out = np.mean(~np.isfinite(fstar))
        print(f"\n{title}: {args.cases} cases, x_c = {k.qos_radius_m:.2f} m (QoS disc cuts the "
              f"speed disc {binding:.1%}, out of reach {out:.1%}), brute force {tb:.1f} s")
        print(f"{'solver':<14} {'≤0.1%':>7} {'≤1%':>7} {'≤10%':>7} {'worst gap':>10} "
              f"{'med it':>7} {'ns/call':>8}")
        for name, a, b, cc, worst, it, ns in evaluate(cases, fstar, k):
            print(f"{name:<14} {a:7.2%} {b:7.2%} {cc:7.2%} {worst:10.3g} {it:7.1f} {ns:8.0f}")
        if not change:
            feas = np.isfinite(fstar)
            sub = {name: v[feas] for name, v in cases.items()}
            line = random_cases(args.cases, args.seed, k)
            line_args = (line["eta"], line["xhat"], line["r11"], line["r12"], line["r22"],
                         line["alpha"], k)
            for _ in range(2):  # side by side, twice
                ns = _cpu_ns(_run_policy, (*_arrays(sub), k), int(feas.sum()), 7)
                ns_line = _cpu_ns(_run_line_policy, line_args, args.cases, 7)
                print(f"CPU ns per call, 'proposed': plane {ns:.0f} (feasible cases), "
                      f"line {ns_line:.0f}")


if __name__ == "__main__":
    main()
