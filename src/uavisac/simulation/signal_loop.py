"""The closed loop on signal-level measurements (``measurement_model = "signal"``, issue 20).

A scenario's ``[waveform]`` table (:func:`uavisac.sensing.waveforms.waveform_from_mapping`)
sets the measurement model's constants to the waveform's (:func:`waveform_params`: a_1..a_3
(a_4 in the plane) of :func:`uavisac.sensing.crb.a_constants`, ``n_symbols`` = its
resource elements), for both measurement models:

* ``"gaussian"`` (default): the paper's Gaussian measurements with those a_i;
* ``"signal"``: each slot synthesises the echo of the true relative state
  (:mod:`uavisac.sensing.echo`: α = √(P_A β_r/d⁴) e^{−j4πd/λ}, the transmit beam steered at
  the *predicted* elevation atan2(H, x̆), noise σ²) and measures it with the estimators of
  :mod:`uavisac.sensing.estimators`; the filter keeps the model's variances with the
  waveform's a_i. Both geometries (the plane: the UPA, the beam at the predicted elevation
  and azimuth), single-trial simulator (``uavisac simulate``) only.

:func:`signal_slot_line` (:func:`signal_slot_plane`) is slot n of
:func:`uavisac.simulation.closed_loop.closed_loop_slot`
(:func:`uavisac.simulation.plane_loop.plane_closed_loop_slot`) with step 5 replaced; every
other step calls the same kernels in the same order, and the truth uses the same random
numbers (the noise of the echo comes from ``SeedSequence([trial key, n])``). The plane's
a_1, a_4 are those of the UPA at azimuth 0 (:func:`uavisac.sensing.crb.a_constants`; exact
at every azimuth for a square array).
"""

from __future__ import annotations

import math

import numpy as np

from uavisac.bounds.pcrb import measurement_crb, predicted_pcrb
from uavisac.estimation.ekf import UPDATE_ITERATIONS, iekf_update
from uavisac.model.communication import rate_bps_hz
from uavisac.model.radar import measurement
from uavisac.params import ParameterError, SystemParams
from uavisac.sensing.arrays import transmit_beam
from uavisac.sensing.crb import a_constants
from uavisac.sensing.echo import EchoBatch
from uavisac.sensing.estimators import estimate_slot
from uavisac.sensing.waveforms import Waveform, waveform_from_mapping
from uavisac.simulation import closed_loop as cl
from uavisac.simulation import plane_loop as pll
from uavisac.simulation.random import standard_normal

#: The measurement models of a scenario (``Scenario.measurement_model``).
MEASUREMENT_MODELS = ("gaussian", "signal")


def scenario_waveform(scenario) -> Waveform | None:
    """The scenario's waveform (None without a ``[waveform]`` table)."""
    table = getattr(scenario, "waveform", None)
    return None if table is None else waveform_from_mapping(table)


def waveform_params(params: SystemParams, scenario) -> SystemParams:
    """``params`` with the a_i and ``n_symbols`` of the scenario's waveform (unchanged
    without one). The plane's a_4 is the UPA's; a one-row array keeps ``a4``.

    Raises
    ------
    ParameterError
        For a bad ``[waveform]`` table, or an a_i outside its parameter's range.
    """
    wf = scenario_waveform(scenario)
    if wf is None:
        return params
    a = a_constants(wf, params.n_rx, scenario.geometry)
    changes = {"a1": a["a1"], "a2": a["a2"], "a3": a["a3"],
               "n_symbols": wf.resource_elements}
    if "a4" in a and math.isfinite(a["a4"]):
        changes["a4"] = a["a4"]
    return params.replace(**changes)


def signal_slot_line(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22,
                     truth, k, path, work, sensing):
    """Slot n of a line trial with measurements from the synthesised echo.

    The signature of the geometry's ``slot`` kernel plus ``sensing``
    (:class:`SensingSetup`). Raises :class:`~uavisac.params.ParameterError` when the
    slot's Doppler or delay is beyond the waveform's unambiguous range.
    """
    dt = k.slot_s
    pl = cl.plan_slot(n, S[cl.S_XHAT], S[cl.S_VHAT], S[cl.S_M11], S[cl.S_M12], S[cl.S_M22],
                      S[cl.S_UAV_POS], S[cl.S_UAV_VEL], policy, alpha, x_star, options, k,
                      S[cl.S_POLICY:], work)
    uav_pos, uav_vel, xp, vp = pl.uav_pos, pl.uav_vel, pl.xp, pl.vp
    traj_pos, traj_vel = path[n, 0], path[n, 1]
    if traj_pos == traj_pos:
        obj_pos, obj_vel = traj_pos, traj_vel
    else:
        z0 = standard_normal(tkey, n, 0)
        z1 = standard_normal(tkey, n, 1)
        obj_pos = S[cl.S_OBJ_POS] + dt * S[cl.S_OBJ_VEL] + lq11 * z0
        vel = S[cl.S_OBJ_VEL]
        if truth.decay != 1.0:
            vel = truth.mean_vx_mps + truth.decay * (vel - truth.mean_vx_mps)
        obj_vel = vel + lq21 * z0 + lq22 * z1
    x = obj_pos - uav_pos
    v = obj_vel - uav_vel
    h1, h2, h3 = measurement(x, v, k)
    # 5. measure: synthesise the echo at the true state, beam at the predicted elevation
    y1, y2, y3 = sensing.measure(float(x), float(h1), float(h2), float(h3),
                                 float(np.arctan2(k.altitude_m, xp)), int(tkey), n)
    xe, ve, m11, m12, m22 = iekf_update(xp, vp, pl.p11, pl.p12, pl.p22, y1, y2, y3,
                                        UPDATE_ITERATIONS, k)
    pp, pv = predicted_pcrb(xp, vp, pl.r11, pl.r12, pl.r22, k)
    ap, av = predicted_pcrb(x, v, pl.r11, pl.r12, pl.r22, k)
    mm11, mm22 = measurement_crb(xp, vp, k)
    S[cl.S_OBJ_POS], S[cl.S_OBJ_VEL] = obj_pos, obj_vel
    S[cl.S_UAV_POS], S[cl.S_UAV_VEL] = uav_pos, uav_vel
    S[cl.S_XHAT], S[cl.S_VHAT] = xe, ve
    S[cl.S_M11], S[cl.S_M12], S[cl.S_M22] = m11, m12, m22
    values = {
        cl.F_SLOT: n, cl.F_TIME: n * dt, cl.F_OBJ_POS: obj_pos, cl.F_OBJ_VEL: obj_vel,
        cl.F_UAV_POS: uav_pos, cl.F_UAV_VEL: uav_vel, cl.F_REL_POS: x, cl.F_REL_VEL: v,
        cl.F_ELEV: h1, cl.F_DESIGN: pl.x_design, cl.F_PRED_POS: xp, cl.F_PRED_VEL: vp,
        cl.F_MEAS_ELEV: y1, cl.F_MEAS_DELAY: y2, cl.F_MEAS_DOPPLER: y3,
        cl.F_EST_POS: xe, cl.F_EST_VEL: ve, cl.F_COV11: m11, cl.F_COV12: m12,
        cl.F_COV22: m22, cl.F_TR_MP: pl.p11 + pl.p22, cl.F_TR_MM: mm11 + mm22,
        cl.F_PCRB_POS_PRED: pp, cl.F_PCRB_VEL_PRED: pv,
        cl.F_PCRB_W_PRED: alpha * pp + (1.0 - alpha) * pv,
        cl.F_PCRB_POS_ACT: ap, cl.F_PCRB_VEL_ACT: av,
        cl.F_PCRB_W_ACT: alpha * ap + (1.0 - alpha) * av,
        cl.F_RATE: rate_bps_hz(x, k), cl.F_QOS_OK: 1.0 if pl.qos_ok else 0.0,
        cl.F_ITERS: pl.iterations, cl.F_NEES: cl.nees_2d(xe - x, ve - v, m11, m12, m22),
        cl.F_PROJECTED: 1.0 if pl.projected else 0.0,
    }
    for i, val in values.items():
        out[i] = val


def signal_slot_plane(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22,
                      truth, k, path_x, path_y, path_vx, path_vy, work, sensing):
    """Slot n of a plane trial with measurements from the synthesised echo (the
    signature of ``plane_loop.plane_closed_loop_slot`` plus ``sensing``)."""
    dt = k.slot_s
    est = pll.PlaneEstimate(S[pll.Q_X], S[pll.Q_Y], S[pll.Q_VX], S[pll.Q_VY], pll.load_cov(S))
    h_old = S[pll.Q_UAV_H]
    # 1.-3. prediction, design, fly
    pl = pll.plane_plan_slot(n, est, S[pll.Q_UAV_VX], S[pll.Q_UAV_VY], h_old,
                             S[pll.Q_PREV_X], S[pll.Q_PREV_Y], policy, alpha, x_star,
                             options, k, S[pll.Q_POLICY:], work)
    ux = S[pll.Q_UAV_X] + pl.uav_vx_mps * dt
    uy = S[pll.Q_UAV_Y] + pl.uav_vy_mps * dt
    h = pl.altitude_m
    vz = pl.uav_vz_mps
    # 4. truth
    if path_x == path_x:
        ox = path_x
        oy = path_y
        ovx = path_vx
        ovy = path_vy
    else:
        ox, oy, ovx, ovy = pll.plane_truth_step(S[pll.Q_OBJ_X], S[pll.Q_OBJ_Y],
                                                S[pll.Q_OBJ_VX], S[pll.Q_OBJ_VY], truth,
                                                lq11, lq21, lq22, tkey, n, dt)
    x = ox - ux
    y = oy - uy
    vx = ovx - pl.uav_vx_mps
    vy = ovy - pl.uav_vy_mps
    # 5. measure: synthesise the echo at the true state, beam at the predicted direction
    he, ha, hd, hm = pll.plane_measurement(x, y, vx, vy, h, vz, k)
    pred = pl.pred
    beam_elev = float(np.arctan2(h, np.hypot(pred.x_m, pred.y_m)))
    beam_azim = float(np.arctan2(pred.y_m, pred.x_m))
    y_e, y_a, y_d, y_m = sensing.measure_plane(float(np.sqrt(x * x + y * y + h * h)),
                                               float(he), float(ha), float(hd), float(hm),
                                               beam_elev, beam_azim, int(tkey), n)
    # 6. EKF update at the prediction
    post = pll.plane_iekf_update_info(pred, pl.prior_info, y_e, y_a, y_d, y_m, h, vz,
                                  pll.PLANE_UPDATE_ITERATIONS, k)
    # 7. bounds
    blocks = pll.plane_prior_blocks(h, pl.prior_info, k)
    pp, pv = pll.plane_pcrb_blocks(pred.x_m, pred.y_m, pred.vx_mps, pred.vy_mps, h * vz, blocks)
    ap, av = pll.plane_pcrb_blocks(x, y, vx, vy, h * vz, blocks)

    S[pll.Q_OBJ_X] = ox
    S[pll.Q_OBJ_Y] = oy
    S[pll.Q_OBJ_VX] = ovx
    S[pll.Q_OBJ_VY] = ovy
    S[pll.Q_UAV_X] = ux
    S[pll.Q_UAV_Y] = uy
    S[pll.Q_UAV_VX] = pl.uav_vx_mps
    S[pll.Q_UAV_VY] = pl.uav_vy_mps
    S[pll.Q_UAV_H] = h
    S[pll.Q_X] = post.x_m
    S[pll.Q_Y] = post.y_m
    S[pll.Q_VX] = post.vx_mps
    S[pll.Q_VY] = post.vy_mps
    pll._store_sym4(S, pll.Q_M, post.cov)
    S[pll.Q_PREV_X] = pl.design_x_m
    S[pll.Q_PREV_Y] = pl.design_y_m

    out[pll.PF_SLOT] = n
    out[pll.PF_TIME] = n * dt
    out[pll.PF_ALT] = h
    out[pll.PF_UAV_X] = ux
    out[pll.PF_UAV_Y] = uy
    out[pll.PF_UAV_VX] = pl.uav_vx_mps
    out[pll.PF_UAV_VY] = pl.uav_vy_mps
    out[pll.PF_UAV_VZ] = vz
    out[pll.PF_OBJ_X] = ox
    out[pll.PF_OBJ_Y] = oy
    out[pll.PF_OBJ_VX] = ovx
    out[pll.PF_OBJ_VY] = ovy
    out[pll.PF_REL_X] = x
    out[pll.PF_REL_Y] = y
    out[pll.PF_REL_VX] = vx
    out[pll.PF_REL_VY] = vy
    out[pll.PF_ELEV] = he
    out[pll.PF_DES_X] = pl.design_x_m
    out[pll.PF_DES_Y] = pl.design_y_m
    out[pll.PF_DES_H] = h
    out[pll.PF_PRED_X] = pred.x_m
    out[pll.PF_PRED_Y] = pred.y_m
    out[pll.PF_PRED_VX] = pred.vx_mps
    out[pll.PF_PRED_VY] = pred.vy_mps
    out[pll.PF_MEAS_ELEV] = y_e
    out[pll.PF_MEAS_AZIM] = y_a
    out[pll.PF_MEAS_DELAY] = y_d
    out[pll.PF_MEAS_DOPP] = y_m
    out[pll.PF_EST_X] = post.x_m
    out[pll.PF_EST_Y] = post.y_m
    out[pll.PF_EST_VX] = post.vx_mps
    out[pll.PF_EST_VY] = post.vy_mps
    pll._store_sym4(out, pll.PF_COV, post.cov)
    mp = pred.cov
    out[pll.PF_TR_MP] = mp.m00 + mp.m11 + mp.m22 + mp.m33
    out[pll.PF_PCRB_POS_PRED] = pp
    out[pll.PF_PCRB_VEL_PRED] = pv
    out[pll.PF_PCRB_W_PRED] = alpha * pp + (1.0 - alpha) * pv
    out[pll.PF_PCRB_POS_ACT] = ap
    out[pll.PF_PCRB_VEL_ACT] = av
    out[pll.PF_PCRB_W_ACT] = alpha * ap + (1.0 - alpha) * av
    out[pll.PF_RATE] = pll.rate_from_distance(x * x + y * y + h * h, k)
    out[pll.PF_QOS_OK] = 1.0 if pl.qos_ok else 0.0
    out[pll.PF_ITERS] = pl.iterations
    out[pll.PF_NEES] = pll.nees_4d(post.x_m - x, post.y_m - y, post.vx_mps - vx, post.vy_mps - vy,
                           post.cov)
    out[pll.PF_PROJECTED] = 1.0 if pl.projected else 0.0


def plane_signal_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth,
                      k, path, work, sensing):
    """:func:`signal_slot_plane` with the uniform slot signature (the given path ``path``
    as rows per slot, ``simulation.geometry``) plus ``sensing``."""
    signal_slot_plane(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22,
                      truth, k, path[n, 0], path[n, 1], path[n, 2], path[n, 3], work, sensing)


def signal_slot_for(run):
    """The geometry's ``slot`` kernel of the run set-up ``run`` with signal-level
    measurements: its descriptor's ``signal_slot`` (``simulation.geometry``) bound to the
    run's :class:`SensingSetup`."""
    slot = run.geom.signal_slot
    if slot is None:
        raise ParameterError(f"scenario measurement_model='signal' is not available in the "
                             f"{run.geometry} geometry; allowed there: gaussian")
    sensing = SensingSetup(run.params, scenario_waveform(run.scenario))

    def signal_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth,
                    k, path, work):
        slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth, k,
             path, work, sensing)

    return signal_slot


class SensingSetup:
    """What a signal-level slot needs: the waveform, the arrays and the link budget.

    Parameters
    ----------
    params : SystemParams
        P_A, σ², β_r, λ, N_t, N_r.
    waveform : Waveform
    """

    def __init__(self, params: SystemParams, waveform: Waveform):
        self.params = params
        self.waveform = waveform
        self.n_tx, self.n_rx = params.n_tx, params.n_rx

    def measure(self, x_m: float, elevation_rad: float, delay_s: float, doppler_hz: float,
                beam_elevation_rad: float, key: int, slot: int):
        """(φ̂, τ̂, μ̂) from one synthesised echo of the object at x (relative position, m)."""
        p = self.params
        d = math.hypot(x_m, p.altitude_m)
        try:
            self.waveform.check_target(delay_s, doppler_hz)
        except ParameterError as exc:
            raise ParameterError(f"slot {slot}: {exc}") from None
        amp = math.sqrt(p.tx_power_w * p.beta_r / d**4) * np.exp(
            -4j * math.pi * d / p.wavelength_m)
        batch = EchoBatch(self.waveform, self.n_tx, self.n_rx, np.array([amp]),
                          transmit_beam(self.n_tx, np.array([beam_elevation_rad])),
                          np.array([elevation_rad]), np.array([delay_s]),
                          np.array([doppler_hz]), p.radar_noise_w,
                          int(np.random.SeedSequence([key, slot]).generate_state(1)[0]))
        est = estimate_slot(batch)
        return float(est["elevation"][0]), float(est["delay"][0]), float(est["doppler"][0])

    def measure_plane(self, distance_m: float, elevation_rad: float, azimuth_rad: float,
                      delay_s: float, doppler_hz: float, beam_elevation_rad: float,
                      beam_azimuth_rad: float, key: int, slot: int):
        """(φ̂, θ̂, τ̂, μ̂) from one synthesised echo of the plane's UPA (object at distance
        d, m)."""
        p = self.params
        d = distance_m
        try:
            self.waveform.check_target(delay_s, doppler_hz)
        except ParameterError as exc:
            raise ParameterError(f"slot {slot}: {exc}") from None
        amp = math.sqrt(p.tx_power_w * p.beta_r / d**4) * np.exp(
            -4j * math.pi * d / p.wavelength_m)
        batch = EchoBatch(self.waveform, self.n_tx, self.n_rx, np.array([amp]),
                          transmit_beam(self.n_tx, np.array([beam_elevation_rad]),
                                        np.array([beam_azimuth_rad])),
                          np.array([elevation_rad]), np.array([delay_s]),
                          np.array([doppler_hz]), p.radar_noise_w,
                          int(np.random.SeedSequence([key, slot]).generate_state(1)[0]),
                          np.array([azimuth_rad]))
        est = estimate_slot(batch)
        return (float(est["elevation"][0]), float(est["azimuth"][0]), float(est["delay"][0]),
                float(est["doppler"][0]))
