"""Two objects on the ground, one UAV with uavisac's radar and trajectory design, tracked
by a Stone Soup tracker with data association, scored by Stone Soup's OSPA metric.

Run: ``python examples/stonesoup_tracking.py --out DIR [--steps 100] [--seed 1]
[--overwrite]``; writes ``DIR/stonesoup_tracking.png`` (top view, OSPA over time, each
track's position standard deviation) and ``DIR/stonesoup_tracking.csv`` (OSPA per step).
Needs ``uavisac[stonesoup]``. Its output goes through uavisac's output guard, like ``uavisac
figure``: files it wrote before are replaced, any other file of the same name needs
``--overwrite``; a bad argument or ``--out`` is one line on stderr and exit status 2.

Which part is whose
-------------------
Stone Soup (``stonesoup``):
    the multi-target ground-truth simulator (``MultiTargetGroundTruthSimulator``, with
    uavisac's motion model as its ``ConstantVelocity`` transition models); the tracker: EKF
    predictor (``ExtendedKalmanPredictor``), hypothesiser (``DistanceHypothesiser`` with the
    Mahalanobis distance), data association (``GNNWith2DAssignment``), the iterated Kalman
    update (``IteratedKalmanUpdater``, subclassed), tracks; the OSPA metric
    (``OSPAMetric``); the platform / sensor / sensor-manager framework and its loop
    (``choose_actions`` → ``add_actions`` → ``act`` → ``measure``).
uavisac (``uavisac.interop.stonesoup``):
    the radar's measurement model (elevation, azimuth, range, range rate with the
    geometry-dependent noise of the paper, eq. ``predMeaNoiVar``) and its Jacobian; the
    UAV's motion (speed limit, real velocity for the Doppler); the noise of each detection
    rebuilt at the prediction inside the updater; the sensor manager whose
    ``choose_actions`` solves the paper's trajectory design (P1) in the plane for the
    object the UAV serves (object A: the communication-rate constraint holds for it), with
    the weighted predicted PCRB as the reward.

The UAV follows object A (the design minimises A's predicted PCRB under A's QoS disc);
object B drifts away and is tracked with the noise of a growing distance (σ of the angles
∝ d³): its position standard deviation grows (to ~1 m in 20 s) while A's stays at ~2 cm.
"""

from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path

import numpy as np

#: Allowed ``--steps`` (each is one design solve and one tracker update) and ``--seed``
#: (Stone Soup's simulator seeds NumPy's legacy RandomState: 32 bits).
MAX_STEPS = 100_000
MAX_SEED = 2**32 - 1
#: Files written into the output directory.
FILES = ("stonesoup_tracking.png", "stonesoup_tracking.csv")


def check_args(steps, seed) -> tuple[int, int]:
    """``steps`` in 1..MAX_STEPS and ``seed`` in 0..MAX_SEED as ints, else ParameterError."""
    from uavisac.params import ParameterError

    for name, value, lo, hi in (("steps", steps, 1, MAX_STEPS), ("seed", seed, 0, MAX_SEED)):
        if (isinstance(value, bool) or not isinstance(value, int | np.integer)
                or not lo <= value <= hi):
            raise ParameterError(f"--{name} {value!r} is not allowed; allowed: an integer in "
                                 f"[{lo}, {hi}]")
    return int(steps), int(seed)


def main(out_dir, steps: int = 100, seed: int = 1, keep_figure: bool = False,
         overwrite: bool = False) -> dict:
    """Run the scenario for ``steps`` slots; write the figure and CSV into ``out_dir``.

    Raises
    ------
    uavisac.params.ParameterError
        For ``steps`` or ``seed`` out of range (:func:`check_args`), and (its subclass
        ``uavisac.io.OutputError``) for an ``out_dir`` that cannot or must not be written.

    Returns
    -------
    dict
        ``time_s``, ``ospa_m`` (per step, step 0 = the priors), ``ospa_cutoff_m``,
        ``n_tracks``, ``pos_sd_m`` (per track, per step), ``png`` (path); ``figure`` (left
        open) with ``keep_figure``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uavisac import io as output
    from uavisac.params import SystemParams

    steps, seed = check_args(steps, seed)
    out_dir = output.check_out_dir(out_dir)
    with output.guarded_writes(overwrite):
        output.claim_figure_dir(out_dir)
        try:
            for name in FILES:  # refused before the run, not after it
                output.check_target(out_dir / name)
            return _run(out_dir, steps, seed, keep_figure, SystemParams(), plt)
        finally:
            output.unlock(out_dir)


def _run(out_dir: Path, steps: int, seed: int, keep_figure: bool, params, plt) -> dict:
    from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
    from stonesoup.hypothesiser.distance import DistanceHypothesiser
    from stonesoup.measures import Euclidean, Mahalanobis
    from stonesoup.metricgenerator.ospametric import OSPAMetric
    from stonesoup.predictor.kalman import ExtendedKalmanPredictor
    from stonesoup.simulator.simple import MultiTargetGroundTruthSimulator
    from stonesoup.types.array import StateVector
    from stonesoup.types.state import GaussianState
    from stonesoup.types.track import Track

    from uavisac import io as output
    from uavisac.interop.stonesoup import (
        UavisacDesignManager,
        UavisacIteratedKalmanUpdater,
        UavisacRadar,
        transition_model,
        uav_platform,
    )

    rng = np.random.default_rng(seed)
    t0 = datetime.datetime(2026, 1, 1)
    dt = datetime.timedelta(seconds=params.slot_s)

    # --- Stone Soup: ground truth of two objects on the plane (x, v_x, y, v_y)
    starts = [np.array([0.0, 10.0, 0.0, 0.0]),      # A: the paper's reference object
              np.array([30.0, 7.0, 25.0, 5.0])]     # B: drifts away from A
    motion = transition_model(params)
    sim = MultiTargetGroundTruthSimulator(
        transition_model=transition_model(params, seed=seed),
        initial_state=GaussianState(StateVector(starts[0]), np.eye(4), timestamp=t0),
        birth_rate=0.0, death_probability=0.0, number_steps=steps + 1, timestep=dt,
        preexisting_states=[StateVector(s) for s in starts], seed=seed)

    # --- uavisac: the UAV 20 m behind A, its radar and its design manager
    radar = UavisacRadar(params=params, seed=seed)
    uav = uav_platform(params, [-20.0, 0.0, params.altitude_m], [10.0, 0.0, 0.0], t0,
                       sensors=[radar])
    predictor = ExtendedKalmanPredictor(motion)
    updater = UavisacIteratedKalmanUpdater()

    # --- Stone Soup: tracker (hypothesiser + global nearest neighbour association)
    associator = GNNWith2DAssignment(DistanceHypothesiser(predictor, updater,
                                                          measure=Mahalanobis(),
                                                          missed_distance=5.0))
    cutoff_m = 10.0
    ospa = OSPAMetric(c=cutoff_m, p=1, measure=Euclidean(mapping=[0, 2]))

    p0 = np.diag([1.0, 1.0, 1.0, 1.0])  # prior: 1 m, 1 m/s per axis
    tracks = [Track([GaussianState(StateVector(s + rng.normal(0.0, 1.0, 4)), p0,
                                   timestamp=t0)]) for s in starts]
    served = tracks[0]
    manager = UavisacDesignManager(predictor=predictor, params=params, platforms={uav},
                                   track_selector=lambda _tracks: served)

    truth_xy = {0: [], 1: []}
    uav_xy = [np.asarray(uav.position, dtype=float).ravel()[:2]]
    ospa_m = []
    times = []
    index = {}  # ground-truth path -> object (A = 0, B = 1), by its start
    for step, (time, paths) in enumerate(sim):
        for p in paths:
            if id(p) not in index:
                first = np.asarray(p[0].state_vector, dtype=float).ravel()
                index[id(p)] = int(np.argmin([np.abs(first - s).sum() for s in starts]))
        truths = [p[-1] for p in sorted(paths, key=lambda p: index[id(p)])]
        if step > 0:
            # uavisac: design (P1) and fly; Stone Soup: act on the platform
            # the design for the served track alone (the radar measures both at full
            # power); passing every track would make it the joint design of several objects
            # (docs/objects.md), which splits the power over beams
            (config,) = manager.choose_actions({served}, time)
            for actionable, actions in config.items():
                actionable.add_actions(actions)
                actionable.act(time)
            detections = radar.measure(truths)
            hypotheses = associator.associate(set(tracks), detections, time)
            for track in tracks:
                hyp = hypotheses[track]
                track.append(updater.update(hyp) if hyp else hyp.prediction)
            uav_xy.append(np.asarray(uav.position, dtype=float).ravel()[:2])
        for i, s in enumerate(truths):
            truth_xy[i].append([float(s.state_vector[0, 0]), float(s.state_vector[2, 0])])
        ospa_m.append(ospa.compute_OSPA_distance([t.state for t in tracks], truths).value)
        times.append((time - t0).total_seconds())

    est = [np.array([[float(s.state_vector[0, 0]), float(s.state_vector[2, 0])]
                     for s in t.states]) for t in tracks]
    sd = [np.array([np.sqrt(s.covar[0, 0] + s.covar[2, 2]) for s in t.states]) for t in tracks]
    uav_xy = np.array(uav_xy)

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    for i, name in enumerate("AB"):
        tr = np.array(truth_xy[i])
        ax[0].plot(tr[:, 0], tr[:, 1], "k-", lw=1, label="truth" if i == 0 else None)
        ax[0].plot(est[i][:, 0], est[i][:, 1], "--", lw=1.5, label=f"track {name}")
        ax[0].annotate(name, tr[-1], textcoords="offset points", xytext=(4, 4))
    ax[0].plot(uav_xy[:, 0], uav_xy[:, 1], ":", color="tab:red", lw=2,
               label="UAV (uavisac design)")
    ax[0].set(xlabel="x (m)", ylabel="y (m)", title="top view", aspect="equal")
    ax[0].legend(fontsize=8)
    ax[1].plot(times, ospa_m, "k-")
    ax[1].set(xlabel="time (s)", ylabel="OSPA (m)", yscale="log",
              title=f"Stone Soup OSPA (c = {cutoff_m:g} m, p = 1, position)")
    for i, name in enumerate("AB"):
        ax[2].plot(times, sd[i], label=f"track {name}" + (" (served)" if i == 0 else ""))
    ax[2].set(xlabel="time (s)", ylabel="√(P_xx + P_yy) (m)", yscale="log",
              title="position standard deviation")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    import io

    png = out_dir / FILES[0]
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    if not keep_figure:
        plt.close(fig)
    csv = out_dir / FILES[1]
    try:  # both through uavisac's output guard (atomic, never a device, a link, ...)
        output.atomic_write_bytes(png, buf.getvalue())
        output.write_csv(csv, {"time_s": np.asarray(times, dtype=float),
                               "ospa_m": np.asarray(ospa_m, dtype=float),
                               "pos_sd_A_m": sd[0], "pos_sd_B_m": sd[1]})
    finally:
        output.record_figure_files(out_dir, [p for p in (png, csv) if p.is_file()])
    return {"time_s": times, "ospa_m": ospa_m, "ospa_cutoff_m": cutoff_m,
            "n_tracks": len(tracks), "pos_sd_m": sd, "png": png,
            "figure": fig if keep_figure else None}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2 (not argparse's usage block)
        print(f"stonesoup_tracking: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def cli(argv=None) -> int:
    """The command line: one line on stderr and exit status 2 for bad input."""
    from uavisac.params import ParameterError

    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--steps", type=int, default=100, help=f"slots, 1..{MAX_STEPS}")
    ap.add_argument("--seed", type=int, default=1, help=f"seed, 0..{MAX_SEED}")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace files of the same names that this example did not write")
    a = ap.parse_args(argv)
    try:
        r = main(a.out, a.steps, a.seed, overwrite=a.overwrite)
    except ParameterError as exc:  # bad --steps / --seed / --out (an OutputError)
        print(f"stonesoup_tracking: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        print(f"stonesoup_tracking: error: {exc.name} is not installed; from the clone: "
              "pip install -e '.[stonesoup]'", file=sys.stderr)
        return 1
    print(f"wrote {r['png']}; median OSPA {np.median(r['ospa_m'][1:]):.4f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(cli())
