"""uavisac as Stone Soup components (``uavisac.interop.stonesoup``): the model against finite
differences and uavisac's kernels, Stone Soup's own predictor and iterated updater on a
uavisac ``simulate`` trace against uavisac's posterior, the closed loop driven by the sensor
manager against uavisac's closed loop, the UAV's limits, and the example.

Stone Soup is an optional extra, but CI installs it (``make venv``): these tests fail when it
is missing, unless ``UAVISAC_ALLOW_NO_STONESOUP`` is set (then they are skipped).
"""

from __future__ import annotations

import datetime
import importlib.util
import os
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

if importlib.util.find_spec("stonesoup") is None:  # pragma: no cover
    if os.environ.get("UAVISAC_ALLOW_NO_STONESOUP"):
        pytest.skip("stonesoup is not installed (UAVISAC_ALLOW_NO_STONESOUP set)",
                    allow_module_level=True)
    raise ImportError("tests/test_stonesoup.py needs Stone Soup: pip install -e "
                      "'.[test,stonesoup]' (or set UAVISAC_ALLOW_NO_STONESOUP=1 to skip)")

from stonesoup.predictor.kalman import ExtendedKalmanPredictor  # noqa: E402
from stonesoup.sensormanager import BruteForceSensorManager  # noqa: E402
from stonesoup.types.array import StateVector  # noqa: E402
from stonesoup.types.detection import Detection  # noqa: E402
from stonesoup.types.groundtruth import GroundTruthState  # noqa: E402
from stonesoup.types.hypothesis import SingleHypothesis  # noqa: E402
from stonesoup.types.state import GaussianState, State  # noqa: E402
from stonesoup.types.track import Track  # noqa: E402

from uavisac.design.p1_plane import DEFAULT_TOL_M  # noqa: E402
from uavisac.estimation.ekf_plane import (
    NADIR_SIGMAS,  # noqa: E402
    PlaneExtendedKalmanFilter,  # noqa: E402
)
from uavisac.interop.stonesoup import (  # noqa: E402
    UavisacDesignManager,
    UavisacIteratedKalmanUpdater,
    UavisacKalmanUpdater,
    UavisacRadar,
    UavisacRadarModel,
    WeightedPCRBReward,
    measurement_scale,
    to_model_units,
    transition_model,
    uav_platform,
)
from uavisac.model.motion import process_noise_cov, transition_matrix  # noqa: E402
from uavisac.model.plane import plane_measurement, plane_noise_variances  # noqa: E402
from uavisac.params import ParameterError, SystemParams  # noqa: E402
from uavisac.simulation.scenario import Scenario  # noqa: E402
from uavisac.simulation.simulator import simulate  # noqa: E402

PARAMS = SystemParams()
T0 = datetime.datetime(2026, 1, 1)
DT = datetime.timedelta(seconds=PARAMS.slot_s)
#: Stone Soup's (x, v_x, y, v_y) positions of uavisac's (x, y, v_x, v_y).
PERM = [0, 2, 1, 3]
NAMES = ["x", "y", "vx", "vy"]
SLOTS = 60


@lru_cache
def _trace(seed=3, slots=SLOTS):
    return simulate(PARAMS, Scenario(geometry="plane", slots=slots), policy="proposed",
                    seed=seed)


def _cov(c, n):
    """uavisac's posterior of slot n in Stone Soup's state order."""
    m = np.empty((4, 4))
    for i in range(4):
        for j in range(i, 4):
            m[i, j] = m[j, i] = c(f"cov_{NAMES[i]}_{NAMES[j]}")[n]
    return m[np.ix_(PERM, PERM)]


def _abs_state(c, n):
    """uavisac's relative posterior mean of slot n as an absolute Stone Soup state vector."""
    return np.array([c("est_x_m")[n] + c("uav_x_m")[n], c("est_vx_mps")[n] + c("uav_vx_mps")[n],
                     c("est_y_m")[n] + c("uav_y_m")[n],
                     c("est_vy_mps")[n] + c("uav_vy_mps")[n]])


def _meas(c, n):
    return np.array([c("meas_elev_rad")[n], c("meas_azim_rad")[n], c("meas_delay_s")[n],
                     c("meas_doppler_hz")[n]])


def _model_at_slot(c, n, units="scaled"):
    return UavisacRadarModel(
        params=PARAMS, units=units,
        sensor_position=[c("uav_x_m")[n], c("uav_y_m")[n], c("altitude_m")[n]],
        sensor_velocity=[c("uav_vx_mps")[n], c("uav_vy_mps")[n], c("uav_vz_mps")[n]])


def _errors(state, c, n):
    """max |Δmean| / σ and max |ΔP_ij| / (σ_i σ_j) against uavisac's posterior of slot n."""
    ref_m = _abs_state(c, n)
    ref_p = _cov(c, n)
    sd = np.sqrt(np.diag(ref_p))
    em = np.max(np.abs(np.asarray(state.state_vector, dtype=float).ravel() - ref_m) / sd)
    ec = np.max(np.abs(np.asarray(state.covar, dtype=float) - ref_p) / np.outer(sd, sd))
    return em, ec


def _away_from_nadir(c):
    """No slot of the trace used the plane EKF's direction-cosine branch (prediction within
    NADIR_SIGMAS σ of ρ = 0; m00 + m11 <= trace M_p)."""
    rho2 = c("pred_x_m")[1:] ** 2 + c("pred_y_m")[1:] ** 2
    return bool(np.all(rho2 > NADIR_SIGMAS ** 2 * c("trace_Mp")[1:]))


# ----------------------------------------------------------------------------- the model
def test_transition_model_is_uavisacs_motion_model():
    tm = transition_model(PARAMS)
    f = tm.matrix(time_interval=DT)
    q = tm.covar(time_interval=DT)
    g = transition_matrix(PARAMS.slot_s)
    qs = process_noise_cov(PARAMS.slot_s, PARAMS.process_noise)
    for ax in (slice(0, 2), slice(2, 4)):
        np.testing.assert_allclose(f[ax, ax], g, rtol=1e-15)
        np.testing.assert_allclose(q[ax, ax], qs, rtol=1e-15)
    assert np.all(f[0:2, 2:4] == 0) and np.all(q[0:2, 2:4] == 0)


def _states():
    rng = np.random.default_rng(5)
    for _ in range(5):
        obj = rng.normal(0, 40, 6)
        obj[1::2] = rng.normal(0, 8, 3)  # velocities
        obj[4] = rng.uniform(-5, 5)
        sp = np.array([rng.normal(0, 30), rng.normal(0, 30), rng.uniform(30, 120)])
        sv = rng.normal(0, 10, 3)
        yield obj, sp, sv


@pytest.mark.parametrize("units", ["scaled", "si"])
def test_function_is_plane_measurement_of_the_relative_state(units):
    k = PARAMS.constants()
    scale = measurement_scale(PARAMS, units)
    for obj, sp, sv in _states():
        for ndim in (4, 6):
            o = obj if ndim == 6 else obj[:4]
            mm = UavisacRadarModel(ndim_state=ndim, params=PARAMS, units=units,
                                   sensor_position=sp, sensor_velocity=sv)
            zo, vzo = (obj[4], obj[5]) if ndim == 6 else (0.0, 0.0)
            ref = np.array(plane_measurement(o[0] - sp[0], o[2] - sp[1], o[1] - sv[0],
                                             o[3] - sv[1], sp[2] - zo, sv[2] - vzo, k))
            got = np.asarray(mm.function(State(StateVector(o))), dtype=float).ravel()
            np.testing.assert_allclose(got, ref * scale, rtol=1e-13)
            # the physical meaning of the scaled units: range and range rate
            if units == "scaled":
                r = np.array([o[0] - sp[0], o[2] - sp[1], zo - sp[2]])
                v = np.array([o[1] - sv[0], o[3] - sv[1], vzo - sv[2]])
                np.testing.assert_allclose(got[2:], [np.linalg.norm(r),
                                                     r @ v / np.linalg.norm(r)], rtol=1e-12)


@pytest.mark.parametrize("units", ["scaled", "si"])
def test_jacobian_matches_central_differences(units):
    for obj, sp, sv in _states():
        for ndim in (4, 6):
            o = obj if ndim == 6 else obj[:4]
            mm = UavisacRadarModel(ndim_state=ndim, params=PARAMS, units=units,
                                   sensor_position=sp, sensor_velocity=sv)
            jac = mm.jacobian(State(StateVector(o)))
            fd = np.empty_like(jac)
            for j in range(ndim):
                e = np.zeros(ndim)
                e[j] = 1e-5 * max(1.0, abs(o[j]))
                hp = np.asarray(mm.function(State(StateVector(o + e))), dtype=float).ravel()
                hm = np.asarray(mm.function(State(StateVector(o - e))), dtype=float).ravel()
                fd[:, j] = (hp - hm) / (2 * e[j])
            scale = np.abs(jac).max(axis=1, keepdims=True)
            np.testing.assert_allclose(jac / scale, fd / scale, atol=1e-7)


def test_noise_is_uavisacs_at_the_given_state_and_at_state_rebuilds_it():
    k = PARAMS.constants()
    obj, sp, sv = next(_states())
    o = obj[:4]
    mm = UavisacRadarModel(params=PARAMS, sensor_position=sp, sensor_velocity=sv,
                           noise_state=StateVector(o))
    var = np.array(plane_noise_variances(o[0] - sp[0], o[2] - sp[1], sp[2], k))
    np.testing.assert_allclose(np.diag(mm.covar()), var * measurement_scale(PARAMS) ** 2,
                               rtol=1e-14)
    o2 = o + np.array([30.0, 0.0, -20.0, 0.0])
    m2 = mm.at_state(State(StateVector(o2)))
    var2 = np.array(plane_noise_variances(o2[0] - sp[0], o2[2] - sp[1], sp[2], k))
    np.testing.assert_allclose(np.diag(m2.covar()), var2 * measurement_scale(PARAMS) ** 2,
                               rtol=1e-14)
    # same geometry otherwise
    np.testing.assert_array_equal(np.asarray(m2.function(State(StateVector(o2)))),
                                  np.asarray(mm.function(State(StateVector(o2)))))
    with pytest.raises(ValueError, match="at_state"):
        UavisacRadarModel(params=PARAMS, sensor_position=sp).covar()


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ParameterError, match="units='cm'"):
        UavisacRadarModel(params=PARAMS, sensor_position=[0, 0, 50], units="cm")
    with pytest.raises(ParameterError, match="sensor_position"):
        UavisacRadarModel(params=PARAMS, sensor_position=[0, 50])
    with pytest.raises(ParameterError, match="rho = 0"):
        UavisacRadarModel(params=PARAMS, sensor_position=[1.0, 2.0, 50.0],
                          noise_state=StateVector([1.0, 0.0, 2.0, 0.0]))
    with pytest.raises(ParameterError, match="ndim_state=5"):
        UavisacRadarModel(ndim_state=5, params=PARAMS, sensor_position=[0, 0, 50])
    with pytest.raises(ParameterError, match="linearisations=1"):
        UavisacIteratedKalmanUpdater(linearisations=1)


# ------------------------------------------------------- equivalence on a simulate trace
def _replay(updater, units="scaled", slots=SLOTS):
    """Stone Soup's EKF predictor and ``updater`` on the measurements of the trace; the
    worst errors against uavisac's posterior (in posterior standard deviations)."""
    res = _trace()
    c = res.column
    predictor = ExtendedKalmanPredictor(transition_model(PARAMS))
    state = GaussianState(StateVector(_abs_state(c, 0)), _cov(c, 0), timestamp=T0)
    worst_m = worst_c = 0.0
    for n in range(1, slots + 1):
        ts = T0 + n * DT
        pred = predictor.predict(state, timestamp=ts)
        mm = _model_at_slot(c, n, units)  # no noise: the updater builds it at the prediction
        det = Detection(mm._typed_vector() + StateVector(to_model_units(_meas(c, n), PARAMS,
                                                                        units)),
                        timestamp=ts, measurement_model=mm)
        state = updater.update(SingleHypothesis(pred, det))
        em, ec = _errors(state, c, n)
        worst_m, worst_c = max(worst_m, em), max(worst_c, ec)
    return worst_m, worst_c


def test_trace_stays_away_from_the_nadir():
    assert _away_from_nadir(_trace().column)


def test_iterated_updater_on_a_simulate_trace_gives_uavisacs_posterior():
    # measured: mean 2.6e-11 σ, covariance 1.4e-10 σσ (scaled units)
    em, ec = _replay(UavisacIteratedKalmanUpdater())
    assert em < 1e-9 and ec < 1e-9, (em, ec)


def test_si_units_lose_digits_but_stay_close():
    # measured: mean 2.6e-11 σ, covariance 1.1e-9 σσ: the covariance form in SI units
    em, ec = _replay(UavisacIteratedKalmanUpdater(), units="si")
    assert em < 1e-9 and ec < 1e-8, (em, ec)


def test_the_noise_must_be_at_the_prediction():
    """The test above can fail: with the noise left at the true state (Stone Soup's
    IteratedKalmanUpdater on the detection as the sensor makes it) the posterior differs."""
    from stonesoup.updater.kalman import IteratedKalmanUpdater

    res = _trace()
    c = res.column
    predictor = ExtendedKalmanPredictor(transition_model(PARAMS))
    state = GaussianState(StateVector(_abs_state(c, 0)), _cov(c, 0), timestamp=T0)
    ts = T0 + DT
    pred = predictor.predict(state, timestamp=ts)
    truth = State(StateVector([c("object_x_m")[1], c("object_vx_mps")[1], c("object_y_m")[1],
                               c("object_vy_mps")[1]]))
    mm = _model_at_slot(c, 1).at_state(truth)
    det = Detection(mm._typed_vector() + StateVector(to_model_units(_meas(c, 1), PARAMS)),
                    timestamp=ts, measurement_model=mm)
    upd = IteratedKalmanUpdater(tolerance=-np.inf, max_iterations=2)
    with pytest.warns(UserWarning, match="did not converge"):
        post = upd.update(SingleHypothesis(pred, det))
    _, ec = _errors(post, c, 1)
    assert ec > 1e-6


def test_ekf_updater_is_uavisacs_one_linearisation_filter():
    """UavisacKalmanUpdater (Stone Soup's EKF updater) against uavisac's plane EKF with one
    linearisation, both fed the trace's measurements and UAV motion."""
    res = _trace()
    c = res.column
    names = ["x", "y", "vx", "vy"]
    m0 = np.array([[c(f"cov_{names[min(i, j)]}_{names[max(i, j)]}")[0] for j in range(4)]
                   for i in range(4)])
    rel0 = [c("est_x_m")[0], c("est_y_m")[0], c("est_vx_mps")[0], c("est_vy_mps")[0]]
    filt = PlaneExtendedKalmanFilter(PARAMS, rel0, m0, iterations=1)
    predictor = ExtendedKalmanPredictor(transition_model(PARAMS))
    updater = UavisacKalmanUpdater()
    state = GaussianState(StateVector(_abs_state(c, 0)), _cov(c, 0), timestamp=T0)
    dt = PARAMS.slot_s
    worst = 0.0
    for n in range(1, 31):
        dvx = c("uav_vx_mps")[n] - c("uav_vx_mps")[n - 1]
        dvy = c("uav_vy_mps")[n] - c("uav_vy_mps")[n - 1]
        filt.predict(dvx * dt, dvx, dvy * dt, dvy)
        filt.update(_meas(c, n), altitude_m=c("altitude_m")[n], vz_mps=c("uav_vz_mps")[n])
        ts = T0 + n * DT
        mm = _model_at_slot(c, n)
        det = Detection(mm._typed_vector() + StateVector(to_model_units(_meas(c, n), PARAMS)),
                        timestamp=ts, measurement_model=mm)
        state = updater.update(SingleHypothesis(predictor.predict(state, timestamp=ts), det))
        s = np.asarray(state.state_vector, dtype=float).ravel()
        rel = np.array([s[0] - c("uav_x_m")[n], s[2] - c("uav_y_m")[n],
                        s[1] - c("uav_vx_mps")[n], s[3] - c("uav_vy_mps")[n]])
        p = filt.P
        sd = np.sqrt(np.diag(p))
        cov = np.asarray(state.covar, dtype=float)[np.ix_(PERM, PERM)]
        worst = max(worst, np.max(np.abs(rel - filt.s) / sd),
                    np.max(np.abs(cov - p) / np.outer(sd, sd)))
    # measured 1.2e-10 and 1.5e-9 on the traces of two revisions of the plane solver that
    # agree to 1e-8 m per design: the covariance-form update's rounding depends on the states
    assert worst < 1e-8, worst


# ------------------------------------------------------------- closed loop with the manager
def _closed_loop(slots=SLOTS):
    """Stone Soup's loop (manager → fly → measure → predict → update) on the trace's truth,
    the trace's measurement noise replayed; per slot: the manager's design and reward, the UAV
    state, the errors against uavisac."""
    res = _trace()
    c = res.column
    k = PARAMS.constants()
    radar = UavisacRadar(params=PARAMS)
    uav = uav_platform(PARAMS, [c("uav_x_m")[0], c("uav_y_m")[0], c("altitude_m")[0]],
                       [c("uav_vx_mps")[0], c("uav_vy_mps")[0], 0.0], T0, sensors=[radar])
    predictor = ExtendedKalmanPredictor(transition_model(PARAMS))
    manager = UavisacDesignManager(predictor=predictor, params=PARAMS, platforms={uav})
    updater = UavisacIteratedKalmanUpdater()
    track = Track([GaussianState(StateVector(_abs_state(c, 0)), _cov(c, 0), timestamp=T0)])
    scale = measurement_scale(PARAMS)
    rows = []
    for n in range(1, slots + 1):
        ts = T0 + n * DT
        (config,) = manager.choose_actions({track}, ts)
        reward = manager.reward_function(config, {track}, ts)
        for actionable, actions in config.items():
            actionable.add_actions(actions)
            actionable.act(ts)
        d = manager.last_design
        truth = GroundTruthState([c("object_x_m")[n], c("object_vx_mps")[n],
                                  c("object_y_m")[n], c("object_vy_mps")[n]], timestamp=ts)
        h_true = np.array(plane_measurement(c("rel_x_m")[n], c("rel_y_m")[n],
                                            c("rel_vx_mps")[n], c("rel_vy_mps")[n],
                                            c("altitude_m")[n], c("uav_vz_mps")[n], k))
        (det,) = radar.measure({truth}, noise=(_meas(c, n) - h_true) * scale)
        track.append(updater.update(SingleHypothesis(predictor.predict(track.state,
                                                                       timestamp=ts), det)))
        rows.append((n, d, reward, np.asarray(uav.position, dtype=float).ravel(),
                     np.asarray(uav.velocity, dtype=float).ravel(), _errors(track.state, c, n)))
    return c, rows


@lru_cache
def _closed_loop_cached():
    return _closed_loop()


def test_closed_loop_with_the_manager_reproduces_uavisacs_closed_loop():
    """Designs equal uavisac's to 8e-9 m (measured 7.9e-10 m: the inputs differ in the last
    bits, Stone Soup's matrix-product prediction and covariance-form update against
    uavisac's, and the (P1) solver's exact-derivative Newton ends on the optimum to ~1e-9 m);
    the posteriors then agree to 1e-9 σ and 3e-9 σσ (measured 7.5e-11 and 2.8e-10: 10×;
    6.5e-8 σ with the earlier finite-difference Newton and its 1e-6 m stop)."""
    c, rows = _closed_loop_cached()
    tol_m = 8e-9
    for n, d, _, pos, vel, (em, ec) in rows:
        assert abs(d.x_m - c("design_x_m")[n]) < tol_m
        assert abs(d.y_m - c("design_y_m")[n]) < tol_m
        assert d.qos_ok == bool(c("qos_ok")[n])
        np.testing.assert_allclose(pos, [c("uav_x_m")[n], c("uav_y_m")[n], c("altitude_m")[n]],
                                   rtol=0, atol=tol_m)
        # the platform reports its real velocity (Doppler), uavisac's v_A,n
        np.testing.assert_allclose(vel, [c("uav_vx_mps")[n], c("uav_vy_mps")[n],
                                         c("uav_vz_mps")[n]], rtol=0, atol=tol_m / 0.2)
        assert em < 1e-9 and ec < 3e-9, (n, em, ec)


def test_reward_of_the_design_is_uavisacs_predicted_pcrb():
    c, rows = _closed_loop_cached()
    for n, _, reward, *_ in rows:
        np.testing.assert_allclose(-reward, c("pcrb_weighted_pred")[n], rtol=1e-8)


def test_manager_design_beats_stone_soups_brute_force_over_the_action_grid():
    """Stone Soup's BruteForceSensorManager with the same (P1) reward over the UAV's action
    sample (hover + 16 points of the speed disc) never finds a better action than the design
    (QoS holds at every sample point of this slot: the disc is large here)."""
    res = _trace()
    c = res.column
    predictor = ExtendedKalmanPredictor(transition_model(PARAMS))
    reward = WeightedPCRBReward(predictor=predictor, params=PARAMS)
    for n in (5, 20, 40):
        ts = T0 + n * DT
        uav = uav_platform(PARAMS, [c("uav_x_m")[n - 1], c("uav_y_m")[n - 1],
                                    c("altitude_m")[n - 1]],
                           [c("uav_vx_mps")[n - 1], c("uav_vy_mps")[n - 1], 0.0], ts - DT)
        track = Track([GaussianState(StateVector(_abs_state(c, n - 1)), _cov(c, n - 1),
                                     timestamp=ts - DT)])
        ours = UavisacDesignManager(predictor=predictor, params=PARAMS, platforms={uav})
        (cfg,) = ours.choose_actions({track}, ts)
        brute = BruteForceSensorManager(platforms={uav}, reward_function=reward)
        (bcfg,) = brute.choose_actions({track}, ts)
        assert reward(cfg, {track}, ts) >= reward(bcfg, {track}, ts)


# ------------------------------------------------------------------------------- the UAV
def test_uav_reports_its_real_velocity_and_enforces_the_speed_limit():
    uav = uav_platform(PARAMS, [0.0, 0.0, 50.0], [3.0, 0.0, 0.0], T0)
    (gen,) = uav.actions(T0 + DT)
    assert gen.default_action.target_value[0] == 0.0  # hover
    step = PARAMS.max_speed_mps * PARAMS.slot_s
    target = StateVector([0.6 * step, -0.7 * step, 50.0])
    assert target in gen
    assert StateVector([step, step, 50.0]) not in gen
    assert StateVector([0.0, 0.0, 51.0]) not in gen  # max_climb_mps = 0: altitude fixed
    uav.add_actions([next(a for a in gen if float(a.target_value[0]) != 0.0)])
    uav.act(T0 + DT)
    v = np.asarray(uav.velocity, dtype=float).ravel()
    np.testing.assert_allclose(np.hypot(v[0], v[1]), PARAMS.max_speed_mps, rtol=1e-12)
    uav.add_actions([type(gen.default_action)(generator=gen, end_time=T0 + 2 * DT,
                                              target_value=StateVector([9e3, 0.0, 50.0]))])
    with pytest.raises(ParameterError, match="max_speed_mps"):
        uav.act(T0 + 2 * DT)
    uav.act(T0 + 2 * DT)  # no action: hover
    np.testing.assert_array_equal(np.asarray(uav.velocity, dtype=float).ravel(), 0.0)


def test_climbing_uav_respects_the_climb_limits():
    p = SystemParams(max_climb_mps=5.0, min_altitude_m=40.0, max_altitude_m=60.0)
    uav = uav_platform(p, [0.0, 0.0, 59.5], [0.0, 0.0, 0.0], T0)
    (gen,) = uav.actions(T0 + DT)
    assert gen.altitude_range == (58.5, 60.0)
    assert StateVector([0.0, 0.0, 60.0]) in gen
    assert StateVector([0.0, 0.0, 60.5]) not in gen


# ------------------------------------------------------------------------------ example
def test_stonesoup_example_runs_and_writes_its_figure(tmp_path):
    import importlib.util as iu

    path = Path(__file__).resolve().parent.parent / "examples" / "stonesoup_tracking.py"
    spec = iu.spec_from_file_location("stonesoup_tracking", path)
    mod = iu.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with warnings.catch_warnings():
        # a NaN anywhere (a covariance that lost its positive definiteness) fails the test
        warnings.simplefilter("error", RuntimeWarning)
        out = mod.main(tmp_path, steps=60)
    again = mod.main(tmp_path / "again", steps=60)
    np.testing.assert_array_equal(again["ospa_m"], out["ospa_m"])  # same seed, same run
    assert (tmp_path / "stonesoup_tracking.png").stat().st_size > 10_000
    ospa = np.asarray(out["ospa_m"])
    assert ospa.shape == (61,) and np.all(np.isfinite(ospa))
    # both objects tracked: after the start, OSPA far below its cut-off
    assert np.median(ospa[10:]) < 0.2 * out["ospa_cutoff_m"]
    assert out["n_tracks"] == 2
    # the served object A stays at centimetres; B, left behind, is known worse
    sd_a, sd_b = out["pos_sd_m"]
    assert np.all(sd_a[5:] < 0.05) and sd_b[-1] > 5 * sd_a[-1]


def test_six_dimensional_states_give_the_planar_design_and_reward():
    """An object state with z = v_z = 0 in 6-D: the manager's design and the reward equal
    the 4-D ones; with the z axis (almost) known, so does the update's horizontal block (with
    an uncertain z the Doppler is shared between v_x, v_y and v_z: another filter)."""
    from stonesoup.models.transition.linear import (
        CombinedLinearGaussianTransitionModel,
        ConstantVelocity,
    )

    res = _trace()
    c = res.column
    n = 10
    ts = T0 + n * DT
    s4 = _abs_state(c, n - 1)
    p4 = _cov(c, n - 1)
    s6 = np.array([s4[0], s4[1], s4[2], s4[3], 0.0, 0.0])
    p6 = np.zeros((6, 6))
    p6[:4, :4] = p4
    p6[4:, 4:] = np.diag([1e-12, 1e-12])
    out = []
    for ndim, s, p in ((4, s4, p4), (6, s6, p6)):
        uav = uav_platform(PARAMS, [c("uav_x_m")[n - 1], c("uav_y_m")[n - 1],
                                    c("altitude_m")[n - 1]],
                           [c("uav_vx_mps")[n - 1], c("uav_vy_mps")[n - 1], 0.0], ts - DT,
                           sensors=[UavisacRadar(params=PARAMS, ndim_state=ndim)])
        tm = transition_model(PARAMS, ndim)
        if ndim == 6:  # the z axis stays (almost) known
            tm = CombinedLinearGaussianTransitionModel(list(tm.model_list[:2])
                                                       + [ConstantVelocity(1e-12)])
        predictor = ExtendedKalmanPredictor(tm)
        track = Track([GaussianState(StateVector(s), p, timestamp=ts - DT)])
        manager = UavisacDesignManager(predictor=predictor, params=PARAMS, platforms={uav})
        (cfg,) = manager.choose_actions({track}, ts)
        reward = manager.reward_function(cfg, {track}, ts)
        for a, acts in cfg.items():
            a.add_actions(acts)
            a.act(ts)
        (radar,) = uav.sensors
        # the truth near the prediction (as a consistent measurement is)
        xp = np.asarray(predictor.predict(track.state, timestamp=ts).state_vector,
                        dtype=float).ravel()
        truth = GroundTruthState(np.concatenate([xp[:4] + 0.01, s[4:]]), timestamp=ts)
        (det,) = radar.measure({truth}, noise=False)
        post = UavisacIteratedKalmanUpdater().update(
            SingleHypothesis(predictor.predict(track.state, timestamp=ts), det))
        out.append((np.asarray(uav.position, dtype=float).ravel(), reward,
                    np.asarray(post.state_vector, dtype=float).ravel()[:4],
                    np.asarray(post.covar, dtype=float)[:4, :4]))
    (u4, r4, m4, c4), (u6, r6, m6, c6) = out
    np.testing.assert_allclose(u6, u4, rtol=0, atol=DEFAULT_TOL_M)
    np.testing.assert_allclose(r6, r4, rtol=1e-9)
    sd = np.sqrt(np.diag(c4))
    assert np.max(np.abs(m6 - m4) / sd) < 1e-4
    assert np.max(np.abs(c6 - c4) / np.outer(sd, sd)) < 1e-4
