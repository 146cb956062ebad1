"""Per-step cost of the Stone Soup path (``uavisac.interop.stonesoup``) beside uavisac's own
plane engine, real-time tracker and single-trial simulator, side by side in one run
(medians of ``--repeats`` runs), all on the same plane ``proposed`` scenario.

Rows (µs per slot of one object):

- ``engine``: the Monte Carlo engine (compiled, all threads), per trial-step;
- ``realtime``: ``PlaneRealTimeTracker.step`` (update + design, one compiled call);
- ``simulate``: the single-trial Python loop over the kernels (``simulate``), per slot;
- ``ss_update``: Stone Soup's ``ExtendedKalmanPredictor`` + ``UavisacIteratedKalmanUpdater``
  (4 linearisations, noise rebuilt at the prediction) on a trace's measurements;
- ``ss_design``: ``UavisacDesignManager.choose_actions`` (Stone Soup prediction + uavisac's
  (P1) solver, called from Python);
- ``ss_closed_loop``: the whole Stone Soup slot (design, act, measure, predict, update).

Usage: ``.venv/bin/python benchmarks/bench_stonesoup.py [--repeats 3] [--slots 200]``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import time

import numpy as np
from bench_engine import median_time  # this folder (run as a script)

from uavisac.engine.montecarlo import run_montecarlo
from uavisac.engine.realtime import PlaneRealTimeTracker
from uavisac.params import SystemParams
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.simulator import simulate


def main(repeats: int = 3, slots: int = 200, trials: int = 2048) -> dict:
    from stonesoup.predictor.kalman import ExtendedKalmanPredictor
    from stonesoup.types.array import StateVector
    from stonesoup.types.detection import Detection
    from stonesoup.types.groundtruth import GroundTruthState
    from stonesoup.types.hypothesis import SingleHypothesis
    from stonesoup.types.state import GaussianState
    from stonesoup.types.track import Track

    from uavisac.interop.stonesoup import (
        UavisacDesignManager,
        UavisacIteratedKalmanUpdater,
        UavisacRadar,
        UavisacRadarModel,
        to_model_units,
        transition_model,
        uav_platform,
    )

    p = SystemParams()
    scen = Scenario(geometry="plane", slots=slots)
    res = simulate(p, scen, "proposed", seed=1)
    c = res.column
    meas = np.column_stack([c("meas_elev_rad"), c("meas_azim_rad"), c("meas_delay_s"),
                            c("meas_doppler_hz")])
    t0 = datetime.datetime(2026, 1, 1)
    dt = datetime.timedelta(seconds=p.slot_s)
    s0 = [c("est_x_m")[0], c("est_y_m")[0], c("est_vx_mps")[0], c("est_vy_mps")[0]]
    abs0 = StateVector([s0[0] + c("uav_x_m")[0], s0[2] + c("uav_vx_mps")[0],
                        s0[1] + c("uav_y_m")[0], s0[3] + c("uav_vy_mps")[0]])
    out = {}

    # uavisac: engine, real-time tracker, simulate
    run_montecarlo(p, Scenario(geometry="plane", slots=10), "proposed", trials=64)  # compile
    rates = [run_montecarlo(p, Scenario(geometry="plane", slots=slots), "proposed",
                            trials=trials, seed=r).trial_steps_per_s for r in range(repeats)]
    out["engine"] = 1e6 / statistics.median(rates)

    def realtime():
        trk = PlaneRealTimeTracker(p, "proposed", None, s0, np.eye(4), (c("uav_x_m")[0], 0.0),
                                   (c("uav_vx_mps")[0], 0.0))
        trk.plan()
        for n in range(1, slots + 1):
            trk.step(meas[n])

    realtime()
    out["realtime"] = median_time(realtime, repeats) / slots * 1e6
    out["simulate"] = median_time(lambda: simulate(p, scen, "proposed", seed=1),
                              repeats) / slots * 1e6

    # Stone Soup path
    predictor = ExtendedKalmanPredictor(transition_model(p))
    updater = UavisacIteratedKalmanUpdater()

    def ss_update():
        state = GaussianState(abs0, np.eye(4), timestamp=t0)
        for n in range(1, slots + 1):
            ts = t0 + n * dt
            mm = UavisacRadarModel(params=p, sensor_position=[c("uav_x_m")[n], c("uav_y_m")[n],
                                                              c("altitude_m")[n]],
                                   sensor_velocity=[c("uav_vx_mps")[n], c("uav_vy_mps")[n],
                                                    c("uav_vz_mps")[n]])
            det = Detection(mm._typed_vector() + StateVector(to_model_units(meas[n], p)),
                            timestamp=ts, measurement_model=mm)
            state = updater.update(SingleHypothesis(predictor.predict(state, timestamp=ts),
                                                    det))

    def ss_loop(design_only):
        radar = UavisacRadar(params=p, seed=0)
        uav = uav_platform(p, [c("uav_x_m")[0], 0.0, p.altitude_m],
                           [c("uav_vx_mps")[0], 0.0, 0.0], t0, sensors=[radar])
        manager = UavisacDesignManager(predictor=predictor, params=p, platforms={uav})
        track = Track([GaussianState(abs0, np.eye(4), timestamp=t0)])
        spent = 0.0
        for n in range(1, slots + 1):
            ts = t0 + n * dt
            t = time.perf_counter()
            (config,) = manager.choose_actions({track}, ts)
            if design_only:
                spent += time.perf_counter() - t
            for actionable, actions in config.items():
                actionable.add_actions(actions)
                actionable.act(ts)
            truth = GroundTruthState([c("object_x_m")[n], c("object_vx_mps")[n],
                                      c("object_y_m")[n], c("object_vy_mps")[n]], timestamp=ts)
            (det,) = radar.measure({truth})
            track.append(updater.update(SingleHypothesis(predictor.predict(track.state,
                                                                           timestamp=ts), det)))
            if not design_only:
                spent += time.perf_counter() - t
        return spent

    ss_update()
    out["ss_update"] = median_time(ss_update, repeats) / slots * 1e6
    out["ss_design"] = statistics.median(ss_loop(True) for _ in range(repeats)) / slots * 1e6
    out["ss_closed_loop"] = (statistics.median(ss_loop(False) for _ in range(repeats))
                             / slots * 1e6)
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--slots", type=int, default=200)
    ap.add_argument("--trials", type=int, default=2048)
    a = ap.parse_args()
    r = main(a.repeats, a.slots, a.trials)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; plane proposed, {a.slots} slots, medians of "
          f"{a.repeats}")
    base = r["realtime"]
    for name, us in r.items():
        print(f"{name:>15}: {us:12.3f} µs/slot   {us / base:10.1f} × realtime")
