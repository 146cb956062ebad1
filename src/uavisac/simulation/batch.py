"""Batch policies in the closed loop: their context as arrays, their designs checked, and
the kernels that run a slot with a design given from outside.

A batch policy (``@uavisac.policy(..., batch=True)``) is a Python function ``f(ctx)`` of the
contexts of N trials as a struct of arrays (:func:`context_struct`) returning N designs
(:func:`check_designs`). The stepped engine (``uavisac.engine.stepped``) runs it for many
trials with compiled, parallel loops; :func:`run_batch_trial` runs one trial from Python
(``simulate``). Both build the context with the closed loop's own builders
(:func:`line_context_into`, :func:`plane_context_into`) and run the rest of the slot with the
geometry's slot kernel and the "given design" policy kernels :func:`given_line` /
:func:`given_plane`, so that a batch policy is projected, flown and scored exactly as a
compiled one.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from uavisac._jit import jitable
from uavisac.design.context import LineContext, LineInfo, PlaneContext
from uavisac.design.step import line_context, plane_context
from uavisac.estimation.ekf import ekf_predict, inverse_2x2
from uavisac.estimation.ekf_plane import PlaneEstimate, plane_ekf_predict
from uavisac.params import ParameterError
from uavisac.simulation import closed_loop as cl
from uavisac.simulation import plane_loop as pl
from uavisac.simulation.random import trial_key
from uavisac.sym4 import Sym4, sym4_inverse

#: Context fields of the line computed per trial (rows of a context buffer).
LINE_CONTEXT_FIELDS = ("eta", "xhat", "vhat", "x_keep", "lo", "hi", "feasible", "r11", "r12",
                       "r22")
#: Context fields of the plane computed per trial (``info_*``: the Sym4 entries of M_p⁻¹).
PLANE_CONTEXT_FIELDS = ("eta_x", "eta_y", "xhat", "yhat", "vxhat", "vyhat", "qos_radius_m",
                        "altitude_m", "alt_lo_m", "alt_hi_m", "hold_altitude_m", "feasible",
                        "prev_x", "prev_y") + tuple(f"info_{f}" for f in Sym4._fields)
@jitable(inline="always")
def given_line(ctx, state, work):
    """Policy kernel returning the design the batch policy gave (``work[0]``)."""
    return work[0], 0


@jitable(inline="always")
def given_plane(ctx, state, work):
    """Policy kernel returning the given design ``work[0:3]`` (NaN altitude: held)."""
    h = work[2]
    if h != h:
        h = ctx.hold_altitude_m
    return work[0], work[1], h, 0


@jitable(inline="always")
def line_context_into(S, C, i, n, alpha, x_star, k):
    """Fields of the line context of slot n of trial i into column i of C (as
    ``closed_loop.plan_slot`` computes them)."""
    x_keep, _, p11, p12, p22 = ekf_predict(S[cl.S_XHAT], S[cl.S_VHAT], S[cl.S_M11],
                                           S[cl.S_M12], S[cl.S_M22], 0.0, 0.0, k)
    r11, r12, r22 = inverse_2x2(p11, p12, p22)
    eta = x_keep + S[cl.S_UAV_VEL] * k.slot_s
    ctx = line_context(n, eta, S[cl.S_XHAT], S[cl.S_VHAT], x_keep, r11, r12, r22, alpha,
                       x_star, (), k)
    C[0, i] = ctx.eta
    C[1, i] = ctx.xhat
    C[2, i] = ctx.vhat
    C[3, i] = ctx.x_keep
    C[4, i] = ctx.lo
    C[5, i] = ctx.hi
    C[6, i] = 1.0 if ctx.feasible else 0.0
    C[7, i] = r11
    C[8, i] = r12
    C[9, i] = r22


@jitable(inline="always")
def plane_context_into(S, C, i, n, alpha, x_star, k):
    """Fields of the plane context of slot n of trial i into column i of C (as
    ``plane_loop.plane_plan_slot`` computes them)."""
    est = PlaneEstimate(S[pl.Q_X], S[pl.Q_Y], S[pl.Q_VX], S[pl.Q_VY], pl.load_cov(S))
    keep = plane_ekf_predict(est, 0.0, 0.0, 0.0, 0.0, k)
    info = sym4_inverse(keep.cov)
    eta_x = keep.x_m + S[pl.Q_UAV_VX] * k.slot_s
    eta_y = keep.y_m + S[pl.Q_UAV_VY] * k.slot_s
    ctx = plane_context(n, eta_x, eta_y, est.x_m, est.y_m, est.vx_mps, est.vy_mps,
                        S[pl.Q_UAV_H], info, S[pl.Q_PREV_X], S[pl.Q_PREV_Y], alpha, x_star,
                        (), k)
    C[0, i] = ctx.eta_x
    C[1, i] = ctx.eta_y
    C[2, i] = ctx.xhat
    C[3, i] = ctx.yhat
    C[4, i] = ctx.vxhat
    C[5, i] = ctx.vyhat
    C[6, i] = ctx.qos_radius_m
    C[7, i] = ctx.altitude_m
    C[8, i] = ctx.alt_lo_m
    C[9, i] = ctx.alt_hi_m
    C[10, i] = ctx.hold_altitude_m
    C[11, i] = 1.0 if ctx.feasible else 0.0
    C[12, i] = ctx.prev_x
    C[13, i] = ctx.prev_y
    pl._store_sym4(C[:, i], 14, info)


def _line_context_struct(C, n, alpha, x_star, options, k):
    return LineContext(int(n), C[0], C[1], C[2], C[3], C[4], C[5], C[6] != 0.0, float(alpha),
                       float(x_star), LineInfo(C[7], C[8], C[9]), options, k)


def _plane_context_struct(C, n, alpha, x_star, options, k):
    return PlaneContext(int(n), C[0], C[1], C[2], C[3], C[4], C[5],
                        float(k.max_speed_mps * k.slot_s), C[6], C[7], C[8], C[9], C[10],
                        C[11] != 0.0, float(alpha), float(x_star), Sym4(*C[14:24]), C[12],
                        C[13], options, k)


def _line_fill(D, a):
    D[:, 0] = a


def _plane_fill(D, a):
    D[:, :2] = a[:, :2]
    D[:, 2] = a[:, 2] if a.shape[1] == 3 else np.nan


@dataclasses.dataclass(frozen=True)
class BatchKernels:
    """A geometry's part of batch policies (``simulation.geometry.Geometry.batch``).

    Attributes
    ----------
    fields : tuple of str
        The per-trial context fields, the rows of a context buffer (one column per trial).
    design_width : int
        Columns of a given-design row (the ``work`` of :attr:`given`).
    design_shapes : tuple of tuple of int
        Allowed trailing shapes of the designs array (``()``: shape (N,)).
    design_help : str
        The allowed shapes in words, ``{n}`` for N (messages).
    context_into : kernel
        ``context_into(S, C, i, n, alpha, x_star, k)``: the context of slot n of trial i into
        column i of ``C``, as the geometry's slot computes it.
    given : kernel
        The "given design" policy kernel (returns the design in its ``work``).
    context : callable
        ``context(C, n, alpha, x_star, options, k)``: the context named tuple of arrays.
    fill : callable
        ``fill(D, a)``: checked designs ``a`` into the given-design rows ``D``.
    keep : callable
        ``keep(ctx) -> designs``: η of every trial, the design that keeps the UAV's velocity.
    """

    fields: tuple[str, ...]
    design_width: int
    design_shapes: tuple[tuple[int, ...], ...]
    design_help: str
    context_into: object
    given: object
    context: object
    fill: object
    keep: object


#: The line's batch kernels: designs x̆ of shape (N,).
LINE_BATCH = BatchKernels(LINE_CONTEXT_FIELDS, 1, ((),), "({n},) (one x̆ per trial, m)",
                          line_context_into, given_line, _line_context_struct, _line_fill,
                          lambda ctx: ctx.eta)
#: The plane's batch kernels: designs (x̆, y̆) or (x̆, y̆, H̆) of shape (N, 2) or (N, 3).
PLANE_BATCH = BatchKernels(PLANE_CONTEXT_FIELDS, 3, ((2,), (3,)),
                           "({n}, 2) (x̆, y̆, m) or ({n}, 3) (x̆, y̆, H̆, m)", plane_context_into,
                           given_plane, _plane_context_struct, _plane_fill,
                           lambda ctx: np.stack([ctx.eta_x, ctx.eta_y], axis=1))


def _kernels_of(geometry: str) -> BatchKernels:
    from uavisac.simulation.geometry import get_geometry

    bk = get_geometry(geometry).batch
    if bk is None:
        raise ParameterError(f"batch policies are not available in the {geometry} geometry; "
                             "allowed there: compiled policies")
    return bk


def context_struct(geometry: str, C: np.ndarray, n: int, alpha: float, x_star: float,
                   options, k):
    """The context named tuple of slot ``n`` from a buffer ``C`` (rows: the geometry's
    ``BatchKernels.fields``, one column per trial): per-trial fields arrays of shape (N,)
    (``feasible`` bool; ``info`` a ``LineInfo`` / ``Sym4`` of arrays), run-wide fields
    (``slot``, ``alpha``, ``x_star``, ``reach_m``, ``options``, ``k``) scalars."""
    return _kernels_of(geometry).context(C, n, alpha, x_star, options, k)


def check_designs(designs, geometry: str, trial_ids, what: str = "designs") -> np.ndarray:
    """``designs`` of N = len(trial_ids) trials as a float64 array, validated.

    Line: shape (N,) (x̆, m); plane: (N, 2) (x̆, y̆, m) or (N, 3) (x̆, y̆, H̆, m); real
    numbers (float or integer dtype), all finite.

    Raises
    ------
    ParameterError
        (a ValueError) one line naming ``what``, the offending shape, dtype or trial, and
        what is allowed.
    """
    n = len(trial_ids)
    try:
        a = np.asarray(designs)
    except Exception as exc:  # noqa: BLE001 - anything that is not an array
        raise ParameterError(f"{what} of type {type(designs).__name__} is not allowed; "
                             f"allowed: a real array ({exc})") from None
    if a.dtype.kind not in "fiu":
        raise ParameterError(f"{what} of dtype {a.dtype} is not allowed; allowed: real "
                             "numbers (float or integer)")
    bk = _kernels_of(geometry)
    if a.shape not in tuple((n, *t) for t in bk.design_shapes):
        raise ParameterError(f"{what} of shape {a.shape} is not allowed; allowed: "
                             f"{bk.design_help.format(n=n)}")
    a = a.astype(np.float64, copy=False)
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.argwhere(bad)[0][0])
        raise ParameterError(f"{what} of trial {int(trial_ids[i])} is {a[i].tolist()!r}; "
                             "allowed: finite numbers")
    return a


def fill_designs(D: np.ndarray, a: np.ndarray, geometry: str) -> None:
    """Write checked designs ``a`` into the given-design rows ``D`` (N, design width)."""
    _kernels_of(geometry).fill(D, a)


def _disc_project_batch(px, py, cx, cy, r):
    """Nearest points of the discs |q − c| <= r to p (elementwise)."""
    dx = px - cx
    dy = py - cy
    d2 = dx * dx + dy * dy
    s = np.where(d2 <= r * r, 1.0, r / np.sqrt(d2))
    return cx + dx * s, cy + dy * s


def project_feasible_batch(px, py, eta_x, eta_y, w, rq):
    """Nearest point to p of {|q − η| <= w} ∩ {|q| <= rq} for arrays (the NumPy twin of
    ``uavisac.design.p1_plane.project_feasible``: p itself, else the projection onto one disc
    if it lies in the other, else the nearer corner of the lens)."""
    with np.errstate(all="ignore"):
        in1 = (px - eta_x) ** 2 + (py - eta_y) ** 2 <= w * w
        in2 = px * px + py * py <= rq * rq
        q1x, q1y = _disc_project_batch(px, py, eta_x, eta_y, w)
        ok1 = ~in1 & (q1x * q1x + q1y * q1y <= rq * rq)
        q2x, q2y = _disc_project_batch(px, py, 0.0, 0.0, rq)
        ok2 = ~in2 & ((q2x - eta_x) ** 2 + (q2y - eta_y) ** 2 <= w * w)
        e2 = eta_x * eta_x + eta_y * eta_y
        en = np.sqrt(e2)
        ex = eta_x / en
        ey = eta_y / en
        a = (e2 + rq * rq - w * w) / (2.0 * en)
        b2 = rq * rq - a * a
        b = np.where(b2 > 0.0, np.sqrt(np.maximum(b2, 0.0)), 0.0)
        b = np.where(ex * py - ey * px < 0.0, -b, b)
        cx = a * ex - b * ey
        cy = a * ey + b * ex
    x = np.where(in1 & in2, px, np.where(ok1, q1x, np.where(ok2, q2x, cx)))
    y = np.where(in1 & in2, py, np.where(ok1, q1y, np.where(ok2, q2y, cy)))
    return x, y


def batch_function(spec, geometry: str):
    """The Python function of the batch policy ``spec`` (ParameterError if it is not one)."""
    if not getattr(spec, "batch", False):
        raise ParameterError(f"policy {spec.ref!r} is not a batch policy; allowed: a policy "
                             "registered with batch=True")
    return spec.function


def run_batch_trial(run, trial: int) -> np.ndarray:
    """One trial of the batch policy of the set-up ``run`` (``simulation.setup.RunSetup``),
    slot by slot from Python (N = 1): the trace, shape (slots + 1, trace columns). The same
    kernels as the stepped engine (``engine.stepped``), uncompiled."""
    geometry = run.geometry
    geom = run.geom
    fn = batch_function(run.spec, geometry)
    k = run.k
    lq11, lq21, lq22 = run.lq
    init = np.concatenate([run.init, run.p0])
    trace = np.empty((run.slots + 1, geom.n_fields))
    S = np.empty(run.n_state)
    bk = _kernels_of(geometry)
    C = np.empty((len(bk.fields), 1))
    D = np.empty((1, bk.design_width))
    into = bk.context_into
    given = bk.given
    ids = np.array([trial], dtype=np.int64)
    what = f"designs of policy {run.policy!r}"
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        tkey = trial_key(run.key, np.uint64(trial))
        geom.init(S, trace[0], tkey, init, k)
        for n in range(1, run.slots + 1):
            into(S, C, 0, n, run.alpha, run.x_star, k)
            ctx = context_struct(geometry, C.copy(), n, run.alpha, run.x_star, run.options, k)
            fill_designs(D, check_designs(fn(ctx), geometry, ids, what), geometry)
            geom.slot(S, trace[n], tkey, n, given, run.alpha, run.x_star, (), lq11, lq21,
                      lq22, run.truth, k, run.path, D[0])
    return trace


__all__ = ["LINE_BATCH", "LINE_CONTEXT_FIELDS", "PLANE_BATCH", "PLANE_CONTEXT_FIELDS",
           "BatchKernels", "check_designs", "context_struct", "fill_designs", "given_line",
           "given_plane", "line_context_into", "plane_context_into", "project_feasible_batch",
           "run_batch_trial"]
