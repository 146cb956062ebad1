"""
uavisac as Stone Soup components: two objects, one UAV
=======================================================

Stone Soup users can plug uavisac's radar, UAV and trajectory design into their own
trackers (:mod:`uavisac.interop.stonesoup`, ``pip install 'uavisac[stonesoup]'``). This
tutorial runs ``examples/stonesoup_tracking.py``: Stone Soup's multi-target ground-truth
simulator moves two objects on the ground, one UAV carries uavisac's radar
(:class:`uavisac.interop.stonesoup.UavisacRadar`) and is flown by
:class:`uavisac.interop.stonesoup.UavisacDesignManager`, whose ``choose_actions`` solves the
paper's design (P1) for object A; Stone Soup's global-nearest-neighbour association and
uavisac's iterated updater (:class:`uavisac.interop.stonesoup.UavisacIteratedKalmanUpdater`)
track both, and Stone Soup's OSPA metric scores them.
"""

# %%
# Run the example
# ---------------
# The example's ``main`` writes its figure and a CSV into a directory and returns the OSPA
# per step. Object A, the one the UAV serves, is tracked to about 2 cm; object B drifts away
# and its error grows with the distance (the angle noise grows as d³).

import datetime
import importlib.util
import tempfile
from pathlib import Path

import numpy as np
from stonesoup.predictor.kalman import ExtendedKalmanPredictor
from stonesoup.types.array import StateVector
from stonesoup.types.groundtruth import GroundTruthState
from stonesoup.types.hypothesis import SingleHypothesis
from stonesoup.types.state import GaussianState
from stonesoup.types.track import Track

from uavisac.interop.stonesoup import (
    UavisacDesignManager,
    UavisacIteratedKalmanUpdater,
    UavisacRadar,
    transition_model,
    uav_platform,
)
from uavisac.params import SystemParams

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
root = next(p for p in (here, *here.parents) if (p / "examples").is_dir())
spec = importlib.util.spec_from_file_location(
    "stonesoup_tracking", root / "examples" / "stonesoup_tracking.py")
example = importlib.util.module_from_spec(spec)
spec.loader.exec_module(example)

out = example.main(tempfile.mkdtemp(), steps=100, seed=1, keep_figure=True)
ospa = np.asarray(out["ospa_m"])
print(f"median OSPA over steps 1-100: {np.median(ospa[1:]):.3f} m "
      f"(cut-off {out['ospa_cutoff_m']:g} m)")
for name, sd in zip("AB", out["pos_sd_m"], strict=True):
    print(f"object {name}: position standard deviation at the end {sd[-1]:.3g} m")

# %%
# What each library does
# ----------------------
# Stone Soup: the ground truth, the predictor, the hypothesiser and the data association,
# the tracks, the OSPA metric, and the platform / sensor / sensor-manager loop
# (``choose_actions`` → ``add_actions`` → ``act`` → ``measure``). uavisac: the measurement
# model with its geometry-dependent noise (rebuilt at each prediction), the UAV's motion
# (speed limit, real velocity for the Doppler) and the (P1) design with the weighted
# predicted PCRB as the reward. ``tests/test_stonesoup.py`` checks that Stone Soup's filter
# with these components gives uavisac's own posterior on a ``simulate`` trace.

# %%
# Several tracks: the joint design and the power split
# ----------------------------------------------------
# Given several tracks, the manager designs for all of them as uavisac's objects geometry
# does (:doc:`/objects`): the UAV's displacement, its altitude and the power shares β over
# ideal orthogonal beams, here minimising the worst weighted PCRB (``objective="max"``, the
# second object weighted 2), object 0 carrying the served device. The action carries the
# shares (``manager.last_shares``); the radar measures each object with its beam's noise
# (variances divided by β; β = 0: not measured, the track only predicts). The association
# is known here (each detection's truth); in a tracker a hypothesiser does it.

params = SystemParams()
t0 = datetime.datetime(2026, 1, 1)
dt = datetime.timedelta(seconds=params.slot_s)
starts = [[0.0, 10.0, 0.0, 0.0], [30.0, -5.0, 5.0, 2.0], [-25.0, 4.0, 35.0, -6.0]]
truths = [GroundTruthState(s, timestamp=t0) for s in starts]  # (x, v_x, y, v_y)
tracks = [Track([GaussianState(StateVector(s), np.eye(4), timestamp=t0)]) for s in starts]
radar = UavisacRadar(params=params, seed=2)
uav = uav_platform(params, [-20.0, 0.0, params.altitude_m], [10.0, 0.0, 0.0], t0,
                   sensors=[radar])
predictor = ExtendedKalmanPredictor(transition_model(params))
manager = UavisacDesignManager(predictor=predictor, params=params, platforms={uav},
                               objective="max", weights={tracks[1].id: 2.0},
                               track_selector=lambda _tracks: tracks[0])
updater = UavisacIteratedKalmanUpdater()
motion = transition_model(params, seed=3)
for n in range(1, 6):
    time = t0 + n * dt
    (config,) = manager.choose_actions(tracks, time)
    reward = manager.reward_function(config, tracks, time)
    for actionable, actions in config.items():
        actionable.add_actions(actions)
        actionable.act(time)
    truths = [GroundTruthState(motion.function(t, noise=True, time_interval=dt),
                               timestamp=time) for t in truths]
    shares = [manager.last_shares[t.id] for t in tracks]
    detections = radar.measure(truths, shares=dict(zip(truths, shares, strict=True)))
    by_truth = {id(d.groundtruth_path): d for d in detections}
    for track, truth in zip(tracks, truths, strict=True):
        prediction = predictor.predict(track.state, timestamp=time)
        det = by_truth.get(id(truth))
        track.append(updater.update(SingleHypothesis(prediction, det)) if det else prediction)
    sds = [np.sqrt(t.state.covar[0, 0] + t.state.covar[2, 2]) for t in tracks]
    print(f"slot {n}: shares {np.round(shares, 3)}, max_k w_k f_k {-reward:.4f} "
          f"(design {manager.last_design.value:.4f}), position sd "
          f"{np.round(sds, 3)} m")
