"""The real-time tracker for M objects (issue 18): the generic ``engine.realtime.Tracker``
over ``simulation.tracking.OBJECTS_TRACKER``. Driven with the measurements of an objects
``simulate`` trace it reproduces the trace's waypoints, power shares, predicted PCRBs and
estimates (the expected values are simulate's, computed by ``objects_loop.objects_slot``
in Python); bad input is refused in one line."""

from __future__ import annotations

import numpy as np
import pytest

from uavisac.engine.realtime import ObjectsRealTimeTracker, Tracker
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.geometry import get_geometry
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate
from uavisac.simulation.tracking import OBJECTS_TRACKER

SLOTS = 12
OBJECTS = (
    {"x_m": 0.0, "y_m": 0.0, "vx_mps": 10.0, "vy_mps": 0.0, "turn_rate_dps": 3.0},
    {"x_m": 30.0, "y_m": 5.0, "vx_mps": -5.0, "vy_mps": 2.0, "weight": 2.0},
    {"x_m": -25.0, "y_m": 35.0, "vx_mps": 4.0, "vy_mps": -6.0, "prior_std_pos_m": 2.0},
)
COV = ("cov_x_x", "cov_x_y", "cov_x_vx", "cov_x_vy", "cov_y_y", "cov_y_vx", "cov_y_vy",
       "cov_vx_vx", "cov_vx_vy", "cov_vy_vy")


def _cov(row, col):
    from uavisac.sym4 import Sym4, sym4_to_array

    return sym4_to_array(Sym4(*(row[col[c]] for c in COV)))


def test_objects_geometry_registers_the_tracker():
    assert get_geometry("objects").tracker is OBJECTS_TRACKER
    assert issubclass(ObjectsRealTimeTracker, Tracker)


@pytest.mark.parametrize("m,policy,served,objective", [
    (2, "uniform", 0, "sum"), (3, "fixed-angle", 1, "max"), (3, "uniform", 2, "max"),
    (2, "fixed-angle", 0, "sum")])
def test_tracker_reproduces_objects_simulate(m, policy, served, objective):
    p = SystemParams()
    scen = Scenario(geometry="objects", slots=SLOTS, objects=OBJECTS[:m],
                    served_object=served, objective=objective)
    r = simulate(p, scen, policy, 0.5, seed=4, trial=1)
    t = r.trace
    col = {name: i for i, (name, _) in enumerate(r.schema.columns)}
    assert t.shape[0] == (SLOTS + 1) * m
    rows = t.reshape(SLOTS + 1, m, t.shape[1])  # slot-major long form
    np.testing.assert_array_equal(rows[:, :, col["object"]], np.tile(np.arange(m), (SLOTS + 1, 1)))
    r0 = rows[0]
    priors = [([r0[i, col[c]] for c in ("est_x_m", "est_y_m", "est_vx_mps", "est_vy_mps")],
               _cov(r0[i], col)) for i in range(m)]
    weights = [o.get("weight", 1.0) for o in OBJECTS[:m]]
    trk = ObjectsRealTimeTracker(p, policy, 0.5, priors, (r0[0, col["uav_x_m"]],
                                 r0[0, col["uav_y_m"]]),
                                 (r0[0, col["uav_vx_mps"]], r0[0, col["uav_vy_mps"]]),
                                 served_object=served, weights=weights, objective=objective)
    wp = trk.plan()
    tol = 1e-9
    for n in range(1, SLOTS + 1):
        row = rows[n]
        assert wp.slot == n
        for name in ("uav_x_m", "uav_y_m", "altitude_m", "uav_vx_mps", "uav_vy_mps",
                     "uav_vz_mps"):
            assert getattr(wp, name) == pytest.approx(row[0, col[name]], rel=tol, abs=tol), name
        assert wp.design_x_m == pytest.approx(row[served, col["design_x_m"]], rel=tol, abs=tol)
        assert wp.design_y_m == pytest.approx(row[served, col["design_y_m"]], rel=tol, abs=tol)
        assert wp.qos_ok == bool(row[0, col["qos_ok"]])
        np.testing.assert_allclose(wp.power_shares, row[:, col["power_share"]], rtol=tol,
                                   atol=tol)
        np.testing.assert_allclose(wp.pcrb_pos_pred, row[:, col["pcrb_pos_pred"]], rtol=tol)
        np.testing.assert_allclose(wp.pcrb_vel_pred, row[:, col["pcrb_vel_pred"]], rtol=tol)
        y = row[:, [col[c] for c in ("meas_elev_rad", "meas_azim_rad", "meas_delay_s",
                                     "meas_doppler_hz")]]
        est, wp = trk.step(y.reshape(-1))
        for i in range(m):
            mean, cov = est[i]
            np.testing.assert_allclose(
                mean, [row[i, col[c]] for c in ("est_x_m", "est_y_m", "est_vx_mps",
                                                 "est_vy_mps")], rtol=tol, atol=tol)
            np.testing.assert_allclose(cov, _cov(row[i], col), rtol=tol, atol=1e-12)
    # the shares did split the power (not all on one object) and sum to one
    shares = rows[1:, :, col["power_share"]]
    np.testing.assert_allclose(shares.sum(axis=1), 1.0, rtol=1e-12)


def test_zero_share_only_predicts_and_nan_is_missing():
    import uavisac

    @uavisac.policy("rt-all-to-first", geometry="objects", designs_altitude=True,
                    reports_iterations=True)
    def all_to_first(ctx, state, work):
        for i in range(ctx.m):
            ctx.shares[i] = 0.0
        ctx.shares[0] = 1.0
        return ctx.eta_x[0], ctx.eta_y[0], ctx.hold_altitude_m, 0

    p = SystemParams()
    priors = [([20.0, 0.0, 0.0, 0.0], np.eye(4)), ([30.0, 5.0, -5.0, 2.0], 4.0 * np.eye(4))]
    trk = ObjectsRealTimeTracker(p, all_to_first.__uavisac_policies__[0], 0.5, priors,
                                 (-20.0, 0.0), (10.0, 0.0))
    wp = trk.plan()
    assert wp.power_shares == (1.0, 0.0)
    pred1 = trk.state["pred"][14:28].copy()
    # object 1's numbers are ignored (share 0): its posterior is its prediction
    est = trk.update([0.1, 0.0, 1e-7, 10.0, 0.3, 0.2, 2e-7, 5.0])
    np.testing.assert_array_equal(est[1][0], pred1[:4])
    assert est[1][1][0, 0] == pred1[4]
    # all NaN for object 0 (missing): its posterior is its prediction too
    trk.plan()
    pred0 = trk.state["pred"][:4].copy()
    est = trk.update([np.nan] * 8)
    np.testing.assert_allclose(est[0][0], pred0, rtol=1e-12)


def _make(**kw):
    args = {"params": SystemParams(), "policy": "uniform", "alpha": 0.5,
            "priors": [([20.0, 0.0, 0.0, 0.0], np.eye(4))] * 2, "uav_xy": (0.0, 0.0),
            "uav_vxy": (10.0, 0.0)}
    args.update(kw)
    return ObjectsRealTimeTracker(**args)


@pytest.mark.parametrize("kw,match", [
    ({"priors": []}, "priors"),
    ({"priors": [([0.0, 0.0, 0.0, 0.0], np.eye(4))] * 17}, "priors: 17 objects"),
    ({"priors": [([0.0, 0.0, 0.0], np.eye(4))]}, r"priors\[0\] s0"),
    ({"priors": [([0.0] * 4, -np.eye(4))]}, "P0="),
    ({"served_object": 2}, "served_object=2 out of range; allowed: 0..1"),
    ({"weights": [1.0, -1.0]}, "weights="),
    ({"weights": [0.0, 0.0]}, "not all 0"),
    ({"weights": [1.0]}, "allowed: 2 finite"),
    ({"objective": "mean"}, "objective='mean' is not allowed"),
    ({"altitude_m": -3.0}, "altitude_m=-3.0 out of range"),
    ({"uav_xy": (np.nan, 0.0)}, "uav_xy=nan"),
    ({"policy": "no-such-policy"}, "no-such-policy"),
])
def test_bad_input_is_refused_in_one_line(kw, match):
    with pytest.raises(ParameterError, match=match) as e:
        _make(**kw)
    assert "\n" not in str(e.value)


def test_bad_measurement_and_call_order_refused():
    trk = _make()
    with pytest.raises(RuntimeError, match="no slot planned"):
        trk.update([0.0] * 8)
    trk.plan()
    with pytest.raises(RuntimeError, match="already planned"):
        trk.plan()
    with pytest.raises(ParameterError, match="must be 8 numbers") as e:
        trk.update([0.0] * 4)
    assert "\n" not in str(e.value)
