"""Optimality gaps and cost of the (P1) solvers (paper Sec. III-A) on random prior states.

For each case a random filter state is drawn: x̂_{n−1} ~ U(±60 m), v̂_{n−1} ~ U(±15 m/s),
v_{A,n−1} ~ U(±v_max), M = R diag(λ1, λ2) Rᵀ with λ_i log-uniform in [1e-5, 1] and a random
rotation, Mp = G M Gᵀ + Q_s, Mp⁻¹ = (r11, r12, r22), α ~ U[0, 1]. The reference optimum is a
brute force: f on 20001 uniform points of the feasible interval, then a bounded scalar
minimisation (scipy) in the cells around the 3 best grid points. For each solver the table
gives the fraction of cases within 0.1 % / 1 % / 10 % of the optimum, the worst relative gap,
the median iteration count (for the global solver: f, f', f'' evaluations of the Newton
refinement) and the time per call (numba loop over all cases, median of 7 repeats).

Last, the time per call of the ``proposed`` design (its policy kernel through
``design.step.line_design``, what the closed loop compiles; grid
``DEFAULT_N_GRID``) and of the global solver at other grid sizes on realistic states: those
of closed-loop ``simulate`` runs (the trace's estimate, MSE matrix and UAV velocity give
η, x̂, Mp⁻¹ of every slot).

Usage: ``.venv/bin/python benchmarks/design_gaps.py [--cases 4000] [--seed 1]``.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from scipy.optimize import minimize_scalar

from uavisac.design.context import LineContext, LineInfo
from uavisac.design.p1 import (
    DEFAULT_MAX_ITER,
    DEFAULT_N_GRID,
    DEFAULT_TOL_M,
    feasible_interval,
    p1_value,
    solve_p1_global,
    solve_p1_safeguarded,
    solve_p1_sca,
)
from uavisac.design.registry import get_policy
from uavisac.design.step import line_design, policy_kernel, work_factory
from uavisac.estimation.ekf import ekf_predict, inverse_2x2
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate


def random_cases(n: int, seed: int, k) -> dict[str, np.ndarray]:
    """Random prior states (see module docstring) for the constants ``k``."""
    rng = np.random.default_rng(seed)
    dt = k.slot_s
    xhat = rng.uniform(-60.0, 60.0, n)
    vhat = rng.uniform(-15.0, 15.0, n)
    v_a = rng.uniform(-k.max_speed_mps, k.max_speed_mps, n)
    lam = 10.0 ** rng.uniform(-5.0, 0.0, (n, 2))
    th = rng.uniform(0.0, np.pi, n)
    c, s = np.cos(th), np.sin(th)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    m = rot @ (lam[:, :, None] * np.swapaxes(rot, -1, -2))
    g = transition_matrix(dt)
    mp = g @ m @ g.T + process_noise_cov(dt, k.process_noise)
    info = np.linalg.inv(mp)
    return {
        "xhat": xhat,
        "eta": xhat + vhat * dt + v_a * dt,
        "r11": info[:, 0, 0].copy(),
        "r12": info[:, 0, 1].copy(),
        "r22": info[:, 1, 1].copy(),
        "alpha": rng.uniform(0.0, 1.0, n),
    }


def brute_force(cases: dict[str, np.ndarray], k, n_grid: int = 20001) -> np.ndarray:
    """Reference optimum f* per case (dense grid + bounded refinement of the best cells)."""
    n = cases["xhat"].size
    out = np.empty(n)
    for i in range(n):
        lo, hi, _ = feasible_interval(cases["eta"][i], k)
        args = (cases["xhat"][i], cases["r11"][i], cases["r12"][i], cases["r22"][i],
                cases["alpha"][i], k)
        if hi <= lo:
            out[i] = p1_value(lo, *args)
            continue
        xs = np.linspace(lo, hi, n_grid)
        fs = p1_value(xs, *args)
        best = fs.min()
        for j in np.argsort(fs)[:3]:
            a, b = xs[max(j - 1, 0)], xs[min(j + 1, n_grid - 1)]
            r = minimize_scalar(lambda x, args=args: p1_value(x, *args), bounds=(a, b),
                                method="bounded", options={"xatol": 1e-10})
            best = min(best, r.fun)
        out[i] = best
    return out


@numba.njit(error_model="numpy")
def _run(which, eta, xhat, r11, r12, r22, alpha, n_grid, tol, max_iter, k):
    n = eta.size
    xs = np.empty(n)
    its = np.empty(n, dtype=np.int64)
    for i in range(n):
        if which == 0:
            x, it, _ = solve_p1_sca(eta[i], xhat[i], r11[i], r12[i], r22[i], alpha[i],
                                    np.nan, tol, max_iter, k)
        elif which == 1:
            x, it, _ = solve_p1_safeguarded(eta[i], xhat[i], r11[i], r12[i], r22[i],
                                            alpha[i], np.nan, tol, max_iter, k)
        else:
            x, it, _ = solve_p1_global(eta[i], xhat[i], r11[i], r12[i], r22[i], alpha[i],
                                       n_grid, tol, max_iter, k)
        xs[i] = x
        its[i] = it
    return xs, its


def closed_loop_cases(params, trials: int = 10, slots: int = 200,
                      alphas=(None, 0.2, 0.8)) -> dict[str, np.ndarray]:
    """Design inputs of every slot of ``proposed`` closed-loop runs (seed 3, trials 0..)."""
    k = params.constants()
    rows = []
    for alpha in alphas:
        for trial in range(trials):
            res = simulate(params, Scenario(slots=slots), policy="proposed", alpha=alpha,
                           seed=3, trial=trial)
            col = res.column
            xh, vh, uv = col("est_pos_m"), col("est_vel_mps"), col("uav_vel_mps")
            m11, m12, m22 = col("cov_pos_pos"), col("cov_pos_vel"), col("cov_vel_vel")
            for n in range(xh.size - 1):
                xk, _, p11, p12, p22 = ekf_predict(xh[n], vh[n], m11[n], m12[n], m22[n],
                                                   0.0, 0.0, k)
                r11, r12, r22 = inverse_2x2(p11, p12, p22)
                rows.append((xk + uv[n] * k.slot_s, xh[n], r11, r12, r22, res.alpha))
    a = np.array(rows)
    return {name: a[:, i].copy()
            for i, name in enumerate(("eta", "xhat", "r11", "r12", "r22", "alpha"))}


def _policy_loop(name: str):
    """An njit loop designing every case with the line policy ``name`` (its kernel through
    ``line_design``, as the closed loop calls it; x* = 0, ``ctx.x_keep`` = 0)."""
    spec = get_policy(name, "line")
    kernel = policy_kernel(spec)
    new_work = work_factory(spec)
    n_state = spec.state_length
    options = spec.options_for(SystemParams())

    @numba.njit(error_model="numpy")
    def run(eta, xhat, r11, r12, r22, alpha, k):
        s = 0.0
        state = np.full(n_state, np.nan)
        work = new_work()
        for i in range(eta.size):
            lo, hi, feasible = feasible_interval(eta[i], k)
            ctx = LineContext(1, eta[i], xhat[i], np.nan, 0.0, lo, hi, feasible, alpha[i], 0.0,
                              LineInfo(r11[i], r12[i], r22[i]), options, k)
            s += line_design(kernel, ctx, state, work).x_m
        return s

    return run


_run_policy = _policy_loop("proposed")


def _median_ns(fn, args, n, repeats, clock=time.perf_counter):
    fn(*args)
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn(*args)
        times.append(clock() - t0)
    return np.median(times) / n * 1e9


def closed_loop_timing(params, repeats: int = 15):
    """Rows (name, ns per call) on :func:`closed_loop_cases` states."""
    k = params.constants()
    c = closed_loop_cases(params)
    base = (c["eta"], c["xhat"], c["r11"], c["r12"], c["r22"], c["alpha"])
    n = c["eta"].size
    rows = [(f"proposed (grid {DEFAULT_N_GRID})",
             _median_ns(_run_policy, (*base, k), n, repeats))]
    for ng in (8, 16, 32):
        args = (2, c["eta"], c["xhat"], c["r11"], c["r12"], c["r22"], c["alpha"], ng,
                DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
        rows.append((f"global (grid {ng})", _median_ns(_run, args, n, repeats)))
    return n, rows


SOLVERS = (("paper-sca", 0, 0), ("safeguarded", 1, 0), ("global (grid 8)", 2, 8),
           ("global (grid 16)", 2, 16), ("global (grid 24)", 2, 24),
           ("global (grid 32)", 2, 32))


def evaluate(cases, fstar, k, repeats: int = 7):
    """Rows (name, within 0.1 %, 1 %, 10 %, worst gap, median iterations, ns per call)."""
    c = cases
    rows = []
    for name, which, n_grid in SOLVERS:
        ng = n_grid if n_grid else DEFAULT_N_GRID
        run = (which, c["eta"], c["xhat"], c["r11"], c["r12"], c["r22"], c["alpha"], ng,
               DEFAULT_TOL_M, DEFAULT_MAX_ITER, k)
        xs, its = _run(*run)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            _run(*run)
            times.append(time.perf_counter() - t0)
        f = np.array([p1_value(x, c["xhat"][i], c["r11"][i], c["r12"][i], c["r22"][i],
                               c["alpha"][i], k) for i, x in enumerate(xs)])
        gap = f / fstar - 1.0
        rows.append((name, np.mean(gap <= 1e-3), np.mean(gap <= 1e-2), np.mean(gap <= 1e-1),
                     gap.max(), float(np.median(its)), np.median(times) / xs.size * 1e9))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=4000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    settings = (("default (H=50 m)", SystemParams()),
                ("H=30 m", SystemParams(altitude_m=30.0)),
                ("H=80 m", SystemParams(altitude_m=80.0)),
                ("H=50 m, γ_C=12 bps/Hz", SystemParams(rate_threshold_bps_hz=12.0)))
    for title, params in settings:
        k = params.constants()
        cases = random_cases(args.cases, args.seed, k)
        t0 = time.perf_counter()
        fstar = brute_force(cases, k)
        tb = time.perf_counter() - t0
        ivals = np.array([feasible_interval(e, k) for e in cases["eta"]])
        out = np.mean(ivals[:, 2] == 0)
        binding = np.mean((ivals[:, 2] == 1) & ((ivals[:, 0] == -k.qos_radius_m)
                                                 | (ivals[:, 1] == k.qos_radius_m)))
        print(f"\n{title}: {args.cases} cases, x_c = {k.qos_radius_m:.2f} m "
              f"(QoS binding {binding:.1%}, out of reach {out:.1%}), brute force {tb:.1f} s")
        print(f"{'solver':<18} {'≤0.1%':>7} {'≤1%':>7} {'≤10%':>7} {'worst gap':>10} "
              f"{'med it':>7} {'ns/call':>8}")
        for name, a, b, cc, worst, it, ns in evaluate(cases, fstar, k):
            print(f"{name:<18} {a:7.2%} {b:7.2%} {cc:7.2%} {worst:10.3g} {it:7.1f} {ns:8.0f}")
    n, rows = closed_loop_timing(SystemParams())
    print(f"\nclosed-loop states (default parameters, {n} slots): ns per call")
    for name, ns in rows:
        print(f"{name:<22} {ns:8.0f}")


if __name__ == "__main__":
    main()
