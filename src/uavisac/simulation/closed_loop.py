"""One slot of the closed loop (paper Sec. II-A, II-C, III-A), shared by every simulator.

The single-trial simulator calls these kernels from Python; the Monte Carlo engine compiles
the very same kernels into its numba loops. A trial's carried state lives in a float array
``S`` (indices ``S_*``), one slot's outputs in a float row ``out`` (indices ``F_*``, names in
:data:`TRACE_FIELDS`).

Slot n (see ``docs/architecture.md``):

1. prediction M_p = G M Gᵀ + Q_s and prior information M_p⁻¹; η = x̂ + v̂ΔT + v_{A,n−1}ΔT;
2. design x̆_n by the policy (a policy kernel of ``design.step.policy_kernel`` called with
   the slot's ``design.context.LineContext``), projected onto the feasible interval of
   (P1.k a), (P1.k b) (``design.step.line_design``); v̆_n = (x̆_n − x̂_{n−1})/ΔT;
3. fly: v_{A,n} = (η − x̆_n)/ΔT, x_{A,n} = x_{A,n−1} + v_{A,n}ΔT;
4. truth: the object moves by the CV model with process noise (or along a given trajectory);
5. measure at the true relative state with the true noise variances (eq. ``measuresigma``);
6. EKF update at the predicted state (eq. ``predMeaNoiVar``), iterated once more
   (``UPDATE_ITERATIONS``);
7. bounds: predicted PCRBs at (x̆, v̆) and actual PCRBs at the true state, same M_p⁻¹.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.pcrb import measurement_crb, predicted_pcrb
from uavisac.design.step import line_context, line_design
from uavisac.estimation.ekf import UPDATE_ITERATIONS, ekf_predict, iekf_update, inverse_2x2
from uavisac.model.communication import rate_bps_hz
from uavisac.model.radar import measurement, noise_variances
from uavisac.simulation.random import standard_normal
from uavisac.simulation.schema import LINE_TRACE

# ----------------------------------------------------------------------------- carried state
(S_OBJ_POS, S_OBJ_VEL, S_UAV_POS, S_UAV_VEL, S_XHAT, S_VHAT, S_M11, S_M12, S_M22,
 S_POLICY) = range(10)
#: Length of the carried state without the policy's: the policy's own state (its declared
#: ``state_length`` floats, e.g. the receding-horizon plan) follows from S_POLICY.
N_STATE = S_POLICY

#: Columns of one slot's output row (the trace columns of ``uavisac simulate``), declared in
#: :data:`uavisac.simulation.schema.LINE_TRACE`.
TRACE_FIELDS = LINE_TRACE.names
(F_SLOT, F_TIME, F_OBJ_POS, F_OBJ_VEL, F_UAV_POS, F_UAV_VEL, F_REL_POS, F_REL_VEL, F_ELEV,
 F_DESIGN, F_PRED_POS, F_PRED_VEL, F_MEAS_ELEV, F_MEAS_DELAY, F_MEAS_DOPPLER,
 F_EST_POS, F_EST_VEL, F_COV11, F_COV12, F_COV22, F_TR_MP, F_TR_MM,
 F_PCRB_POS_PRED, F_PCRB_VEL_PRED, F_PCRB_W_PRED,
 F_PCRB_POS_ACT, F_PCRB_VEL_ACT, F_PCRB_W_ACT,
 F_RATE, F_QOS_OK, F_ITERS, F_NEES, F_PROJECTED) = range(33)
N_FIELDS = 33
assert len(TRACE_FIELDS) == N_FIELDS
assert TRACE_FIELDS[F_COV11] == "cov_pos_pos" and TRACE_FIELDS[F_NEES] == "nees"
assert TRACE_FIELDS[F_PROJECTED] == "projected"


class LinePlan(NamedTuple):
    """Steps 1-3 of a line slot (:func:`plan_slot`).

    Attributes
    ----------
    x_design : float
        Designed relative position x̆_n, m.
    iterations : int
        The policy's iterations.
    qos_ok : bool
        False when the QoS region was out of reach (E11).
    projected : bool
        Whether the policy's design was projected onto the feasible interval.
    uav_pos, uav_vel : float
        The UAV's position (m) and velocity (m/s) at slot n (the waypoint).
    xp, vp, p11, p12, p22 : float
        Predicted state and M_p with the control input of the designed motion.
    r11, r12, r22 : float
        Prior information M_p⁻¹.
    """

    x_design: float
    iterations: int
    qos_ok: bool
    projected: bool
    uav_pos: float
    uav_vel: float
    xp: float
    vp: float
    p11: float
    p12: float
    p22: float
    r11: float
    r12: float
    r22: float


@jitable
def nees_2d(ex, ev, m11, m12, m22):
    """Normalised estimation error squared eᵀ M⁻¹ e of a 2-D error e = (ex, ev)."""
    det = m11 * m22 - m12 * m12
    return (m22 * ex * ex - 2.0 * m12 * ex * ev + m11 * ev * ev) / det


@jitable
def init_trial(S, out, tkey, obj_pos, obj_vel, uav_pos, uav_vel, p0_11, p0_12, p0_22, k):
    """Slot 0: the initial truth and the prior.

    The prior mean is the true initial relative state plus an error drawn from N(0, P_0)
    (draws 0, 1 of slot 0), so that the filter is consistent from the start.

    Parameters
    ----------
    S : ndarray, shape (N_STATE,)
        Carried state, written.
    out : ndarray, shape (N_FIELDS,)
        Output row of slot 0, written.
    tkey : uint64
        The trial's random key (``simulation.random.trial_key``).
    obj_pos, obj_vel, uav_pos, uav_vel : float
        Initial truth, m and m/s.
    p0_11, p0_12, p0_22 : float
        Prior MSE matrix P_0 (must be positive definite).
    k : ModelConstants
    """
    l11 = np.sqrt(p0_11)
    l21 = p0_12 / l11
    l22 = np.sqrt(p0_22 - l21 * l21)
    z0 = standard_normal(tkey, 0, 0)
    z1 = standard_normal(tkey, 0, 1)
    x = obj_pos - uav_pos
    v = obj_vel - uav_vel
    S[S_OBJ_POS] = obj_pos
    S[S_OBJ_VEL] = obj_vel
    S[S_UAV_POS] = uav_pos
    S[S_UAV_VEL] = uav_vel
    S[S_XHAT] = x + l11 * z0
    S[S_VHAT] = v + l21 * z0 + l22 * z1
    S[S_M11] = p0_11
    S[S_M12] = p0_12
    S[S_M22] = p0_22
    S[S_POLICY:] = np.nan
    out[:] = np.nan
    out[F_SLOT] = 0.0
    out[F_TIME] = 0.0
    out[F_OBJ_POS] = obj_pos
    out[F_OBJ_VEL] = obj_vel
    out[F_UAV_POS] = uav_pos
    out[F_UAV_VEL] = uav_vel
    out[F_REL_POS] = x
    out[F_REL_VEL] = v
    out[F_ELEV] = np.arctan2(k.altitude_m, x)
    out[F_EST_POS] = S[S_XHAT]
    out[F_EST_VEL] = S[S_VHAT]
    out[F_COV11] = p0_11
    out[F_COV12] = p0_12
    out[F_COV22] = p0_22
    out[F_RATE] = rate_bps_hz(x, k)
    out[F_QOS_OK] = 1.0
    out[F_ITERS] = 0.0
    out[F_NEES] = nees_2d(S[S_XHAT] - x, S[S_VHAT] - v, p0_11, p0_12, p0_22)


@jitable
def plan_slot(n, xhat, vhat, m11, m12, m22, uav_pos_old, uav_vel_old, policy, alpha, x_star,
              options, k, state, work):
    """Steps 1-3 of a slot: prediction, design by the policy, fly (no truth, no measurement).

    Shared by :func:`closed_loop_slot` and the real-time tracker (``engine.realtime``).

    Parameters
    ----------
    n : int
        Slot index (>= 1).
    xhat, vhat, m11, m12, m22 : float
        Posterior estimate and MSE matrix of the previous slot.
    uav_pos_old, uav_vel_old : float
        UAV position and velocity of the previous slot.
    policy : kernel
        The policy kernel (``design.step.policy_kernel``).
    alpha, x_star : float
        Weight α and the SP1 optimum x* (m) of the context.
    options : tuple
        The policy's options (``ctx.options``).
    k : ModelConstants
    state : ndarray
        The policy's carried state (updated in place by the policy).
    work : ndarray or tuple of ndarray
        The policy's scratch memory.

    Returns
    -------
    LinePlan
    """
    dt = k.slot_s
    # 1. prediction with the UAV keeping its velocity; M_p does not depend on the control.
    x_keep, _, p11, p12, p22 = ekf_predict(xhat, vhat, m11, m12, m22, 0.0, 0.0, k)
    r11, r12, r22 = inverse_2x2(p11, p12, p22)
    eta = x_keep + uav_vel_old * dt
    # 2. design
    ctx = line_context(n, eta, xhat, vhat, x_keep, r11, r12, r22, alpha, x_star, options, k)
    d = line_design(policy, ctx, state, work)
    xd = d.x_m
    # 3. fly
    uav_vel = (eta - xd) / dt
    uav_pos = uav_pos_old + uav_vel * dt
    dvel = uav_vel - uav_vel_old
    xp, vp, p11, p12, p22 = ekf_predict(xhat, vhat, m11, m12, m22, dvel * dt, dvel, k)
    return LinePlan(xd, d.iterations, d.qos_ok, d.projected, uav_pos, uav_vel, xp, vp, p11,
                    p12, p22, r11, r12, r22)


@jitable
def closed_loop_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, k,
                     traj_pos, traj_vel, truth, work):
    """Advance one trial by slot ``n`` >= 1 (design, fly, truth, measure, EKF, bounds).

    Parameters
    ----------
    S : ndarray, shape (N_STATE,)
        Carried state (truth and filter), updated in place.
    out : ndarray, shape (N_FIELDS,)
        The slot's output row, written.
    tkey : uint64
        The trial's random key.
    n : int
        Slot index (>= 1).
    policy : kernel
        The policy kernel (``design.step.policy_kernel`` of a registered policy).
    alpha : float
        Weight α of the position bound.
    x_star : float
        SP1 optimum x* >= 0, m (``ctx.x_star``).
    options : tuple
        The policy's options (``ctx.options``).
    lq11, lq21, lq22 : float
        Cholesky factor of Q_s.
    k : ModelConstants
    traj_pos, traj_vel : float
        The object's given position and velocity at slot n, or NaN to move it by the CV
        model with process noise.
    truth : TruthModel
        ``simulation.setup.TruthModel``: with ``decay`` < 1 the object's velocity deviation
        from ``mean_vx_mps`` shrinks by ``decay`` before the process noise is added (bounded
        speed); ``decay`` = 1 is the paper's CV model.
    work : ndarray or tuple of ndarray
        The policy's scratch memory (its ``work_length``).
    """
    dt = k.slot_s
    # 1.-3. prediction, design, fly
    pl = plan_slot(n, S[S_XHAT], S[S_VHAT], S[S_M11], S[S_M12], S[S_M22], S[S_UAV_POS],
                   S[S_UAV_VEL], policy, alpha, x_star, options, k, S[S_POLICY:], work)
    uav_pos = pl.uav_pos
    uav_vel = pl.uav_vel
    xp = pl.xp
    vp = pl.vp
    # 4. truth
    if traj_pos == traj_pos:
        obj_pos = traj_pos
        obj_vel = traj_vel
    else:
        z0 = standard_normal(tkey, n, 0)
        z1 = standard_normal(tkey, n, 1)
        obj_pos = S[S_OBJ_POS] + dt * S[S_OBJ_VEL] + lq11 * z0
        vel = S[S_OBJ_VEL]
        if truth.decay != 1.0:
            vel = truth.mean_vx_mps + truth.decay * (vel - truth.mean_vx_mps)
        obj_vel = vel + lq21 * z0 + lq22 * z1
    x = obj_pos - uav_pos
    v = obj_vel - uav_vel
    # 5. measure at the true state with the true noise variances
    h1, h2, h3 = measurement(x, v, k)
    s1, s2, s3 = noise_variances(x, k)
    y1 = h1 + np.sqrt(s1) * standard_normal(tkey, n, 2)
    y2 = h2 + np.sqrt(s2) * standard_normal(tkey, n, 3)
    y3 = h3 + np.sqrt(s3) * standard_normal(tkey, n, 4)
    # 6. EKF update at the predicted state
    xe, ve, m11, m12, m22 = iekf_update(xp, vp, pl.p11, pl.p12, pl.p22, y1, y2, y3,
                                        UPDATE_ITERATIONS, k)
    # 7. bounds
    pp, pv = predicted_pcrb(xp, vp, pl.r11, pl.r12, pl.r22, k)
    ap, av = predicted_pcrb(x, v, pl.r11, pl.r12, pl.r22, k)
    mm11, mm22 = measurement_crb(xp, vp, k)

    S[S_OBJ_POS] = obj_pos
    S[S_OBJ_VEL] = obj_vel
    S[S_UAV_POS] = uav_pos
    S[S_UAV_VEL] = uav_vel
    S[S_XHAT] = xe
    S[S_VHAT] = ve
    S[S_M11] = m11
    S[S_M12] = m12
    S[S_M22] = m22

    out[F_SLOT] = n
    out[F_TIME] = n * dt
    out[F_OBJ_POS] = obj_pos
    out[F_OBJ_VEL] = obj_vel
    out[F_UAV_POS] = uav_pos
    out[F_UAV_VEL] = uav_vel
    out[F_REL_POS] = x
    out[F_REL_VEL] = v
    out[F_ELEV] = h1
    out[F_DESIGN] = pl.x_design
    out[F_PRED_POS] = xp
    out[F_PRED_VEL] = vp
    out[F_MEAS_ELEV] = y1
    out[F_MEAS_DELAY] = y2
    out[F_MEAS_DOPPLER] = y3
    out[F_EST_POS] = xe
    out[F_EST_VEL] = ve
    out[F_COV11] = m11
    out[F_COV12] = m12
    out[F_COV22] = m22
    out[F_TR_MP] = pl.p11 + pl.p22
    out[F_TR_MM] = mm11 + mm22
    out[F_PCRB_POS_PRED] = pp
    out[F_PCRB_VEL_PRED] = pv
    out[F_PCRB_W_PRED] = alpha * pp + (1.0 - alpha) * pv
    out[F_PCRB_POS_ACT] = ap
    out[F_PCRB_VEL_ACT] = av
    out[F_PCRB_W_ACT] = alpha * ap + (1.0 - alpha) * av
    out[F_RATE] = rate_bps_hz(x, k)
    out[F_QOS_OK] = 1.0 if pl.qos_ok else 0.0
    out[F_ITERS] = pl.iterations
    out[F_NEES] = nees_2d(xe - x, ve - v, m11, m12, m22)
    out[F_PROJECTED] = 1.0 if pl.projected else 0.0
