"""One slot of the closed loop in the plane geometry (paper footnote 1), shared by
``simulate``, the Monte Carlo engine and the real-time tracker.

The slot is the line geometry's (:mod:`uavisac.simulation.closed_loop`) with vectors:

1. prediction M_p = G M Gᵀ + Q_s per axis and prior information M_p⁻¹;
   η = r̂ + v̂ΔT + v_{A,n−1}ΔT (the relative position if the UAV hovers);
2. design (r̆_n, H̆_n) by the policy (a policy kernel called with the slot's
   ``design.context.PlaneContext``), projected onto the speed disc, the QoS disc and the
   climb limits (``design.step.plane_design``); v̆_n = (r̆_n − r̂_{n−1})/ΔT;
3. fly: v_{A,n} = (η − r̆_n)/ΔT, r_{A,n} = r_{A,n−1} + v_{A,n}ΔT, v_z,n = (H̆_n − H_{n−1})/ΔT;
4. truth: the object moves by the CV model with process noise on each axis, on a
   coordinated turn (``object_turn_rate_dps``) with the same noise, or along a given path;
5. measure (φ, θ, τ, μ) at the true relative state with the true noise variances;
6. iterated EKF update at the prediction (``PLANE_UPDATE_ITERATIONS`` linearisations);
7. bounds: predicted PCRBs at the prediction, actual PCRBs at the true state, same M_p⁻¹.

Random draws of slot n (``simulation.random``): 0, 1 process noise of the x axis (the line
geometry's), 2 elevation, 3 delay, 4 Doppler (the line's), 5, 6 process noise of the y axis,
7 azimuth. Slot 0: 0, 1 prior error of the x axis, 5, 6 of the y axis.

Carried state ``S`` (indices ``Q_*``) and output row (indices ``PF_*`` of the declared
schema :data:`uavisac.simulation.schema.PLANE_TRACE`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.plane import plane_pcrb_blocks, plane_prior_blocks
from uavisac.design.step import plane_context, plane_design
from uavisac.estimation.ekf_plane import (
    PLANE_UPDATE_ITERATIONS,
    PlaneEstimate,
    plane_ekf_predict,
    plane_iekf_update_info,
)
from uavisac.model.communication import rate_from_distance
from uavisac.model.plane import plane_measurement, plane_noise_variances, wrap_angle_scalar
from uavisac.simulation.random import standard_normal
from uavisac.simulation.schema import PLANE_TRACE
from uavisac.sym4 import Sym4, sym4_inverse, sym4_quadform

# ----------------------------------------------------------------------------- carried state
(Q_OBJ_X, Q_OBJ_Y, Q_OBJ_VX, Q_OBJ_VY, Q_UAV_X, Q_UAV_Y, Q_UAV_VX, Q_UAV_VY, Q_UAV_H,
 Q_X, Q_Y, Q_VX, Q_VY, Q_M, Q_PREV_X, Q_PREV_Y, Q_POLICY) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9,
                                                             10, 11, 12, 13, 23, 24, 25)
#: Length of the carried state without the policy's (the covariance takes the 10 entries
#: from Q_M); the policy's own state (its ``state_length`` floats) follows from Q_POLICY.
NP_STATE = Q_POLICY

_i = PLANE_TRACE.index
PF_SLOT, PF_TIME, PF_ALT = _i("slot"), _i("time_s"), _i("altitude_m")
PF_UAV_X, PF_UAV_Y, PF_UAV_VX, PF_UAV_VY, PF_UAV_VZ = (
    _i("uav_x_m"), _i("uav_y_m"), _i("uav_vx_mps"), _i("uav_vy_mps"), _i("uav_vz_mps"))
PF_OBJ_X, PF_OBJ_Y, PF_OBJ_VX, PF_OBJ_VY = (
    _i("object_x_m"), _i("object_y_m"), _i("object_vx_mps"), _i("object_vy_mps"))
PF_REL_X, PF_REL_Y, PF_REL_VX, PF_REL_VY = (
    _i("rel_x_m"), _i("rel_y_m"), _i("rel_vx_mps"), _i("rel_vy_mps"))
PF_ELEV = _i("elev_rad")
PF_DES_X, PF_DES_Y, PF_DES_H = _i("design_x_m"), _i("design_y_m"), _i("design_altitude_m")
PF_PRED_X, PF_PRED_Y, PF_PRED_VX, PF_PRED_VY = (
    _i("pred_x_m"), _i("pred_y_m"), _i("pred_vx_mps"), _i("pred_vy_mps"))
PF_MEAS_ELEV, PF_MEAS_AZIM, PF_MEAS_DELAY, PF_MEAS_DOPP = (
    _i("meas_elev_rad"), _i("meas_azim_rad"), _i("meas_delay_s"), _i("meas_doppler_hz"))
PF_EST_X, PF_EST_Y, PF_EST_VX, PF_EST_VY = (
    _i("est_x_m"), _i("est_y_m"), _i("est_vx_mps"), _i("est_vy_mps"))
PF_COV = _i("cov_x_x")  # the 10 covariance columns follow in Sym4 order
PF_TR_MP = _i("trace_Mp")
PF_PCRB_POS_PRED, PF_PCRB_VEL_PRED, PF_PCRB_W_PRED = (
    _i("pcrb_pos_pred"), _i("pcrb_vel_pred"), _i("pcrb_weighted_pred"))
PF_PCRB_POS_ACT, PF_PCRB_VEL_ACT, PF_PCRB_W_ACT = (
    _i("pcrb_pos_actual"), _i("pcrb_vel_actual"), _i("pcrb_weighted_actual"))
PF_RATE, PF_QOS_OK, PF_ITERS, PF_NEES, PF_PROJECTED = (
    _i("rate_bps_hz"), _i("qos_ok"), _i("design_iters"), _i("nees"), _i("projected"))
NP_FIELDS = len(PLANE_TRACE)
assert PLANE_TRACE.names[PF_COV + 9] == "cov_vy_vy"
del _i


class PlanePlan(NamedTuple):
    """Steps 1–3 of a plane slot (:func:`plane_plan_slot`)."""

    design_x_m: float
    design_y_m: float
    altitude_m: float
    iterations: int
    qos_ok: bool
    projected: bool
    uav_vx_mps: float
    uav_vy_mps: float
    uav_vz_mps: float
    pred: PlaneEstimate
    prior_info: Sym4


@jitable(inline="always")
def load_cov(S):
    """The covariance carried in ``S`` (10 entries from Q_M) as a Sym4."""
    return Sym4(S[Q_M], S[Q_M + 1], S[Q_M + 2], S[Q_M + 3], S[Q_M + 4], S[Q_M + 5],
                S[Q_M + 6], S[Q_M + 7], S[Q_M + 8], S[Q_M + 9])


@jitable(inline="always")
def _store_sym4(arr, i0, m):
    arr[i0] = m.m00
    arr[i0 + 1] = m.m01
    arr[i0 + 2] = m.m02
    arr[i0 + 3] = m.m03
    arr[i0 + 4] = m.m11
    arr[i0 + 5] = m.m12
    arr[i0 + 6] = m.m13
    arr[i0 + 7] = m.m22
    arr[i0 + 8] = m.m23
    arr[i0 + 9] = m.m33


@jitable
def nees_4d(ex, ey, evx, evy, cov):
    """Normalised estimation error squared eᵀ M⁻¹ e of the 4-D error e."""
    return sym4_quadform(sym4_inverse(cov), ex, ey, evx, evy)


@jitable
def init_plane_trial(S, out, tkey, init, k):
    """Slot 0 of a plane trial: the initial truth and the prior.

    Parameters
    ----------
    S : ndarray, shape (>= NP_STATE,)
        Carried state, written.
    out : ndarray, shape (>= NP_FIELDS,)
        Output row of slot 0, written.
    tkey : uint64
        The trial's random key.
    init : ndarray
        (obj x, y, v_x, v_y, UAV x, y, v_x, v_y, p0_11, p0_12, p0_22): initial truth and
        the prior MSE of each axis (the axes independent), m and m/s.
    k : ModelConstants

    The prior mean is the true initial relative state plus an error drawn from N(0, P_0).
    """
    p11 = init[8]
    p12 = init[9]
    p22 = init[10]
    l11 = np.sqrt(p11)
    l21 = p12 / l11
    l22 = np.sqrt(p22 - l21 * l21)
    z0 = standard_normal(tkey, 0, 0)
    z1 = standard_normal(tkey, 0, 1)
    z5 = standard_normal(tkey, 0, 5)
    z6 = standard_normal(tkey, 0, 6)
    x = init[0] - init[4]
    y = init[1] - init[5]
    vx = init[2] - init[6]
    vy = init[3] - init[7]
    for i in range(8):
        S[i] = init[i]
    h = k.altitude_m
    S[Q_UAV_H] = h
    S[Q_X] = x + l11 * z0
    S[Q_VX] = vx + l21 * z0 + l22 * z1
    S[Q_Y] = y + l11 * z5
    S[Q_VY] = vy + l21 * z5 + l22 * z6
    cov = Sym4(p11, 0.0, p12, 0.0, p11, 0.0, p12, p22, 0.0, p22)
    _store_sym4(S, Q_M, cov)
    S[Q_PREV_X] = np.nan
    S[Q_PREV_Y] = np.nan
    S[Q_POLICY:] = np.nan
    out[:] = np.nan
    out[PF_SLOT] = 0.0
    out[PF_TIME] = 0.0
    out[PF_ALT] = h
    out[PF_UAV_X] = init[4]
    out[PF_UAV_Y] = init[5]
    out[PF_UAV_VX] = init[6]
    out[PF_UAV_VY] = init[7]
    out[PF_UAV_VZ] = 0.0
    out[PF_OBJ_X] = init[0]
    out[PF_OBJ_Y] = init[1]
    out[PF_OBJ_VX] = init[2]
    out[PF_OBJ_VY] = init[3]
    out[PF_REL_X] = x
    out[PF_REL_Y] = y
    out[PF_REL_VX] = vx
    out[PF_REL_VY] = vy
    out[PF_ELEV] = np.arctan2(h, np.sqrt(x * x + y * y))
    out[PF_EST_X] = S[Q_X]
    out[PF_EST_Y] = S[Q_Y]
    out[PF_EST_VX] = S[Q_VX]
    out[PF_EST_VY] = S[Q_VY]
    _store_sym4(out, PF_COV, cov)
    out[PF_RATE] = rate_from_distance(x * x + y * y + h * h, k)
    out[PF_QOS_OK] = 1.0
    out[PF_ITERS] = 0.0
    out[PF_NEES] = nees_4d(S[Q_X] - x, S[Q_Y] - y, S[Q_VX] - vx, S[Q_VY] - vy, cov)


@jitable
def plane_plan_slot(n, est, uav_vx_old, uav_vy_old, h_old, prev_x, prev_y, policy, alpha,
                    x_star, options, k, state, work):
    """Steps 1–3 of a plane slot: prediction, design by the policy, fly.

    Shared by :func:`plane_closed_loop_slot` and the real-time tracker.

    Parameters
    ----------
    n : int
        Slot index (>= 1).
    est : PlaneEstimate
        Posterior of the previous slot.
    uav_vx_old, uav_vy_old : float
        The UAV's horizontal velocity in the previous slot, m/s.
    h_old : float
        The UAV's altitude in the previous slot, m.
    prev_x, prev_y : float
        The previous design (``ctx.prev_x``; NaN for none), m.
    policy : kernel
        The policy kernel (``design.step.policy_kernel``).
    alpha, x_star : float
        Weight α and the SP1 optimum x* (m) of the context.
    options : tuple
        The policy's options.
    k : ModelConstants
    state : ndarray
        The policy's carried state (updated in place by the policy).
    work : ndarray or tuple of ndarray
        The policy's scratch memory.

    Returns
    -------
    PlanePlan
        The design, the UAV's motion of slot n (position increments are
        ``uav_v*_mps · slot_s``), the prediction with this control and M_p⁻¹.
    """
    dt = k.slot_s
    # 1. prediction with the UAV keeping its velocity; M_p does not depend on the control
    keep = plane_ekf_predict(est, 0.0, 0.0, 0.0, 0.0, k)
    info = sym4_inverse(keep.cov)
    eta_x = keep.x_m + uav_vx_old * dt
    eta_y = keep.y_m + uav_vy_old * dt
    # 2. design
    ctx = plane_context(n, eta_x, eta_y, est.x_m, est.y_m, est.vx_mps, est.vy_mps, h_old, info,
                        prev_x, prev_y, alpha, x_star, options, k)
    d = plane_design(policy, ctx, state, work)
    # 3. fly
    uvx = (eta_x - d.x_m) / dt
    uvy = (eta_y - d.y_m) / dt
    uvz = (d.altitude_m - h_old) / dt
    dvx = uvx - uav_vx_old
    dvy = uvy - uav_vy_old
    pred = plane_ekf_predict(est, dvx * dt, dvx, dvy * dt, dvy, k)
    return PlanePlan(d.x_m, d.y_m, d.altitude_m, d.iterations, d.qos_ok, d.projected, uvx, uvy,
                     uvz, pred, info)


@jitable
def plane_truth_step(px, py, vx, vy, truth, lq11, lq21, lq22, tkey, n, dt):
    """The object's motion over one slot: CV (turn rate 0) or a coordinated turn, plus the
    CV process noise on each axis (draws 0, 1 for x and 5, 6 for y); with
    ``truth.decay`` < 1 the velocity's deviation from (mean_vx, mean_vy) shrinks by it
    first (bounded speed; ``simulation.setup.TruthModel``).

    Returns (x, y, v_x, v_y) of slot n.
    """
    turn_rad_s = truth.turn_rad_s
    z0 = standard_normal(tkey, n, 0)
    z1 = standard_normal(tkey, n, 1)
    z5 = standard_normal(tkey, n, 5)
    z6 = standard_normal(tkey, n, 6)
    if turn_rad_s == 0.0:
        nx = px + dt * vx
        ny = py + dt * vy
        nvx = vx
        nvy = vy
    else:
        a = turn_rad_s * dt
        s = np.sin(a)
        c = np.cos(a)
        nx = px + (s * vx - (1.0 - c) * vy) / turn_rad_s
        ny = py + ((1.0 - c) * vx + s * vy) / turn_rad_s
        nvx = c * vx - s * vy
        nvy = s * vx + c * vy
    if truth.decay != 1.0:
        nvx = truth.mean_vx_mps + truth.decay * (nvx - truth.mean_vx_mps)
        nvy = truth.mean_vy_mps + truth.decay * (nvy - truth.mean_vy_mps)
    return (nx + lq11 * z0, ny + lq11 * z5, nvx + lq21 * z0 + lq22 * z1,
            nvy + lq21 * z5 + lq22 * z6)


@jitable
def plane_closed_loop_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22,
                           truth, k, path_x, path_y, path_vx, path_vy, work):
    """Advance one plane trial by slot ``n`` >= 1 (design, fly, truth, measure, EKF, bounds).

    Parameters
    ----------
    S : ndarray, shape (>= NP_STATE,)
        Carried state, updated in place.
    out : ndarray, shape (>= NP_FIELDS,)
        The slot's output row (columns of ``PLANE_TRACE``), written.
    tkey : uint64
    n : int
    policy : kernel
        The policy kernel (``design.step.policy_kernel``).
    alpha, x_star : float
    options : tuple
        The policy's options.
    lq11, lq21, lq22 : float
        Cholesky factor of Q_s (per axis).
    truth : TruthModel
        Constants of the truth model (``simulation.setup.TruthModel``: turn rate, mean
        reversion).
    k : ModelConstants
    path_x, path_y, path_vx, path_vy : float
        The object's given state at slot n, or NaN to move it by the truth model.
    work : ndarray or tuple of ndarray
        The policy's scratch memory.
    """
    dt = k.slot_s
    est = PlaneEstimate(S[Q_X], S[Q_Y], S[Q_VX], S[Q_VY], load_cov(S))
    h_old = S[Q_UAV_H]
    # 1.-3. prediction, design, fly
    pl = plane_plan_slot(n, est, S[Q_UAV_VX], S[Q_UAV_VY], h_old, S[Q_PREV_X], S[Q_PREV_Y],
                         policy, alpha, x_star, options, k, S[Q_POLICY:], work)
    ux = S[Q_UAV_X] + pl.uav_vx_mps * dt
    uy = S[Q_UAV_Y] + pl.uav_vy_mps * dt
    h = pl.altitude_m
    vz = pl.uav_vz_mps
    # 4. truth
    if path_x == path_x:
        ox = path_x
        oy = path_y
        ovx = path_vx
        ovy = path_vy
    else:
        ox, oy, ovx, ovy = plane_truth_step(S[Q_OBJ_X], S[Q_OBJ_Y], S[Q_OBJ_VX], S[Q_OBJ_VY],
                                            truth, lq11, lq21, lq22, tkey, n, dt)
    x = ox - ux
    y = oy - uy
    vx = ovx - pl.uav_vx_mps
    vy = ovy - pl.uav_vy_mps
    # 5. measure at the true state with the true noise variances
    he, ha, hd, hm = plane_measurement(x, y, vx, vy, h, vz, k)
    se, sa, sd, sm = plane_noise_variances(x, y, h, k)
    y_e = he + np.sqrt(se) * standard_normal(tkey, n, 2)
    y_d = hd + np.sqrt(sd) * standard_normal(tkey, n, 3)
    y_m = hm + np.sqrt(sm) * standard_normal(tkey, n, 4)
    y_a = wrap_angle_scalar(ha + np.sqrt(sa) * standard_normal(tkey, n, 7))
    # 6. EKF update at the prediction
    pred = pl.pred
    post = plane_iekf_update_info(pred, pl.prior_info, y_e, y_a, y_d, y_m, h, vz,
                                  PLANE_UPDATE_ITERATIONS, k)
    # 7. bounds
    blocks = plane_prior_blocks(h, pl.prior_info, k)
    pp, pv = plane_pcrb_blocks(pred.x_m, pred.y_m, pred.vx_mps, pred.vy_mps, h * vz, blocks)
    ap, av = plane_pcrb_blocks(x, y, vx, vy, h * vz, blocks)

    S[Q_OBJ_X] = ox
    S[Q_OBJ_Y] = oy
    S[Q_OBJ_VX] = ovx
    S[Q_OBJ_VY] = ovy
    S[Q_UAV_X] = ux
    S[Q_UAV_Y] = uy
    S[Q_UAV_VX] = pl.uav_vx_mps
    S[Q_UAV_VY] = pl.uav_vy_mps
    S[Q_UAV_H] = h
    S[Q_X] = post.x_m
    S[Q_Y] = post.y_m
    S[Q_VX] = post.vx_mps
    S[Q_VY] = post.vy_mps
    _store_sym4(S, Q_M, post.cov)
    S[Q_PREV_X] = pl.design_x_m
    S[Q_PREV_Y] = pl.design_y_m

    out[PF_SLOT] = n
    out[PF_TIME] = n * dt
    out[PF_ALT] = h
    out[PF_UAV_X] = ux
    out[PF_UAV_Y] = uy
    out[PF_UAV_VX] = pl.uav_vx_mps
    out[PF_UAV_VY] = pl.uav_vy_mps
    out[PF_UAV_VZ] = vz
    out[PF_OBJ_X] = ox
    out[PF_OBJ_Y] = oy
    out[PF_OBJ_VX] = ovx
    out[PF_OBJ_VY] = ovy
    out[PF_REL_X] = x
    out[PF_REL_Y] = y
    out[PF_REL_VX] = vx
    out[PF_REL_VY] = vy
    out[PF_ELEV] = he
    out[PF_DES_X] = pl.design_x_m
    out[PF_DES_Y] = pl.design_y_m
    out[PF_DES_H] = h
    out[PF_PRED_X] = pred.x_m
    out[PF_PRED_Y] = pred.y_m
    out[PF_PRED_VX] = pred.vx_mps
    out[PF_PRED_VY] = pred.vy_mps
    out[PF_MEAS_ELEV] = y_e
    out[PF_MEAS_AZIM] = y_a
    out[PF_MEAS_DELAY] = y_d
    out[PF_MEAS_DOPP] = y_m
    out[PF_EST_X] = post.x_m
    out[PF_EST_Y] = post.y_m
    out[PF_EST_VX] = post.vx_mps
    out[PF_EST_VY] = post.vy_mps
    _store_sym4(out, PF_COV, post.cov)
    mp = pred.cov
    out[PF_TR_MP] = mp.m00 + mp.m11 + mp.m22 + mp.m33
    out[PF_PCRB_POS_PRED] = pp
    out[PF_PCRB_VEL_PRED] = pv
    out[PF_PCRB_W_PRED] = alpha * pp + (1.0 - alpha) * pv
    out[PF_PCRB_POS_ACT] = ap
    out[PF_PCRB_VEL_ACT] = av
    out[PF_PCRB_W_ACT] = alpha * ap + (1.0 - alpha) * av
    out[PF_RATE] = rate_from_distance(x * x + y * y + h * h, k)
    out[PF_QOS_OK] = 1.0 if pl.qos_ok else 0.0
    out[PF_ITERS] = pl.iterations
    out[PF_NEES] = nees_4d(post.x_m - x, post.y_m - y, post.vx_mps - vx, post.vy_mps - vy,
                           post.cov)
    out[PF_PROJECTED] = 1.0 if pl.projected else 0.0


__all__ = ["NP_FIELDS", "NP_STATE", "PlanePlan", "init_plane_trial", "nees_4d",
           "plane_closed_loop_slot", "plane_plan_slot", "plane_truth_step"]
