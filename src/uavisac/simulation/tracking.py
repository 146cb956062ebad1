"""What a real-time tracker needs of a geometry: its state layout and two slot kernels.

A real-time tracker (``engine.realtime.Tracker``) drives one UAV slot by slot: ``plan`` runs
steps 1–3 of the closed loop (prediction, design by the policy, fly) and returns the
waypoint, the UAV flies there and measures, ``update`` runs the filter's update at the
prediction of ``plan``. The tracker is written once; each geometry gives it a
:class:`TrackerKernels` (``simulation.geometry.Geometry.tracker``):

- ``fields``: the named fields of the tracker's float state vector; offsets are derived
  from them (:func:`state_layout`), never numbered by hand, and the policy's own state
  (its ``state_length`` floats) follows them. Every layout has the fields ``planned``
  (1.0 between ``plan`` and ``update``) and ``slot`` (the last planned slot), which the
  tracker reads;
- ``plan(st, wp, policy, alpha, x_star, options, k, work)``: plan the next slot with the
  closed loop's own step (``closed_loop.plan_slot``, ``plane_loop.plane_plan_slot``),
  writing the waypoint row ``wp`` (columns ``waypoint``);
- ``update(st, y, k)``: the closed loop's filter update with the measurement vector ``y``
  (columns ``measurement``; NaN: missing);
- ``start(st, params, x0, P0, uav)``: fill a new state vector (Python; validated input).

Driven with the measurements of a ``simulate`` trace, a tracker reproduces that trace's
waypoints and estimates (tests/test_engine.py, tests/test_plane_loop.py).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.pcrb import predicted_pcrb
from uavisac.bounds.plane import plane_predicted_pcrb
from uavisac.design.objects import MAX_OBJECTS, OBJECTIVES
from uavisac.estimation.ekf import UPDATE_ITERATIONS, iekf_update
from uavisac.estimation.ekf_plane import (
    PLANE_UPDATE_ITERATIONS,
    PlaneEstimate,
    plane_iekf_update_info,
)
from uavisac.params import ParameterError
from uavisac.simulation.closed_loop import plan_slot
from uavisac.simulation.objects_loop import (
    load_estimate,
    objects_fly,
    objects_plan_design,
    objects_predict_object,
    objects_predicted_pcrb,
    objects_update_object,
)
from uavisac.simulation.plane_loop import _store_sym4, plane_plan_slot
from uavisac.sym4 import Sym4


def state_layout(*fields: tuple[str, int]) -> tuple[dict[str, int], int]:
    """Offsets of consecutive fields ``(name, length)`` in a float state vector, and its
    length: the trackers' layouts are derived from their fields, not numbered by hand."""
    offsets, n = {}, 0
    for name, length in fields:
        offsets[name] = n
        n += length
    return offsets, n


@dataclasses.dataclass(frozen=True)
class TrackerKernels:
    """A geometry's part of the real-time tracker (module docstring).

    Attributes
    ----------
    fields : tuple of (str, int)
        Named fields of the tracker state (before the policy's state).
    offsets : dict of str to int
        Offset of each field (derived from ``fields``).
    n_state : int
        Floats of the tracker state before the policy's.
    measurement : tuple of str
        Names (with units) of the measurement vector's components, in order.
    waypoint : tuple of str
        Names (with units) of the waypoint row's columns, in order.
    plan, update : kernel
        The uniform kernels (module docstring).
    start : callable
        ``start(st, params, x0, P0, uav)`` (Python): validate the prior and the UAV's start
        and write them into the state vector ``st``.
    """

    fields: tuple[tuple[str, int], ...]
    measurement: tuple[str, ...]
    waypoint: tuple[str, ...]
    plan: Callable
    update: Callable
    start: Callable
    offsets: dict[str, int] = dataclasses.field(init=False)
    n_state: int = dataclasses.field(init=False)

    def __post_init__(self):
        offsets, n = state_layout(*self.fields)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "n_state", n)


def _check_prior(x0, P0, dim: int, x_name: str) -> tuple[np.ndarray, np.ndarray]:
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    P0 = np.asarray(P0, dtype=float)
    if x0.shape != (dim,) or not np.all(np.isfinite(x0)):
        raise ParameterError(f"{x_name}={x0.tolist()!r} must be {dim} finite numbers")
    if (P0.shape != (dim, dim) or not np.all(np.isfinite(P0)) or not np.allclose(P0, P0.T)
            or np.any(np.linalg.eigvalsh(P0) <= 0)):
        raise ParameterError(f"P0={P0.tolist()!r} is not symmetric positive definite")
    return x0, P0


def _check_finite(*values: tuple[str, float]) -> None:
    for name, v in values:
        if not math.isfinite(v):
            raise ParameterError(f"{name}={v!r} is not finite")


# ------------------------------------------------------------------------------- the line
LINE_TRACKER_FIELDS = (
    ("xhat", 1), ("vhat", 1), ("m11", 1), ("m12", 1), ("m22", 1),  # posterior
    ("uav_pos", 1), ("uav_vel", 1),                                # the UAV
    ("xp", 1), ("vp", 1), ("p11", 1), ("p12", 1), ("p22", 1),     # the slot's prediction
    ("planned", 1), ("slot", 1))
_R, _ = state_layout(*LINE_TRACKER_FIELDS)
(R_XHAT, R_VHAT, R_M11, R_M12, R_M22, R_UAV_POS, R_UAV_VEL, R_XP, R_VP, R_P11, R_P12, R_P22,
 R_PLANNED, R_SLOT) = _R.values()
#: The policy's own state (its ``state_length`` floats) follows the tracker's.
R_POLICY = len(_R)
LINE_WAYPOINT = ("uav_pos_m", "uav_vel_mps", "design_pos_m", "design_iters", "qos_ok",
                 "pcrb_pos_pred", "pcrb_vel_pred")
(W_UAV_POS, W_UAV_VEL, W_DESIGN, W_ITERS, W_QOS_OK, W_PCRB_POS, W_PCRB_VEL) = range(7)


@jitable(inline="always")
def line_tracker_plan(st, wp, policy, alpha, x_star, options, k, work):
    """Plan the next line slot (``closed_loop.plan_slot``) and write its waypoint."""
    pl = plan_slot(int(st[R_SLOT]) + 1, st[R_XHAT], st[R_VHAT], st[R_M11], st[R_M12],
                   st[R_M22], st[R_UAV_POS], st[R_UAV_VEL], policy, alpha, x_star, options, k,
                   st[R_POLICY:], work)
    st[R_UAV_POS] = pl.uav_pos
    st[R_UAV_VEL] = pl.uav_vel
    st[R_XP] = pl.xp
    st[R_VP] = pl.vp
    st[R_P11] = pl.p11
    st[R_P12] = pl.p12
    st[R_P22] = pl.p22
    st[R_PLANNED] = 1.0
    st[R_SLOT] += 1.0
    pp, pv = predicted_pcrb(pl.xp, pl.vp, pl.r11, pl.r12, pl.r22, k)
    wp[W_UAV_POS] = pl.uav_pos
    wp[W_UAV_VEL] = pl.uav_vel
    wp[W_DESIGN] = pl.x_design
    wp[W_ITERS] = pl.iterations
    wp[W_QOS_OK] = 1.0 if pl.qos_ok else 0.0
    wp[W_PCRB_POS] = pp
    wp[W_PCRB_VEL] = pv


@jitable(inline="always")
def line_tracker_update(st, y, k):
    """The line filter's update of the planned slot with y = (elevation, delay, Doppler)."""
    x, v, m11, m12, m22 = iekf_update(st[R_XP], st[R_VP], st[R_P11], st[R_P12], st[R_P22],
                                      y[0], y[1], y[2], UPDATE_ITERATIONS, k)
    st[R_XHAT] = x
    st[R_VHAT] = v
    st[R_M11] = m11
    st[R_M12] = m12
    st[R_M22] = m22
    st[R_PLANNED] = 0.0


def _line_start(st, params, x0, P0, uav) -> None:
    """Line prior ``x0`` = [x m, v m/s], 2 × 2 ``P0``; ``uav`` = {pos_m, vel_mps}."""
    x0, P0 = _check_prior(x0, P0, 2, "x0")
    _check_finite(("uav_pos", uav["pos_m"]), ("uav_vel", uav["vel_mps"]))
    st[:R_POLICY] = 0.0
    st[[R_XHAT, R_VHAT]] = x0
    st[[R_M11, R_M12, R_M22]] = P0[0, 0], P0[0, 1], P0[1, 1]
    st[R_UAV_POS] = uav["pos_m"]
    st[R_UAV_VEL] = uav["vel_mps"]


LINE_TRACKER = TrackerKernels(
    LINE_TRACKER_FIELDS, ("elev_rad", "delay_s", "doppler_hz"), LINE_WAYPOINT,
    line_tracker_plan, line_tracker_update, _line_start)


# ------------------------------------------------------------------------------ the plane
# posterior (4 + 10), UAV (x, y, vx, vy, h), prediction (4 + 10), M_p^-1 (10), previous
# design (2), planned flag, slot, the slot's vz
PLANE_TRACKER_FIELDS = (
    ("est", 14), ("uav_x", 1), ("uav_y", 1), ("uav_vx", 1), ("uav_vy", 1), ("uav_h", 1),
    ("pred", 14), ("info", 10), ("prev_x", 1), ("prev_y", 1), ("planned", 1), ("slot", 1),
    ("uav_vz", 1))
_PR, _N_PR = state_layout(*PLANE_TRACKER_FIELDS)
(PR_EST, PR_UAV_X, PR_UAV_Y, PR_UAV_VX, PR_UAV_VY, PR_UAV_H, PR_PRED, PR_INFO, PR_PREV_X,
 PR_PREV_Y, PR_PLANNED, PR_SLOT, PR_UAV_VZ) = _PR.values()
PR_POLICY = _N_PR
PLANE_WAYPOINT = ("uav_x_m", "uav_y_m", "uav_vx_mps", "uav_vy_mps", "altitude_m",
                  "uav_vz_mps", "design_x_m", "design_y_m", "design_iters", "qos_ok",
                  "pcrb_pos_pred", "pcrb_vel_pred")
(PW_UAV_X, PW_UAV_Y, PW_UAV_VX, PW_UAV_VY, PW_UAV_H, PW_UAV_VZ, PW_DES_X, PW_DES_Y, PW_ITERS,
 PW_QOS_OK, PW_PCRB_POS, PW_PCRB_VEL) = range(12)


@jitable(inline="always")
def _load_sym4(st, i0):
    return Sym4(st[i0], st[i0 + 1], st[i0 + 2], st[i0 + 3], st[i0 + 4], st[i0 + 5],
                st[i0 + 6], st[i0 + 7], st[i0 + 8], st[i0 + 9])


@jitable(inline="always")
def _load_est(st, i0):
    return PlaneEstimate(st[i0], st[i0 + 1], st[i0 + 2], st[i0 + 3], _load_sym4(st, i0 + 4))


@jitable(inline="always")
def _store_est(st, i0, e):
    st[i0] = e.x_m
    st[i0 + 1] = e.y_m
    st[i0 + 2] = e.vx_mps
    st[i0 + 3] = e.vy_mps
    _store_sym4(st, i0 + 4, e.cov)


@jitable(inline="always")
def plane_tracker_plan(st, wp, policy, alpha, x_star, options, k, work):
    """Plan the next plane slot (``plane_loop.plane_plan_slot``) and write its waypoint."""
    dt = k.slot_s
    pl = plane_plan_slot(int(st[PR_SLOT]) + 1, _load_est(st, PR_EST), st[PR_UAV_VX],
                         st[PR_UAV_VY], st[PR_UAV_H], st[PR_PREV_X], st[PR_PREV_Y], policy,
                         alpha, x_star, options, k, st[PR_POLICY:], work)
    st[PR_UAV_X] += pl.uav_vx_mps * dt
    st[PR_UAV_Y] += pl.uav_vy_mps * dt
    st[PR_UAV_VX] = pl.uav_vx_mps
    st[PR_UAV_VY] = pl.uav_vy_mps
    st[PR_UAV_H] = pl.altitude_m
    st[PR_UAV_VZ] = pl.uav_vz_mps
    _store_est(st, PR_PRED, pl.pred)
    i = pl.prior_info
    _store_sym4(st, PR_INFO, i)
    st[PR_PREV_X] = pl.design_x_m
    st[PR_PREV_Y] = pl.design_y_m
    st[PR_PLANNED] = 1.0
    st[PR_SLOT] += 1.0
    p = pl.pred
    pp, pv = plane_predicted_pcrb(p.x_m, p.y_m, p.vx_mps, p.vy_mps, pl.altitude_m,
                                  pl.uav_vz_mps, i, k)
    wp[PW_UAV_X] = st[PR_UAV_X]
    wp[PW_UAV_Y] = st[PR_UAV_Y]
    wp[PW_UAV_VX] = pl.uav_vx_mps
    wp[PW_UAV_VY] = pl.uav_vy_mps
    wp[PW_UAV_H] = pl.altitude_m
    wp[PW_UAV_VZ] = pl.uav_vz_mps
    wp[PW_DES_X] = pl.design_x_m
    wp[PW_DES_Y] = pl.design_y_m
    wp[PW_ITERS] = pl.iterations
    wp[PW_QOS_OK] = 1.0 if pl.qos_ok else 0.0
    wp[PW_PCRB_POS] = pp
    wp[PW_PCRB_VEL] = pv


@jitable(inline="always")
def plane_tracker_update(st, y, k):
    """The plane filter's update with y = (elevation, azimuth, delay, Doppler)."""
    post = plane_iekf_update_info(_load_est(st, PR_PRED), _load_sym4(st, PR_INFO), y[0], y[1],
                                  y[2], y[3], st[PR_UAV_H], st[PR_UAV_VZ],
                                  PLANE_UPDATE_ITERATIONS, k)
    _store_est(st, PR_EST, post)
    st[PR_PLANNED] = 0.0


def _plane_start(st, params, s0, P0, uav) -> None:
    """Plane prior ``s0`` = [x, y, v_x, v_y], 4 × 4 ``P0``; ``uav`` = {x_m, y_m, vx_mps,
    vy_mps, altitude_m (None: ``params.altitude_m``)}."""
    s0, P0 = _check_prior(s0, P0, 4, "s0")
    h = params.altitude_m if uav.get("altitude_m") is None else float(uav["altitude_m"])
    _check_finite(("uav_xy", uav["x_m"]), ("uav_xy", uav["y_m"]), ("uav_vxy", uav["vx_mps"]),
                  ("uav_vxy", uav["vy_mps"]), ("altitude_m", h))
    if h <= 0:
        raise ParameterError(f"altitude_m={h!r} out of range; allowed: > 0")
    st[:PR_POLICY] = np.nan
    st[PR_EST:PR_EST + 4] = s0
    st[PR_EST + 4:PR_EST + 14] = [P0[i, j] for i in range(4) for j in range(i, 4)]
    st[[PR_UAV_X, PR_UAV_Y]] = uav["x_m"], uav["y_m"]
    st[[PR_UAV_VX, PR_UAV_VY]] = uav["vx_mps"], uav["vy_mps"]
    st[PR_UAV_H] = h
    st[PR_UAV_VZ] = 0.0
    st[PR_PLANNED] = 0.0
    st[PR_SLOT] = 0.0


PLANE_TRACKER = TrackerKernels(
    PLANE_TRACKER_FIELDS, ("elev_rad", "azimuth_rad", "delay_s", "doppler_hz"),
    PLANE_WAYPOINT, plane_tracker_plan, plane_tracker_update, _plane_start)

# ---------------------------------------------------------------------------- the objects
#: Objects of the objects tracker's state (its fields hold this many; M <= it).
OT_MAX = MAX_OBJECTS
# M, served, objective, weights; each posterior (4 + 10); the UAV (x, y, vx, vy, h, the
# slot's vz); each prediction (4 + 10) and prior information M_p^-1 (10); the shares;
# the served object's previous design; planned flag, slot
OBJECTS_TRACKER_FIELDS = (
    ("m", 1), ("served", 1), ("objective", 1), ("weights", OT_MAX), ("est", 14 * OT_MAX),
    ("uav_x", 1), ("uav_y", 1), ("uav_vx", 1), ("uav_vy", 1), ("uav_h", 1), ("uav_vz", 1),
    ("pred", 14 * OT_MAX), ("info", 10 * OT_MAX), ("shares", OT_MAX), ("prev_x", 1),
    ("prev_y", 1), ("planned", 1), ("slot", 1))
_OT, _N_OT = state_layout(*OBJECTS_TRACKER_FIELDS)
(OT_M, OT_SERVED, OT_OBJECTIVE, OT_WEIGHTS, OT_EST, OT_UAV_X, OT_UAV_Y, OT_UAV_VX, OT_UAV_VY,
 OT_UAV_H, OT_UAV_VZ, OT_PRED, OT_INFO, OT_SHARES, OT_PREV_X, OT_PREV_Y, OT_PLANNED,
 OT_SLOT) = _OT.values()
OT_POLICY = _N_OT
#: Waypoint row: the UAV's waypoint, the served object's design, then per object (M_max
#: each; NaN beyond M) its power share and predicted PCRBs.
OBJECTS_WAYPOINT = (
    "uav_x_m", "uav_y_m", "uav_vx_mps", "uav_vy_mps", "altitude_m", "uav_vz_mps",
    "design_x_m", "design_y_m", "design_iters", "qos_ok",
    *(f"power_share_{i}" for i in range(OT_MAX)),
    *(f"pcrb_pos_pred_{i}" for i in range(OT_MAX)),
    *(f"pcrb_vel_pred_{i}" for i in range(OT_MAX)))
OW_SHARES = 10
OW_PCRB_POS = OW_SHARES + OT_MAX
OW_PCRB_VEL = OW_PCRB_POS + OT_MAX
#: Measurement vector: object i's (elevation, azimuth, delay, Doppler) at 4 i .. 4 i + 3.
OBJECTS_MEASUREMENT = tuple(f"{name}_{i}" for i in range(OT_MAX)
                            for name in ("elev_rad", "azimuth_rad", "delay_s", "doppler_hz"))


@jitable(inline="always")
def objects_tracker_plan(st, wp, policy, alpha, x_star, options, k, work):
    """Plan the next objects slot (steps 1–3 of ``objects_loop.objects_slot``: its
    ``objects_plan_design``, ``objects_fly`` and ``objects_predict_object``) and write its
    waypoint."""
    m = int(st[OT_M])
    served = int(st[OT_SERVED])
    dt = k.slot_s
    uvx_old = st[OT_UAV_VX]
    uvy_old = st[OT_UAV_VY]
    h_old = st[OT_UAV_H]
    eta_x = np.empty(m)
    eta_y = np.empty(m)
    shares = np.empty(m)
    infos = np.empty((m, 10))
    d = objects_plan_design(int(st[OT_SLOT]) + 1, m, served, int(st[OT_OBJECTIVE]), st, OT_EST,
                            14, st[OT_WEIGHTS:OT_WEIGHTS + m], uvx_old, uvy_old, h_old,
                            st[OT_PREV_X], st[OT_PREV_Y], policy, alpha, x_star, options, k,
                            st[OT_POLICY:], work, eta_x, eta_y, infos, shares)
    uvx, uvy, uvz, dvx, dvy = objects_fly(eta_x[served], eta_y[served], d, uvx_old, uvy_old,
                                          h_old, dt)
    st[OT_UAV_X] += uvx * dt
    st[OT_UAV_Y] += uvy * dt
    st[OT_UAV_VX] = uvx
    st[OT_UAV_VY] = uvy
    st[OT_UAV_H] = d.altitude_m
    st[OT_UAV_VZ] = uvz
    st[OT_PREV_X] = d.x_m
    st[OT_PREV_Y] = d.y_m
    st[OT_PLANNED] = 1.0
    st[OT_SLOT] += 1.0
    for i in range(OT_MAX):
        wp[OW_SHARES + i] = np.nan
        wp[OW_PCRB_POS + i] = np.nan
        wp[OW_PCRB_VEL + i] = np.nan
    for i in range(m):
        pred = objects_predict_object(load_estimate(st, OT_EST + 14 * i), dvx, dvy, k)
        _store_est(st, OT_PRED + 14 * i, pred)
        a = infos[i]
        _store_sym4(st, OT_INFO + 10 * i, Sym4(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7],
                                               a[8], a[9]))
        st[OT_SHARES + i] = shares[i]
        pp, pv = objects_predicted_pcrb(pred, _load_sym4(st, OT_INFO + 10 * i), shares[i],
                                        d.altitude_m, uvz, k)
        wp[OW_SHARES + i] = shares[i]
        wp[OW_PCRB_POS + i] = pp
        wp[OW_PCRB_VEL + i] = pv
    wp[PW_UAV_X] = st[OT_UAV_X]
    wp[PW_UAV_Y] = st[OT_UAV_Y]
    wp[PW_UAV_VX] = uvx
    wp[PW_UAV_VY] = uvy
    wp[PW_UAV_H] = d.altitude_m
    wp[PW_UAV_VZ] = uvz
    wp[PW_DES_X] = d.x_m
    wp[PW_DES_Y] = d.y_m
    wp[PW_ITERS] = d.iterations
    wp[PW_QOS_OK] = 1.0 if d.qos_ok else 0.0


@jitable(inline="always")
def objects_tracker_update(st, y, k):
    """The objects filters' update of the planned slot with y: object i's (elevation,
    azimuth, delay, Doppler) at 4 i .. 4 i + 3 (NaN: missing; a zero share: the object only
    predicts), by ``objects_loop.objects_update_object``."""
    m = int(st[OT_M])
    h = st[OT_UAV_H]
    vz = st[OT_UAV_VZ]
    for i in range(m):
        post = objects_update_object(_load_est(st, OT_PRED + 14 * i),
                                     _load_sym4(st, OT_INFO + 10 * i), st[OT_SHARES + i],
                                     y[4 * i], y[4 * i + 1], y[4 * i + 2], y[4 * i + 3], h, vz,
                                     k)
        _store_est(st, OT_EST + 14 * i, post)
    st[OT_PLANNED] = 0.0


def _objects_start(st, params, priors_s0, priors_P0, uav) -> None:
    """Objects priors: ``priors_s0`` (M sequences [x, y, v_x, v_y], object − UAV) and
    ``priors_P0`` (M 4 × 4 MSE matrices); ``uav`` = {x_m, y_m, vx_mps, vy_mps, altitude_m
    (None: ``params.altitude_m``), served_object, weights (None: all 1), objective}."""
    try:
        m = len(priors_s0)
    except TypeError:
        m = None
    if m is None or not 1 <= m <= OT_MAX or len(priors_P0) != m:
        raise ParameterError(f"priors: {m!r} objects is not allowed; allowed: 1..{OT_MAX} "
                             "(s0, P0) pairs")
    checked = [_check_prior(s0, P0, 4, f"priors[{i}] s0")
               for i, (s0, P0) in enumerate(zip(priors_s0, priors_P0, strict=True))]
    h = params.altitude_m if uav.get("altitude_m") is None else float(uav["altitude_m"])
    _check_finite(("uav_xy", uav["x_m"]), ("uav_xy", uav["y_m"]), ("uav_vxy", uav["vx_mps"]),
                  ("uav_vxy", uav["vy_mps"]), ("altitude_m", h))
    if h <= 0:
        raise ParameterError(f"altitude_m={h!r} out of range; allowed: > 0")
    served = uav.get("served_object", 0)
    if isinstance(served, bool) or not isinstance(served, int | np.integer) or \
            not 0 <= served < m:
        raise ParameterError(f"served_object={served!r} out of range; allowed: 0..{m - 1}")
    weights = uav.get("weights")
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if (w.shape != (m,) or not np.all(np.isfinite(w)) or np.any(w < 0)
            or not np.any(w > 0)):
        raise ParameterError(f"weights={weights!r} is not allowed; allowed: {m} finite "
                             "numbers >= 0, not all 0")
    objective = uav.get("objective", "sum")
    if objective not in OBJECTIVES:
        raise ParameterError(f"objective={objective!r} is not allowed; allowed: "
                             f"{', '.join(OBJECTIVES)}")
    st[:OT_POLICY] = np.nan
    st[OT_M] = m
    st[OT_SERVED] = served
    st[OT_OBJECTIVE] = OBJECTIVES.index(objective)
    st[OT_WEIGHTS:OT_WEIGHTS + m] = w
    for i, (s0, P0) in enumerate(checked):
        e = OT_EST + 14 * i
        st[e:e + 4] = s0
        st[e + 4:e + 14] = [P0[a, b] for a in range(4) for b in range(a, 4)]
    st[[OT_UAV_X, OT_UAV_Y]] = uav["x_m"], uav["y_m"]
    st[[OT_UAV_VX, OT_UAV_VY]] = uav["vx_mps"], uav["vy_mps"]
    st[OT_UAV_H] = h
    st[OT_UAV_VZ] = 0.0
    st[OT_PLANNED] = 0.0
    st[OT_SLOT] = 0.0


OBJECTS_TRACKER = TrackerKernels(
    OBJECTS_TRACKER_FIELDS, OBJECTS_MEASUREMENT, OBJECTS_WAYPOINT, objects_tracker_plan,
    objects_tracker_update, _objects_start)

assert LINE_TRACKER.n_state == R_POLICY and PLANE_TRACKER.n_state == PR_POLICY
assert LINE_TRACKER.offsets["slot"] == R_SLOT and PLANE_TRACKER.offsets["slot"] == PR_SLOT
assert len(LINE_WAYPOINT) == 7 and len(PLANE_WAYPOINT) == 12
assert OBJECTS_TRACKER.n_state == OT_POLICY and OBJECTS_TRACKER.offsets["slot"] == OT_SLOT
assert len(OBJECTS_WAYPOINT) == OW_PCRB_VEL + OT_MAX

__all__ = ["LINE_TRACKER", "OBJECTS_TRACKER", "PLANE_TRACKER", "TrackerKernels",
           "line_tracker_plan", "line_tracker_update", "objects_tracker_plan",
           "objects_tracker_update", "plane_tracker_plan", "plane_tracker_update",
           "state_layout"]
