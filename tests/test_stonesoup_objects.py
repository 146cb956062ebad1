"""The Stone Soup manager, reward and radar for several objects (issue 18,
``uavisac.interop.stonesoup``): the manager's joint design (displacement, altitude, power
shares) against uavisac's objects closed loop (a ``simulate`` trace of three objects, run by
``simulation.objects_loop.objects_slot``), Stone Soup's updater fed that trace's measurements
at each object's share against uavisac's posteriors, the reward at the design against the
design's objective value, the design against a grid of actions under the reward, the radar
model's noise at a share, and bad input.

Expected values come from uavisac's closed loop (another code path: its own prediction,
context and policy framework, compiled equations in Python), from the plane's noise
variances divided by the share, and from the reward's block algebra (the design's value is
computed by the rational form of ``design.objects``).
"""

from __future__ import annotations

import datetime
import importlib.util
import os
from functools import lru_cache

import numpy as np
import pytest

if importlib.util.find_spec("stonesoup") is None:  # pragma: no cover
    if os.environ.get("UAVISAC_ALLOW_NO_STONESOUP"):
        pytest.skip("stonesoup is not installed (UAVISAC_ALLOW_NO_STONESOUP set)",
                    allow_module_level=True)
    raise ImportError("tests/test_stonesoup_objects.py needs Stone Soup: pip install -e "
                      "'.[test,stonesoup]' (or set UAVISAC_ALLOW_NO_STONESOUP=1 to skip)")

from stonesoup.predictor.kalman import ExtendedKalmanPredictor  # noqa: E402
from stonesoup.types.array import StateVector  # noqa: E402
from stonesoup.types.groundtruth import GroundTruthState  # noqa: E402
from stonesoup.types.hypothesis import SingleHypothesis  # noqa: E402
from stonesoup.types.state import GaussianState, State  # noqa: E402
from stonesoup.types.track import Track  # noqa: E402

from uavisac.interop.stonesoup import (  # noqa: E402
    FlyToAction,
    UavisacDesignManager,
    UavisacIteratedKalmanUpdater,
    UavisacRadar,
    UavisacRadarModel,
    WeightedPCRBReward,
    measurement_scale,
    transition_model,
    uav_platform,
)
from uavisac.model.plane import plane_measurement, plane_noise_variances  # noqa: E402
from uavisac.params import ParameterError, SystemParams  # noqa: E402
from uavisac.simulation.scenario import Scenario  # noqa: E402
from uavisac.simulation.simulator import simulate  # noqa: E402

PARAMS = SystemParams()
ALPHA = 0.5
T0 = datetime.datetime(2026, 1, 1)
DT = datetime.timedelta(seconds=PARAMS.slot_s)
PERM = [0, 2, 1, 3]  # Stone Soup's (x, v_x, y, v_y) positions of uavisac's (x, y, v_x, v_y)
NAMES = ["x", "y", "vx", "vy"]
SLOTS = 4
#: Three objects (as tests/test_objects_tracker.py): unequal ranges, one turning, weights.
OBJECTS = (
    {"x_m": 0.0, "y_m": 0.0, "vx_mps": 10.0, "vy_mps": 0.0, "turn_rate_dps": 3.0},
    {"x_m": 30.0, "y_m": 5.0, "vx_mps": -5.0, "vy_mps": 2.0, "weight": 2.0},
    {"x_m": -25.0, "y_m": 35.0, "vx_mps": 4.0, "vy_mps": -6.0, "prior_std_pos_m": 2.0},
)
#: (M, policy, served object, objective) of the cross-checks.
CASES = [(3, "proposed", 0, "sum"), (3, "proposed", 1, "max"), (2, "uniform", 1, "sum")]


@lru_cache
def _trace(m, policy, served, objective):
    """uavisac's objects closed loop: rows[n, k, column] (slot n, object k)."""
    scen = Scenario(geometry="objects", slots=SLOTS, objects=OBJECTS[:m],
                    served_object=served, objective=objective)
    r = simulate(PARAMS, scen, policy, ALPHA, seed=4, trial=1)
    col = {name: i for i, (name, _) in enumerate(r.schema.columns)}
    return r.trace.reshape(SLOTS + 1, m, r.trace.shape[1]), col


def _cov(row, col):
    m = np.empty((4, 4))
    for i in range(4):
        for j in range(i, 4):
            m[i, j] = m[j, i] = row[col[f"cov_{NAMES[i]}_{NAMES[j]}"]]
    return m[np.ix_(PERM, PERM)]


def _abs_state(row, col):
    """An object's relative posterior mean as an absolute Stone Soup state vector."""
    g = lambda name: row[col[name]]  # noqa: E731
    return np.array([g("est_x_m") + g("uav_x_m"), g("est_vx_mps") + g("uav_vx_mps"),
                     g("est_y_m") + g("uav_y_m"), g("est_vy_mps") + g("uav_vy_mps")])


def _weights(m):
    return [o.get("weight", 1.0) for o in OBJECTS[:m]]


@lru_cache
def _closed_loop(m, policy, served, objective):
    """Stone Soup's loop (manager -> fly -> measure at each object's share -> predict ->
    update) on the trace's truths with the trace's measurement noise; per slot the
    manager's design, shares and reward, the UAV's position and each track's posterior."""
    rows, col = _trace(m, policy, served, objective)
    k = PARAMS.constants()
    r0 = rows[0]
    radar = UavisacRadar(params=PARAMS)
    uav = uav_platform(PARAMS, [r0[0, col["uav_x_m"]], r0[0, col["uav_y_m"]],
                                r0[0, col["altitude_m"]]],
                       [r0[0, col["uav_vx_mps"]], r0[0, col["uav_vy_mps"]], 0.0], T0,
                       sensors=[radar])
    predictor = ExtendedKalmanPredictor(transition_model(PARAMS))
    tracks = [Track([GaussianState(StateVector(_abs_state(r0[i], col)), _cov(r0[i], col),
                                   timestamp=T0)]) for i in range(m)]
    weights = {t.id: w for t, w in zip(tracks, _weights(m), strict=True)}
    served_track = tracks[served]
    manager = UavisacDesignManager(predictor=predictor, params=PARAMS, platforms={uav},
                                   policy=policy, alpha=ALPHA, objective=objective,
                                   weights=weights, track_selector=lambda _: served_track)
    updater = UavisacIteratedKalmanUpdater()
    scale = measurement_scale(PARAMS)
    out = []
    for n in range(1, SLOTS + 1):
        ts = T0 + n * DT
        (config,) = manager.choose_actions(tracks, ts)
        reward = manager.reward_function(config, tracks, ts)
        (action,) = next(iter(config.values()))
        for actionable, actions in config.items():
            actionable.add_actions(actions)
            actionable.act(ts)
        shares = dict(manager.last_shares)
        row = rows[n]
        truths, noise = {}, {}
        for i, t in enumerate(tracks):
            g = lambda name, r=row[i]: r[col[name]]  # noqa: E731
            truth = GroundTruthState([g("object_x_m"), g("object_vx_mps"), g("object_y_m"),
                                      g("object_vy_mps")], timestamp=ts)
            truths[t.id] = truth
            if shares[t.id] > 0:
                h_true = np.array(plane_measurement(g("rel_x_m"), g("rel_y_m"),
                                                    g("rel_vx_mps"), g("rel_vy_mps"),
                                                    g("altitude_m"), g("uav_vz_mps"), k))
                y = np.array([g("meas_elev_rad"), g("meas_azim_rad"), g("meas_delay_s"),
                              g("meas_doppler_hz")])
                noise[truth] = (y - h_true) * scale
        by_truth = {truths[t.id]: shares[t.id] for t in tracks}
        dets = radar.measure(list(truths.values()), noise=noise, shares=by_truth)
        det_of = {id(d.groundtruth_path): d for d in dets}
        for t in tracks:
            pred = predictor.predict(t.state, timestamp=ts)
            det = det_of.get(id(truths[t.id]))
            t.append(pred if det is None else updater.update(SingleHypothesis(pred, det)))
        out.append((n, manager.last_design, [shares[t.id] for t in tracks], reward,
                    np.asarray(uav.position, dtype=float).ravel(), action,
                    [(np.asarray(t.state.state_vector, dtype=float).ravel(),
                      np.asarray(t.state.covar, dtype=float)) for t in tracks]))
    return rows, col, out


@pytest.mark.parametrize("case", CASES)
def test_manager_reproduces_uavisacs_objects_closed_loop(case):
    """Designs (UAV position, altitude), shares and posteriors equal uavisac's objects
    closed loop, every slot: the design to 1e-6 m, the shares to 1e-6, the posteriors to
    1e-6 σ. Measured with the fast joint design (its Newton on an upper-bound Hessian
    converges linearly and stops at a 1 mm step, so the rounding differences of the
    compiled loop and of the manager's call move its end point): "sum" cases 1.7e-9 m,
    2.2e-11, mean 1.4e-9 σ, covariance 2.7e-9 σσ; the "max" case 2.0e-7 m, 2.4e-9,
    6.6e-8 σ, 1.8e-7 σσ."""
    m, policy, served, objective = case
    rows, col, out = _closed_loop(*case)
    some_share_below_one = False
    for n, d, shares, _, pos, _, post in out:
        row = rows[n]
        np.testing.assert_allclose(pos, [row[0, col["uav_x_m"]], row[0, col["uav_y_m"]],
                                         row[0, col["altitude_m"]]], rtol=0, atol=1e-6)
        np.testing.assert_allclose(shares, row[:, col["power_share"]], rtol=0, atol=1e-6)
        assert d.qos_ok == bool(row[0, col["qos_ok"]])
        assert sum(shares) == pytest.approx(1.0, abs=1e-12)
        some_share_below_one |= min(shares) < 0.99
        for i, (mean, cov) in enumerate(post):
            ref_m = _abs_state(row[i], col)
            ref_p = _cov(row[i], col)
            sd = np.sqrt(np.diag(ref_p))
            assert np.max(np.abs(mean - ref_m) / sd) < 1e-6, (n, i)
            assert np.max(np.abs(cov - ref_p) / np.outer(sd, sd)) < 1e-6, (n, i)
    assert some_share_below_one  # the shares matter (the noise is not the full-power one)
    if policy == "uniform":
        np.testing.assert_allclose(out[0][2], 1.0 / m, rtol=1e-15)


@pytest.mark.parametrize("case", CASES)
def test_reward_at_the_design_is_minus_the_designs_objective(case):
    _, _, out = _closed_loop(*case)
    for _, d, shares, reward, _, action, _ in out:
        assert d.qos_ok
        np.testing.assert_allclose(-reward, d.value, rtol=1e-9)
        assert list(action.power_shares.values()) == shares


def _slot_setup(case, n):
    """The UAV, the tracks and the manager of slot n of the trace (its state at n - 1)."""
    m, policy, served, objective = case
    rows, col = _trace(*case)
    r = rows[n - 1]
    ts = T0 + n * DT
    uav = uav_platform(PARAMS, [r[0, col["uav_x_m"]], r[0, col["uav_y_m"]],
                                r[0, col["altitude_m"]]],
                       [r[0, col["uav_vx_mps"]], r[0, col["uav_vy_mps"]], 0.0], ts - DT)
    tracks = [Track([GaussianState(StateVector(_abs_state(r[i], col)), _cov(r[i], col),
                                   timestamp=ts - DT)]) for i in range(m)]
    weights = {t.id: w for t, w in zip(tracks, _weights(m), strict=True)}
    served_track = tracks[served]
    predictor = ExtendedKalmanPredictor(transition_model(PARAMS))
    manager = UavisacDesignManager(predictor=predictor, params=PARAMS, platforms={uav},
                                   policy=policy, alpha=ALPHA, objective=objective,
                                   weights=weights, track_selector=lambda _: served_track)
    return uav, tracks, manager, ts, served_track


@pytest.mark.parametrize("case", CASES[:2])
def test_design_beats_a_grid_of_actions_under_the_reward(case):
    """The reward of the manager's action is >= that of every action of a grid over the
    speed disc (each with the exact allocation at its target, the reward's default) and
    of random shares at the design's target (above the served track's QoS share)."""
    uav, tracks, manager, ts, served_track = _slot_setup(case, 2)
    (cfg,) = manager.choose_actions(tracks, ts)
    reward = manager.reward_function
    ours = reward(cfg, tracks, ts)
    (gen,) = uav.actions(ts)
    p = np.asarray(uav.position, dtype=float).ravel()
    r = PARAMS.max_speed_mps * PARAMS.slot_s
    grid = [a.target_value for a in gen]
    for gx in np.linspace(-r, r, 13):
        for gy in np.linspace(-r, r, 13):
            if gx * gx + gy * gy <= r * r:
                grid.append(StateVector(p + [gx, gy, 0.0]))
    n_finite = 0
    for target in grid:
        a = FlyToAction(generator=gen, end_time=ts, target_value=target)
        v = reward({uav: [a]}, tracks, ts)
        n_finite += np.isfinite(v)
        assert ours >= v * (1 + 1e-12) if v < 0 else True, (target, ours, v)
    assert n_finite >= 0.8 * len(grid)
    # other shares at the design's target
    (action,) = cfg[uav]
    k = PARAMS.constants()
    tgt = np.asarray(action.target_value, dtype=float).ravel()
    sp = np.asarray(manager.predictor.predict(served_track.state, timestamp=ts).state_vector,
                    dtype=float).ravel()
    d2 = (sp[0] - tgt[0]) ** 2 + (sp[2] - tgt[1]) ** 2 + tgt[2] ** 2
    lo = k.qos_gain * d2 / k.snr_const_m2  # the served track's least share (its QoS)
    rng = np.random.default_rng(1)
    for _ in range(30):
        b = (1 - lo) * rng.dirichlet(np.ones(len(tracks)))
        b[tracks.index(served_track)] += lo
        a = FlyToAction(generator=gen, end_time=ts, target_value=action.target_value,
                        power_shares={t.id: float(x) for t, x in zip(tracks, b, strict=True)})
        assert ours >= reward({uav: [a]}, tracks, ts) * (1 - 1e-12)


def test_one_track_is_the_plane_design_at_full_power():
    case = (2, "proposed", 0, "sum")
    uav, tracks, manager, ts, served_track = _slot_setup(case, 2)
    (cfg,) = manager.choose_actions([served_track], ts)
    assert manager.last_shares == {served_track.id: 1.0}
    assert type(manager.last_design).__name__ == "Design"  # design.step.Design (plane)
    r1 = manager.reward_function(cfg, [served_track], ts)
    (action,) = cfg[uav]
    plain = FlyToAction(generator=action.generator, end_time=ts,
                        target_value=action.target_value)
    assert manager.reward_function({uav: [plain]}, [served_track], ts) == r1


def test_radar_model_noise_at_a_share():
    k = PARAMS.constants()
    sp = np.array([3.0, -4.0, 50.0])
    o = np.array([20.0, 1.0, 10.0, -2.0])
    var = np.array(plane_noise_variances(o[0] - sp[0], o[2] - sp[1], sp[2], k))
    for beta in (1.0, 0.25, 1e-3):
        mm = UavisacRadarModel(params=PARAMS, sensor_position=sp, power_share=beta,
                               noise_state=StateVector(o))
        np.testing.assert_allclose(np.diag(mm.covar()),
                                   var / beta * measurement_scale(PARAMS) ** 2, rtol=1e-13)
        m2 = mm.at_state(State(StateVector(o + 1.0)))
        assert m2.power_share == beta
        var2 = np.array(plane_noise_variances(o[0] + 1 - sp[0], o[2] + 1 - sp[1], sp[2], k))
        np.testing.assert_allclose(np.diag(m2.covar()),
                                   var2 / beta * measurement_scale(PARAMS) ** 2, rtol=1e-13)
    for bad in (0.0, -0.1, 1.5, float("nan"), "x"):
        with pytest.raises(ParameterError, match="power_share"):
            UavisacRadarModel(params=PARAMS, sensor_position=sp, power_share=bad)


def test_radar_skips_truths_at_share_zero():
    radar = UavisacRadar(params=PARAMS, seed=1)
    uav_platform(PARAMS, [0.0, 0.0, 50.0], [0.0, 0.0, 0.0], T0, sensors=[radar])
    a = GroundTruthState([10.0, 1.0, 5.0, 0.0], timestamp=T0)
    b = GroundTruthState([-10.0, 0.0, 8.0, 1.0], timestamp=T0)
    dets = radar.measure([a, b], shares={a: 0.0, b: 0.5})
    assert len(dets) == 1
    (det,) = dets
    assert det.groundtruth_path is b and det.measurement_model.power_share == 0.5
    assert len(radar.measure([a, b], shares=lambda t: 1.0)) == 2
    with pytest.raises(ParameterError, match="parameter shares has no share"):
        radar.measure([a, b], shares={a: 1.0})
    with pytest.raises(ParameterError, match="power_share=-0.5"):
        radar.measure([a, b], shares={a: 1.0, b: -0.5})


def test_bad_input_names_the_parameter():
    case = (2, "proposed", 0, "sum")
    uav, tracks, manager, ts, _ = _slot_setup(case, 2)
    pred = manager.predictor
    with pytest.raises(ParameterError, match="objective='mean'"):
        UavisacDesignManager(predictor=pred, params=PARAMS, platforms={uav},
                             objective="mean")
    with pytest.raises(ParameterError, match="objective='mean'"):
        WeightedPCRBReward(predictor=pred, objective="mean")
    bad = UavisacDesignManager(predictor=pred, params=PARAMS, platforms={uav},
                               weights={tracks[0].id: -1.0})
    with pytest.raises(ParameterError, match="weights="):
        bad.choose_actions(tracks, ts)
    zero = UavisacDesignManager(predictor=pred, params=PARAMS, platforms={uav},
                                weights={t.id: 0.0 for t in tracks})
    with pytest.raises(ParameterError, match="weights="):
        zero.choose_actions(tracks, ts)
    fa = UavisacDesignManager(predictor=pred, params=PARAMS, platforms={uav},
                              policy="fixed-angle")
    fa.choose_actions(tracks[:1], ts)  # one track: any plane policy
    with pytest.raises(ParameterError, match="policy='fixed-angle' is not allowed with 2"):
        fa.choose_actions(tracks, ts)
    many = [Track([GaussianState(tracks[0].state.state_vector + i, tracks[0].state.covar,
                                 timestamp=tracks[0].state.timestamp)]) for i in range(17)]
    with pytest.raises(ParameterError, match="17 tracks"):
        manager.choose_actions(many, ts)
    (gen,) = uav.actions(ts)
    a = FlyToAction(generator=gen, end_time=ts, target_value=gen.default_action.target_value,
                    power_shares={tracks[0].id: 1.0})
    with pytest.raises(ParameterError, match="power_shares="):
        manager.reward_function({uav: [a]}, tracks, ts)
