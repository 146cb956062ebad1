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

import importlib.util
import tempfile
from pathlib import Path

import numpy as np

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
