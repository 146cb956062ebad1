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
  waveform's a_i. Line geometry, single-trial simulator (``uavisac simulate``) only.

:func:`signal_slot_line` is slot n of :func:`uavisac.simulation.closed_loop.closed_loop_slot`
with step 5 replaced; every other step calls the same kernels in the same order, and the
truth uses the same random numbers (the noise of the echo comes from
``SeedSequence([trial key, n])``).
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


def signal_slot_line_for(run):
    """The line's ``slot`` kernel of the run set-up ``run`` with signal-level measurements
    (:func:`signal_slot_line` bound to the run's :class:`SensingSetup`)."""
    sensing = SensingSetup(run.params, scenario_waveform(run.scenario))

    def slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth, k,
             path, work):
        signal_slot_line(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22,
                         truth, k, path, work, sensing)

    return slot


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
