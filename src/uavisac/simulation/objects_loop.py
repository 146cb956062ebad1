"""One slot of the closed loop with several objects (issue 18), shared by ``simulate`` and the
Monte Carlo engine through the geometry descriptor (``simulation.geometry``, ``"objects"``).

One UAV (the plane geometry's: altitude, climb and speed rules) tracks M objects (1..16),
each with its own truth (CV, coordinated turn or a given path), prior, EKF and bounds — the
plane's kernels (:mod:`uavisac.simulation.plane_loop`) per object. The UAV splits its power
over M ideal, mutually orthogonal beams: object k's measurement variances are the plane's
divided by its share β_k (``design.objects.power_constants``); β_k = 0: no measurement, its
track only predicts (posterior = prediction, bounds from the prior alone).

A slot n >= 1:

1. per object, the prediction M_p,k and η_k as in the plane (``plane_loop.plane_plan_slot``);
2. the design: the policy (``design.objects_policies``, an ObjectsContext) returns the
   served object's r̆_s, the altitude and the shares; projected by
   ``design.step.objects_design``; the UAV's displacement D = η_s − r̆_s (every r̆_k =
   η_k − D);
3. fly: v_{A,n} = D/ΔT (the plane's rule);
4. per object, as the plane's slot (its steps 4 to 7): truth, measurement with its beam's
   constants, iterated EKF update and bounds.

Random streams: object 0 draws exactly the plane geometry's numbers (key ``tkey``, the
plane's draw indices), so M = 1 is the plane geometry; object k >= 1 draws the same indices
from its own key ``trial_key(tkey, k)`` (``simulation.random``: a splitmix64 hash of the
trial's key and k), so adding an object never changes the others' numbers.

Carried state ``S``: a header (M, served, objective, the UAV's x, y, v_x, v_y, H, the
served object's previous design) and one block of :data:`OB` floats per object (truth, estimate,
covariance, weight, truth-model constants, share), the slot's scratch (the policy context's
arrays, ``X_*``: rewritten every slot, so that a slot allocates nothing); then the policy's
state. Output row: M,
objective code, then per object the plane trace's columns plus ``object``,
``power_share`` and ``weight`` (:data:`OBJECTS_TRACE`, wide; ``simulate`` writes it long).

The initial array (``RunSetup.init``, :func:`objects_init_array`): (M, served, objective,
UAV x, y, v_x, v_y) then per object (x, y, v_x, v_y, p0_11, p0_12, p0_22, weight, turn rate
rad/s, velocity decay).
"""

from __future__ import annotations

import math

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.plane import (
    plane_pcrb_blocks,
    plane_pcrb_from_information,
    plane_prior_blocks,
)
from uavisac.design.objects import MAX_OBJECTS, OBJECTIVES, power_constants, row_sym4
from uavisac.design.step import objects_context, objects_design
from uavisac.estimation.ekf_plane import (
    PLANE_UPDATE_ITERATIONS,
    PlaneEstimate,
    plane_ekf_predict,
    plane_iekf_update_info,
)
from uavisac.model.communication import rate_from_distance
from uavisac.model.motion import predict_state
from uavisac.model.plane import plane_measurement, plane_noise_variances, wrap_angle_scalar
from uavisac.params import ParameterError
from uavisac.simulation import plane_loop as pl
from uavisac.simulation.random import standard_normal, trial_key
from uavisac.simulation.schema import PLANE_TRACE, Schema
from uavisac.simulation.setup import TruthModel
from uavisac.sym4 import Sym4, sym4_inverse

# ----------------------------------------------------------------------------- layouts
(O_M, O_SERVED, O_OBJECTIVE, O_UAV_X, O_UAV_Y, O_UAV_VX, O_UAV_VY, O_UAV_H, O_PREV_X,
 O_PREV_Y) = range(10)
O_HEAD = 10
(B_OBJ_X, B_OBJ_Y, B_OBJ_VX, B_OBJ_VY, B_X, B_Y, B_VX, B_VY, B_M) = range(9)
B_W, B_TURN, B_DECAY, B_MVX, B_MVY, B_SHARE = 18, 19, 20, 21, 22, 23
#: Floats of one object's block of the carried state.
OB = 24
#: The slot's scratch in the carried state, after the objects' blocks (rewritten every slot,
#: so that a slot allocates nothing): per object (:data:`MAX_OBJECTS` each) η_x, η_y, the
#: weights, the shares, x̂, ŷ, v̂_x, v̂_y, then the prior informations (10 each): the
#: context's arrays (``design.context.ObjectsContext``); then the predicted covariances M_p
#: (10 each: the prediction with the slot's control has the same).
(X_ETA_X, X_ETA_Y, X_W, X_SHARES, X_XHAT, X_YHAT, X_VXHAT, X_VYHAT) = (
    O_HEAD + MAX_OBJECTS * (OB + q) for q in range(8))
X_INFO = O_HEAD + MAX_OBJECTS * (OB + 8)
X_MP = X_INFO + 10 * MAX_OBJECTS
#: Carried state before the policy's.
NO_STATE = X_MP + 10 * MAX_OBJECTS
#: Output row: header (M, objective), then per object the plane's row + 3.
R_HEAD = 2
NP = pl.NP_FIELDS
R_OBJECT, R_SHARE, R_WEIGHT = NP, NP + 1, NP + 2
NO_ROW = NP + 3
NO_FIELDS = R_HEAD + MAX_OBJECTS * NO_ROW
#: Initial array: header and per-object stride.
I_HEAD = 7
I_STRIDE = 10

#: The wide output row (the engine's traces): per object o the plane columns as ``o{o}_…``.
OBJECTS_TRACE = Schema("trace", (
    ("n_objects", "1"), ("objective", "1"),
    *((f"o{o}_{name}", unit) for o in range(MAX_OBJECTS)
      for name, unit in (*PLANE_TRACE.columns, ("object", "1"), ("power_share", "1"),
                         ("weight", "1"))),
))
assert len(OBJECTS_TRACE) == NO_FIELDS
#: Columns of the long-form trace (``simulate``'s trace.csv): the plane's plus these.
LONG_TRACE = Schema("trace", (*PLANE_TRACE.columns, ("object", "1"), ("power_share", "1")))


@jitable(inline="always")
def _object_key(tkey, i):
    """The random key of object i (module docstring)."""
    if i == 0:
        return tkey
    return trial_key(tkey, np.uint64(i))


@jitable
def objects_init(S, out, tkey, init, k):
    """Slot 0 of an objects trial: per object the plane's :func:`plane_loop.init_plane_trial`
    with its own key (``init``: :func:`objects_init_array`)."""
    m = int(init[0])
    S[:] = np.nan
    out[:] = np.nan
    S[O_M] = init[0]
    S[O_SERVED] = init[1]
    S[O_OBJECTIVE] = init[2]
    S[O_UAV_X] = init[3]
    S[O_UAV_Y] = init[4]
    S[O_UAV_VX] = init[5]
    S[O_UAV_VY] = init[6]
    S[O_UAV_H] = k.altitude_m
    out[0] = init[0]
    out[1] = init[2]
    # the plane's state and initial array of one object: in the scratch (no allocation)
    sp = S[X_INFO:X_INFO + pl.NP_STATE]
    ip = S[X_INFO + pl.NP_STATE:X_INFO + pl.NP_STATE + 11]
    for i in range(m):
        j = I_HEAD + i * I_STRIDE
        for q in range(4):
            ip[q] = init[j + q]
            ip[4 + q] = init[3 + q]
        ip[8] = init[j + 4]
        ip[9] = init[j + 5]
        ip[10] = init[j + 6]
        r = R_HEAD + i * NO_ROW
        pl.init_plane_trial(sp, out[r:r + NP], _object_key(tkey, i), ip, k)
        b = O_HEAD + i * OB
        for q in range(4):
            S[b + q] = sp[q]
            S[b + B_X + q] = sp[pl.Q_X + q]
        for q in range(10):
            S[b + B_M + q] = sp[pl.Q_M + q]
        S[b + B_W] = init[j + 7]
        S[b + B_TURN] = init[j + 8]
        S[b + B_DECAY] = init[j + 9]
        S[b + B_MVX] = init[j + 2]
        S[b + B_MVY] = init[j + 3]
        S[b + B_SHARE] = np.nan
        out[r + R_OBJECT] = i
        out[r + R_WEIGHT] = init[j + 7]
    S[X_INFO:X_INFO + pl.NP_STATE + 11] = np.nan


@jitable(inline="always")
def _load_est(S, b):
    return PlaneEstimate(S[b + B_X], S[b + B_Y], S[b + B_VX], S[b + B_VY],
                         Sym4(S[b + B_M], S[b + B_M + 1], S[b + B_M + 2], S[b + B_M + 3],
                              S[b + B_M + 4], S[b + B_M + 5], S[b + B_M + 6], S[b + B_M + 7],
                              S[b + B_M + 8], S[b + B_M + 9]))


@jitable(inline="always")
def load_estimate(A, i0):
    """The plane estimate stored as 14 consecutive floats of ``A`` from ``i0`` (x, y, v_x,
    v_y, then the covariance's upper triangle): an object's posterior in the carried state
    (at ``O_HEAD + i OB + B_X``) and in the real-time tracker's state."""
    return PlaneEstimate(A[i0], A[i0 + 1], A[i0 + 2], A[i0 + 3],
                         Sym4(A[i0 + 4], A[i0 + 5], A[i0 + 6], A[i0 + 7], A[i0 + 8],
                              A[i0 + 9], A[i0 + 10], A[i0 + 11], A[i0 + 12], A[i0 + 13]))


@jitable(inline="always")
def objects_plan_design(n, m, served, objective, E, e0, stride, weights, uvx_old, uvy_old,
                        h_old, prev_x, prev_y, policy, alpha, x_star, options, k, pstate, work,
                        eta_x, eta_y, infos, shares):
    """Steps 1 and 2 of an objects slot (module docstring): per object the prediction with
    the UAV keeping its velocity (M_p,k^-1 into ``infos[k]``, η_k into ``eta_x``, ``eta_y``)
    and the design by the policy (the shares into ``shares``).

    Object k's posterior is :func:`load_estimate` ``(E, e0 + k stride)``; ``weights``,
    ``uvx_old``, ``uvy_old`` (m/s), ``h_old`` (m) and the previous design ``prev_x``,
    ``prev_y`` (m) as carried. Returns the projected ``Design``. Shared by
    :func:`objects_slot` (through :func:`_plan_design`, with its scratch) and the real-time
    tracker (``simulation.tracking``)."""
    est = np.empty((4, m))
    return _plan_design(n, m, served, objective, E, e0, stride, weights, uvx_old, uvy_old,
                        h_old, prev_x, prev_y, policy, alpha, x_star, options, k, pstate, work,
                        eta_x, eta_y, infos, shares, est[0], est[1], est[2], est[3],
                        np.empty((m, 10)))


@jitable(inline="always")
def _plan_design(n, m, served, objective, E, e0, stride, weights, uvx_old, uvy_old, h_old,
                 prev_x, prev_y, policy, alpha, x_star, options, k, pstate, work, eta_x, eta_y,
                 infos, shares, xhat, yhat, vxhat, vyhat, mps):
    """:func:`objects_plan_design` with the context's arrays of the estimates (x̂, ŷ, v̂_x,
    v̂_y: shape (>= M,), written) given, and ``mps`` (shape (>= M, 10)) receiving each
    object's M_p (the prediction's covariance, whatever the control)."""
    dt = k.slot_s
    for i in range(m):
        est = load_estimate(E, e0 + i * stride)
        keep = plane_ekf_predict(est, 0.0, 0.0, 0.0, 0.0, k)
        info = sym4_inverse(keep.cov)
        pl._store_sym4(infos[i], 0, info)
        pl._store_sym4(mps[i], 0, keep.cov)
        eta_x[i] = keep.x_m + uvx_old * dt
        eta_y[i] = keep.y_m + uvy_old * dt
        xhat[i] = est.x_m
        yhat[i] = est.y_m
        vxhat[i] = est.vx_mps
        vyhat[i] = est.vy_mps
    ctx = objects_context(n, m, served, objective, weights, eta_x, eta_y, xhat, yhat, vxhat,
                          vyhat, h_old, infos, prev_x, prev_y, alpha, x_star, shares, options,
                          k)
    return objects_design(policy, ctx, pstate, work)


@jitable(inline="always")
def objects_fly(eta_x_s, eta_y_s, d, uvx_old, uvy_old, h_old, dt):
    """Step 3: the UAV's velocity (v_x, v_y, v_z) m/s for the slot from the served object's
    η_s and design ``d`` and the change (Δv_x, Δv_y) from the carried velocity."""
    uvx = (eta_x_s - d.x_m) / dt
    uvy = (eta_y_s - d.y_m) / dt
    uvz = (d.altitude_m - h_old) / dt
    return uvx, uvy, uvz, uvx - uvx_old, uvy - uvy_old


@jitable(inline="always")
def objects_predict_object(est, dvx, dvy, k):
    """Object k's prediction with the slot's control (the UAV's velocity change Δv, m/s)."""
    dt = k.slot_s
    return plane_ekf_predict(est, dvx * dt, dvx, dvy * dt, dvy, k)


@jitable(inline="always")
def _predict_mean(est, dvx, dvy, cov, k):
    """:func:`objects_predict_object` with its covariance M_p given (``cov``: it does not
    depend on the control; :func:`_plan_design` stored it)."""
    dt = k.slot_s
    xp, vxp = predict_state(est.x_m, est.vx_mps, dvx * dt, dvx, k)
    yp, vyp = predict_state(est.y_m, est.vy_mps, dvy * dt, dvy, k)
    return PlaneEstimate(xp, yp, vxp, vyp, cov)


@jitable(inline="always")
def objects_update_object(pred, prior_info, beta, y_e, y_a, y_d, y_m, h, vz, k):
    """Step 6 for one object: the iterated EKF update at the prediction with the constants
    of its beam (share ``beta``; NaN components: missing); ``beta`` = 0: no measurement,
    the posterior is the prediction."""
    if beta > 0.0:
        return _update_beam(pred, prior_info, y_e, y_a, y_d, y_m, h, vz,
                            power_constants(k, beta))
    return pred


@jitable(inline="always")
def _update_beam(pred, prior_info, y_e, y_a, y_d, y_m, h, vz, kb):
    """:func:`objects_update_object` of a measured object with its beam's constants ``kb``
    (``power_constants(k, beta)``, beta > 0)."""
    return plane_iekf_update_info(pred, prior_info, y_e, y_a, y_d, y_m, h, vz,
                                  PLANE_UPDATE_ITERATIONS, kb)


@jitable(inline="always")
def objects_predicted_pcrb(pred, prior_info, beta, h, vz, k):
    """Object k's predicted PCRBs (position, velocity traces) at its prediction with the
    constants of its beam (step 7's ``pcrb_*_pred``; ``beta`` = 0: the prior alone)."""
    if beta > 0.0:
        blocks = plane_prior_blocks(h, prior_info, power_constants(k, beta))
        return plane_pcrb_blocks(pred.x_m, pred.y_m, pred.vx_mps, pred.vy_mps, h * vz,
                                 blocks)
    z = Sym4(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return plane_pcrb_from_information(prior_info, z)


@jitable
def objects_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth, k,
                 path, work):
    """Advance an objects trial by slot ``n`` >= 1 (module docstring); the geometry's
    uniform slot signature (``truth`` is unused: each object's truth model is in ``S``;
    ``path``: (slots + 1, 4 M), object k's given path in columns 4k..4k + 3)."""
    m = int(S[O_M])
    served = int(S[O_SERVED])
    objective = int(S[O_OBJECTIVE])
    dt = k.slot_s
    uvx_old = S[O_UAV_VX]
    uvy_old = S[O_UAV_VY]
    h_old = S[O_UAV_H]
    # the context's arrays: views of the scratch in S (no allocation)
    eta_x = S[X_ETA_X:X_ETA_X + m]
    eta_y = S[X_ETA_Y:X_ETA_Y + m]
    weights = S[X_W:X_W + m]
    shares = S[X_SHARES:X_SHARES + m]
    infos = S[X_INFO:X_INFO + 10 * m].reshape((m, 10))
    mps = S[X_MP:X_MP + 10 * m].reshape((m, 10))
    for i in range(m):
        weights[i] = S[O_HEAD + i * OB + B_W]
    # 1. prediction with the UAV keeping its velocity (M_p does not depend on the control)
    # 2. design
    d = _plan_design(n, m, served, objective, S, O_HEAD + B_X, OB, weights, uvx_old, uvy_old,
                     h_old, S[O_PREV_X], S[O_PREV_Y], policy, alpha, x_star, options, k,
                     S[NO_STATE:], work, eta_x, eta_y, infos, shares, S[X_XHAT:X_XHAT + m],
                     S[X_YHAT:X_YHAT + m], S[X_VXHAT:X_VXHAT + m], S[X_VYHAT:X_VYHAT + m],
                     mps)
    # 3. fly
    uvx, uvy, uvz, dvx, dvy = objects_fly(eta_x[served], eta_y[served], d, uvx_old, uvy_old,
                                          h_old, dt)
    ux = S[O_UAV_X] + uvx * dt
    uy = S[O_UAV_Y] + uvy * dt
    h = d.altitude_m
    vz = uvz
    disp_x = eta_x[served] - d.x_m
    disp_y = eta_y[served] - d.y_m
    for i in range(m):
        b = O_HEAD + i * OB
        # the prediction with the control: its covariance is M_p of step 1
        pred = _predict_mean(_load_est(S, b), dvx, dvy, row_sym4(mps, i), k)

        prior_info = row_sym4(infos, i)
        ikey = _object_key(tkey, i)
        # 4. truth
        px = path[n, 4 * i]
        if px == px:
            ox = px
            oy = path[n, 4 * i + 1]
            ovx = path[n, 4 * i + 2]
            ovy = path[n, 4 * i + 3]
        else:
            tm = TruthModel(S[b + B_TURN], S[b + B_DECAY], S[b + B_MVX], S[b + B_MVY])
            ox, oy, ovx, ovy = pl.plane_truth_step(S[b + B_OBJ_X], S[b + B_OBJ_Y],
                                                   S[b + B_OBJ_VX], S[b + B_OBJ_VY], tm, lq11,
                                                   lq21, lq22, ikey, n, dt)
        x = ox - ux
        y = oy - uy
        vx = ovx - uvx
        vy = ovy - uvy
        beta = shares[i]
        # 5. measure at the true state with the true noise variances of its beam
        he, ha, hd, hm = plane_measurement(x, y, vx, vy, h, vz, k)
        if beta > 0.0:
            kb = power_constants(k, beta)
            se, sa, sd, sm = plane_noise_variances(x, y, h, kb)
            y_e = he + np.sqrt(se) * standard_normal(ikey, n, 2)
            y_d = hd + np.sqrt(sd) * standard_normal(ikey, n, 3)
            y_m = hm + np.sqrt(sm) * standard_normal(ikey, n, 4)
            y_a = wrap_angle_scalar(ha + np.sqrt(sa) * standard_normal(ikey, n, 7))
            # 6. EKF update at the prediction
            post = _update_beam(pred, prior_info, y_e, y_a, y_d, y_m, h, vz, kb)
            # 7. bounds
            blocks = plane_prior_blocks(h, prior_info, kb)
            pp, pv = plane_pcrb_blocks(pred.x_m, pred.y_m, pred.vx_mps, pred.vy_mps, h * vz,
                                       blocks)
            ap, av = plane_pcrb_blocks(x, y, vx, vy, h * vz, blocks)
            rate = rate_from_distance(x * x + y * y + h * h, kb)
        else:  # no measurement: the track only predicts
            y_e = np.nan
            y_d = np.nan
            y_m = np.nan
            y_a = np.nan
            post = pred
            z = Sym4(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            pp, pv = plane_pcrb_from_information(prior_info, z)
            ap = pp
            av = pv
            rate = 0.0
        S[b + B_OBJ_X] = ox
        S[b + B_OBJ_Y] = oy
        S[b + B_OBJ_VX] = ovx
        S[b + B_OBJ_VY] = ovy
        S[b + B_X] = post.x_m
        S[b + B_Y] = post.y_m
        S[b + B_VX] = post.vx_mps
        S[b + B_VY] = post.vy_mps
        pl._store_sym4(S, b + B_M, post.cov)
        S[b + B_SHARE] = beta
        r = R_HEAD + i * NO_ROW
        o = out[r:r + NO_ROW]
        o[pl.PF_SLOT] = n
        o[pl.PF_TIME] = n * dt
        o[pl.PF_ALT] = h
        o[pl.PF_UAV_X] = ux
        o[pl.PF_UAV_Y] = uy
        o[pl.PF_UAV_VX] = uvx
        o[pl.PF_UAV_VY] = uvy
        o[pl.PF_UAV_VZ] = vz
        o[pl.PF_OBJ_X] = ox
        o[pl.PF_OBJ_Y] = oy
        o[pl.PF_OBJ_VX] = ovx
        o[pl.PF_OBJ_VY] = ovy
        o[pl.PF_REL_X] = x
        o[pl.PF_REL_Y] = y
        o[pl.PF_REL_VX] = vx
        o[pl.PF_REL_VY] = vy
        o[pl.PF_ELEV] = he
        o[pl.PF_DES_X] = eta_x[i] - disp_x
        o[pl.PF_DES_Y] = eta_y[i] - disp_y
        o[pl.PF_DES_H] = h
        o[pl.PF_PRED_X] = pred.x_m
        o[pl.PF_PRED_Y] = pred.y_m
        o[pl.PF_PRED_VX] = pred.vx_mps
        o[pl.PF_PRED_VY] = pred.vy_mps
        o[pl.PF_MEAS_ELEV] = y_e
        o[pl.PF_MEAS_AZIM] = y_a
        o[pl.PF_MEAS_DELAY] = y_d
        o[pl.PF_MEAS_DOPP] = y_m
        o[pl.PF_EST_X] = post.x_m
        o[pl.PF_EST_Y] = post.y_m
        o[pl.PF_EST_VX] = post.vx_mps
        o[pl.PF_EST_VY] = post.vy_mps
        pl._store_sym4(o, pl.PF_COV, post.cov)
        mp = pred.cov
        o[pl.PF_TR_MP] = mp.m00 + mp.m11 + mp.m22 + mp.m33
        o[pl.PF_PCRB_POS_PRED] = pp
        o[pl.PF_PCRB_VEL_PRED] = pv
        o[pl.PF_PCRB_W_PRED] = alpha * pp + (1.0 - alpha) * pv
        o[pl.PF_PCRB_POS_ACT] = ap
        o[pl.PF_PCRB_VEL_ACT] = av
        o[pl.PF_PCRB_W_ACT] = alpha * ap + (1.0 - alpha) * av
        o[pl.PF_RATE] = rate
        o[pl.PF_QOS_OK] = 1.0 if d.qos_ok else 0.0
        o[pl.PF_ITERS] = d.iterations
        o[pl.PF_NEES] = pl.nees_4d(post.x_m - x, post.y_m - y, post.vx_mps - vx,
                                   post.vy_mps - vy, post.cov)
        o[pl.PF_PROJECTED] = 1.0 if d.projected else 0.0
        o[R_OBJECT] = i
        o[R_SHARE] = beta
        o[R_WEIGHT] = S[b + B_W]
    out[0] = m
    out[1] = objective
    S[O_UAV_X] = ux
    S[O_UAV_Y] = uy
    S[O_UAV_VX] = uvx
    S[O_UAV_VY] = uvy
    S[O_UAV_H] = h
    S[O_PREV_X] = d.x_m
    S[O_PREV_Y] = d.y_m


# ----------------------------------------------------------------------------- set-up
#: Keys of an ``[[objects]]`` table, in the order of :attr:`Scenario.objects` tuples.
OBJECT_KEYS = ("x_m", "y_m", "vx_mps", "vy_mps", "turn_rate_dps", "prior_std_pos_m",
               "prior_std_vel_mps", "weight", "trajectory_csv")
_OBJECT_DEFAULTS = {"turn_rate_dps": 0.0, "prior_std_pos_m": None, "prior_std_vel_mps": None,
                    "weight": 1.0, "trajectory_csv": None}


def normalise_objects(objects, prior_std_pos_m: float, prior_std_vel_mps: float
                      ) -> tuple[tuple, ...]:
    """The ``[[objects]]`` tables (mappings with :data:`OBJECT_KEYS`; or tuples in that
    order) as tuples in that order, checked (ParameterError: one line naming the entry, the
    key, its value and what is allowed)."""
    if not isinstance(objects, list | tuple) or not 1 <= len(objects) <= MAX_OBJECTS:
        n = len(objects) if isinstance(objects, list | tuple) else objects
        raise ParameterError(f"scenario objects: {n!r} objects is not allowed; allowed: 1.."
                             f"{MAX_OBJECTS} [[objects]] tables")
    out = []
    for i, o in enumerate(objects):
        if isinstance(o, list | tuple):
            if len(o) != len(OBJECT_KEYS):
                raise ParameterError(f"scenario objects[{i}]={o!r} is not allowed; allowed: "
                                     f"a table with keys {', '.join(OBJECT_KEYS)}")
            o = dict(zip(OBJECT_KEYS, o, strict=True))
        if not isinstance(o, dict):
            raise ParameterError(f"scenario objects[{i}]={o!r} is not allowed; allowed: a "
                                 "table")
        unknown = sorted(set(o) - set(OBJECT_KEYS))
        if unknown:
            raise ParameterError(f"scenario objects[{i}] key {unknown[0]!r} is not allowed; "
                                 f"allowed: {', '.join(OBJECT_KEYS)}")
        row = []
        for key in OBJECT_KEYS:
            if key in o and o[key] is not None:
                v = o[key]
            elif key in ("x_m", "y_m", "vx_mps", "vy_mps"):
                raise ParameterError(f"scenario objects[{i}] has no {key}; allowed: a number")
            elif key == "prior_std_pos_m":
                v = prior_std_pos_m
            elif key == "prior_std_vel_mps":
                v = prior_std_vel_mps
            else:
                v = _OBJECT_DEFAULTS[key]
            if key == "trajectory_csv":
                if v is not None and not isinstance(v, str):
                    raise ParameterError(f"scenario objects[{i}] trajectory_csv={v!r} is not "
                                         "allowed; allowed: a file name")
            else:
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise ParameterError(f"scenario objects[{i}] {key}={v!r} is not a finite "
                                         "number")
                v = float(v)
                if key.startswith("prior_std") and not v > 0:
                    raise ParameterError(f"scenario objects[{i}] {key}={v!r} out of range; "
                                         "allowed: > 0")
                if key == "weight" and v < 0:
                    raise ParameterError(f"scenario objects[{i}] weight={v!r} out of range; "
                                         "allowed: >= 0 (not all 0)")
                if key == "turn_rate_dps" and abs(v) > 360.0:
                    raise ParameterError(f"scenario objects[{i}] turn_rate_dps={v!r} out of "
                                         "range; allowed: [-360, 360]")
            row.append(v)
        out.append(tuple(row))
    if not any(r[7] > 0 for r in out):
        raise ParameterError("scenario objects: all weights are 0; allowed: weights >= 0, "
                             "not all 0")
    return tuple(out)


def check_objects_scenario(sc) -> tuple[tuple, ...]:
    """Check the objects fields of a Scenario ``sc``; the normalised object tuples."""
    if sc.geometry != "objects":
        if sc.objects or sc.served_object != 0 or sc.objective != "sum":
            raise ParameterError(f"scenario objects apply to the objects geometry only; this "
                                 f"scenario has geometry={sc.geometry!r} (allowed: "
                                 "geometry = \"objects\")")
        return ()
    objs = normalise_objects(sc.objects if sc.objects else default_layout(1),
                             sc.prior_std_pos_m, sc.prior_std_vel_mps)
    s = sc.served_object
    if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < len(objs):
        raise ParameterError(f"scenario served_object={s!r} out of range; allowed: "
                             f"0..{len(objs) - 1}")
    if sc.objective not in OBJECTIVES:
        raise ParameterError(f"scenario objective={sc.objective!r} is not allowed; allowed: "
                             f"{', '.join(OBJECTIVES)}")
    return objs


def default_layout(n: int) -> tuple[tuple, ...]:
    """The default layout of ``--objects N``: object 0 is the plane scenario's default object
    (origin, 10 m/s along x); object k >= 1 starts on a circle of radius 40 m around the
    origin at the angle 2πk/N, moving at 8 m/s along the tangent (alternately clockwise and
    counter-clockwise), so that the objects are at unequal distances from the UAV (which
    starts 20 m behind object 0) and their tracks cross."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_OBJECTS:
        raise ParameterError(f"--objects {n!r} out of range; allowed: 1..{MAX_OBJECTS}")
    out = [(0.0, 0.0, 10.0, 0.0, 0.0, None, None, 1.0, None)]
    for i in range(1, n):
        a = 2.0 * math.pi * i / n
        s = 1.0 if i % 2 else -1.0
        out.append((40.0 * math.cos(a), 40.0 * math.sin(a), -8.0 * s * math.sin(a),
                    8.0 * s * math.cos(a), 0.0, None, None, 1.0, None))
    return tuple(out)


def _fixed_layout(name: str, objects: tuple[tuple, ...]):
    """A layout of a fixed number of objects, as a function of n (refusing other n)."""
    def layout(n: int) -> tuple[tuple, ...]:
        if n != len(objects):
            raise ParameterError(f"layout {name!r} with n_objects={n!r} is not allowed; "
                                 f"allowed: n_objects={len(objects)} (the layout has "
                                 f"{len(objects)} objects)")
        return objects

    layout.__doc__ = f"The {name!r} layout ({len(objects)} objects; any other n refused)."
    layout.n_objects = len(objects)
    return layout


def _o(x_m: float, y_m: float, vx_mps: float, vy_mps: float) -> tuple:
    return (x_m, y_m, vx_mps, vy_mps, 0.0, None, None, 1.0, None)


#: Named layouts of the objects (sweep axis ``layout``): name -> function of the number of
#: objects n returning the object tuples (:data:`OBJECT_KEYS` order). ``default``:
#: :func:`default_layout` (n = 1..16); ``ranges`` (three objects at unequal ranges moving
#: with the UAV: (0, 0), (25, 10), (30, −45) m, 10 m/s along x) and ``crossing`` (objects at
#: (0, 0) and (−10, 40) m with 10 m/s along x, object 2 from (10, −30) m crossing under the
#: UAV's path at 12 m/s along y) are docs/objects.md's and ``benchmarks/objects_gains.py``'s
#: layouts of three objects (n = 3 only).
LAYOUTS = {
    "default": default_layout,
    "ranges": _fixed_layout("ranges", (_o(0.0, 0.0, 10.0, 0.0), _o(25.0, 10.0, 10.0, 0.0),
                                       _o(30.0, -45.0, 10.0, 0.0))),
    "crossing": _fixed_layout("crossing", (_o(0.0, 0.0, 10.0, 0.0),
                                           _o(-10.0, 40.0, 10.0, 0.0),
                                           _o(10.0, -30.0, 0.0, 12.0))),
}


def layout(name: str, n: int) -> tuple[tuple, ...]:
    """The objects of layout ``name`` (:data:`LAYOUTS`) with ``n`` objects; a one-line
    ParameterError for an unknown name or a number of objects the layout does not have."""
    if name not in LAYOUTS:
        raise ParameterError(f"layout {name!r} is not allowed; allowed: {', '.join(LAYOUTS)}")
    if name == "default" and (isinstance(n, bool) or not isinstance(n, int)
                              or not 1 <= n <= MAX_OBJECTS):
        raise ParameterError(f"n_objects={n!r} out of range; allowed: 1..{MAX_OBJECTS}")
    return LAYOUTS[name](n)


def objects_init_array(sc, params) -> tuple[np.ndarray, np.ndarray]:
    """(init, path) of an objects run: :data:`I_HEAD` + :data:`I_STRIDE` M floats (module
    docstring) and the given paths (slots + 1, 4 M) (NaN: the truth model)."""
    from pathlib import Path

    from uavisac.simulation.scenario import load_path

    objs = check_objects_scenario(sc)
    m = len(objs)
    tau = sc.object_speed_tau_s
    decay = math.exp(-params.slot_s / tau) if tau > 0 else 1.0
    init = np.empty(I_HEAD + I_STRIDE * m)
    init[:I_HEAD] = (m, sc.served_object, OBJECTIVES.index(sc.objective), sc.uav_x_m,
                     sc.uav_y_m, sc.uav_vx_mps, sc.uav_vy_mps)
    path = np.full((sc.slots + 1, 4 * m), np.nan)
    for i, o in enumerate(objs):
        j = I_HEAD + I_STRIDE * i
        x, y, vx, vy, turn, sp, sv, w, csv = o
        if csv is not None:
            path[:, 4 * i:4 * i + 4] = load_path(Path(csv), sc.slots, params.slot_s,
                                                 ("x_m", "y_m"), ("vx_mps", "vy_mps"))
            x, y, vx, vy = path[0, 4 * i:4 * i + 4]
        init[j:j + I_STRIDE] = (x, y, vx, vy, sp * sp, 0.0, sv * sv, w, math.radians(turn),
                                decay)
    return init, path


#: The ``Scenario`` fields of the objects geometry (its descriptor's ``scenario_keys``): the
#: UAV's start, the objects and the objective; the plane's single-object keys keep their
#: defaults.
SCENARIO_KEYS = ("uav_x_m", "uav_y_m", "uav_vx_mps", "uav_vy_mps", "objects", "served_object",
                 "objective")


def summary_metrics(col, se_pos, se_vel) -> dict:
    """Per-object metrics of a long objects trace (columns ``col`` of slots 1..N; squared
    position and velocity errors): RMSEs, mean actual weighted PCRB, mean NEES and mean
    power share (``summary.json``'s ``metrics["objects"]``)."""
    out = []
    for i in np.unique(col["object"]).astype(int):
        sel = col["object"] == i
        out.append({
            "object": int(i),
            "rmse_pos_m": float(np.sqrt(np.mean(se_pos[sel]))),
            "rmse_vel_mps": float(np.sqrt(np.mean(se_vel[sel]))),
            "mean_pcrb_weighted_actual": float(np.mean(col["pcrb_weighted_actual"][sel])),
            "mean_nees": float(np.mean(col["nees"][sel])),
            "mean_power_share": float(np.mean(col["power_share"][sel])),
        })
    return {"objects": out}


def long_trace(wide: np.ndarray) -> np.ndarray:
    """A wide trace (slots + 1, :data:`NO_FIELDS`) as the long form: one row per (slot,
    object), columns :data:`LONG_TRACE`, slot-major."""
    m = int(wide[0, 0])
    rows = []
    for n in range(wide.shape[0]):
        for i in range(m):
            r = R_HEAD + i * NO_ROW
            rows.append(wide[n, r:r + NP + 2])
    return np.array(rows)


__all__ = ["LAYOUTS", "LONG_TRACE", "NO_FIELDS", "NO_STATE", "OBJECTS_TRACE", "OBJECT_KEYS",
           "SCENARIO_KEYS", "check_objects_scenario", "default_layout", "layout",
           "load_estimate", "long_trace", "normalise_objects", "objects_fly", "objects_init",
           "objects_init_array", "objects_plan_design", "objects_predict_object",
           "objects_predicted_pcrb", "objects_slot", "objects_update_object",
           "summary_metrics"]
