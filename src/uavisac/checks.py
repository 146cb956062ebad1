"""Run health and resource checks shared by ``simulate``, ``montecarlo`` and ``sweep``.

* :func:`assess` — the one finiteness and filter-divergence check of a run's per-slot
  results (a single trial or Monte Carlo statistics). Non-finite key statistics are a
  failure; a filter that diverged is reported as warnings:

  - **NEES far outside its χ² band**: the mean NEES over slots 1..N and T trials of a
    consistent 2-dof filter lies in χ²_{2TN}.ppf([0.025, 0.975]) / (TN)
    (:func:`uavisac.engine.montecarlo.nees_band`); "far" means above
    :data:`NEES_FAR` × the upper edge (or below the lower edge / NEES_FAR);
  - **error far beyond the claimed standard deviation**: at some slot the RMSE of the
    position (velocity) estimate exceeds :data:`ERROR_FAR` × the filter's own σ
    (√ mean P_11, √ mean P_22).

  The thresholds are far from anything a consistent filter produces (the reference
  scenario, every policy: mean NEES 1.96–2.07, max error/σ ≈ 4 over 100 slots;
  ``docs/results.md``), and far below what a diverged filter shows (NEES 1e3–1e23, error/σ
  in the thousands).
* :func:`check_memory` — an estimate of the memory a run needs, refused with the number
  when it exceeds the memory available.
* :func:`duration_note` — a line with the estimated duration (:func:`estimate_seconds`, the
  one estimate of ``montecarlo`` and ``sweep``) of a job longer than a day (a sweep: longer
  than its own threshold);
* :func:`check_run_size` — a run's trial-steps, refused beyond :data:`MAX_TRIAL_STEPS`.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from uavisac.params import ParameterError

#: Mean NEES above NEES_FAR × the upper edge of its 95 % band (or below lower / NEES_FAR).
NEES_FAR = 5.0
#: RMSE above ERROR_FAR × the filter's claimed standard deviation at some slot.
ERROR_FAR = 10.0
#: Bit flags of the warnings (stored per sweep point).
FLAG_NEES = 1
FLAG_ERROR = 2
FLAG_OUTRUN = 4
#: Share of trials (montecarlo) or slots (simulate) with the object faster than the UAV can
#: fly above which the commands warn (the paper's CV random walk reaches 30 m/s in ~3 % of
#: the reference scenario's trials by its last slot: no warning there; ``docs/results.md``,
#: "Outrun rates of the examples").
OUTRUN_WARN = 0.1

FLAG_DESCRIPTION = (f"bit 0 ({FLAG_NEES}): mean NEES far outside its chi-square band; "
                    f"bit 1 ({FLAG_ERROR}): estimation error far beyond the filter's claimed "
                    f"standard deviation; bit 2 ({FLAG_OUTRUN}): the object outran the UAV "
                    "(uavisac.checks)")

#: Declared throughput of the compiled engine per core (trial-steps/s, `proposed`: 5.34e6 on
#: 2 cores, see docs/benchmarks.md, entry 2026-12-12), used to estimate durations before a
#: run.
ENGINE_STEPS_PER_S_PER_CORE = 2.5e6
#: Declared cost of the single-trial NumPy simulator per slot, s (77.5 µs measured, see
#: docs/benchmarks.md, entry 2026-12-12).
SIMULATE_S_PER_SLOT = 80e-6
#: Durations above this are announced before the run starts, s.
LONG_JOB_S = 86_400.0
#: Largest run accepted, trial-steps (trials × slots; × points for a sweep): about six
#: years at the declared rate on 2 cores; beyond it (or beyond int64) a size is a slip.
MAX_TRIAL_STEPS = 1e15
#: Client time per sweep point besides its trial-steps, s: the task's round trip, the
#: statistics' checks and the store writes (26 chunk files), serial in the client. Measured
#: 0.05-0.09 s per point on the 2-vCPU VM (write_point alone 53-88 ms); the larger is used.
SWEEP_POINT_S = 0.09


@dataclasses.dataclass(frozen=True)
class Health:
    """Outcome of :func:`assess`.

    Attributes
    ----------
    nonfinite : list of str
        Descriptions of the non-finite key statistics (empty if all are finite).
    warnings : list of str
        One line per divergence symptom.
    flags : int
        Bit flags of the warnings (:data:`FLAG_NEES`, :data:`FLAG_ERROR`).
    """

    nonfinite: list[str]
    warnings: list[str]
    flags: int

    @property
    def ok(self) -> bool:
        return not self.nonfinite


def assess(rmse_pos_m, rmse_vel_mps, var_pos_m2, var_vel_m2ps2, nees, trials: int,
           extra: dict | None = None, dof: int = 2, outrun: tuple | None = None) -> Health:
    """Finiteness and divergence of per-slot results over slots 1..N.

    Parameters
    ----------
    rmse_pos_m, rmse_vel_mps : array_like, shape (N,)
        RMSE (or, for one trial, the absolute error) of the relative position (m) and
        velocity (m/s) estimates per slot.
    var_pos_m2, var_vel_m2ps2 : array_like, shape (N,)
        The filter's (mean) claimed variances P_11 (m²) and P_22 (m²/s²) per slot.
    nees : array_like, shape (N,)
        (Mean) NEES per slot.
    trials : int
        Trials averaged per slot (1 for a single trial).
    extra : dict of str to array_like, optional
        Further statistics that must be finite (name -> values).
    dof : int
        Degrees of freedom of the NEES (the state dimension: 2 line, 4 plane).
    outrun : tuple, optional
        (share, what, speed limit in m/s): the share of trials (at the worst slot) or of
        slots in which the object was faster than the UAV can fly; above
        :data:`OUTRUN_WARN` it is a warning (the UAV cannot keep its designed geometry; late
        slots then describe a chase); an optional fourth item, the scenario, words the
        warning by its truth model (:func:`outrun_cause`).
    """
    from uavisac.engine.montecarlo import nees_band

    series = {"rmse_pos_m": rmse_pos_m, "rmse_vel_mps": rmse_vel_mps,
              "cov_pos_pos": var_pos_m2, "cov_vel_vel": var_vel_m2ps2, "nees": nees,
              **(extra or {})}
    arrays = {k: np.asarray(v, dtype=float) for k, v in series.items()}
    nonfinite = []
    for name, a in arrays.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            nonfinite.append(f"{name} is {float(a[bad[0]])!r} at slot {int(bad[0]) + 1} "
                             f"({bad.size} of {a.size} slots not finite)")
    warnings: list[str] = []
    flags = 0
    n = arrays["nees"].size
    with np.errstate(all="ignore"):
        mean_nees = float(np.mean(arrays["nees"])) if n else math.nan
        if n and math.isfinite(mean_nees):
            lo, hi = nees_band(int(trials) * n, dof=int(dof))
            if mean_nees > NEES_FAR * hi:
                flags |= FLAG_NEES
                warnings.append(
                    f"filter overconfident/divergent: mean NEES {mean_nees:.4g} is far above "
                    f"its 95 % chi-square band [{lo:.4g}, {hi:.4g}] (the errors are larger "
                    "than the filter's covariance claims)")
            elif mean_nees < lo / NEES_FAR:
                flags |= FLAG_NEES
                warnings.append(
                    f"filter conservative: mean NEES {mean_nees:.4g} is far below its 95 % "
                    f"chi-square band [{lo:.4g}, {hi:.4g}] (the covariance is much larger "
                    "than the errors; the estimates are fine, their claimed uncertainty is "
                    "not)")
        for q, unit, err, var in (("position", "m", arrays["rmse_pos_m"],
                                   arrays["cov_pos_pos"]),
                                  ("velocity", "m/s", arrays["rmse_vel_mps"],
                                   arrays["cov_vel_vel"])):
            ratio = err / np.sqrt(np.maximum(var, 0.0))
            ratio = np.where(np.isfinite(ratio), ratio, 0.0)
            if ratio.size and float(ratio.max()) > ERROR_FAR:
                i = int(np.argmax(ratio))
                flags |= FLAG_ERROR
                warnings.append(
                    f"filter divergence: {q} error {err[i]:.3g} {unit} at slot {i + 1} is "
                    f"{ratio[i]:.3g} times the filter's claimed standard deviation "
                    f"{math.sqrt(max(var[i], 0.0)):.3g} {unit}")
    if outrun is not None and outrun[0] > OUTRUN_WARN:
        flags |= FLAG_OUTRUN
        truth = outrun[3] if len(outrun) > 3 else None
        warnings.append(
            f"the object is faster than the UAV (max_speed_mps={outrun[2]:g}) in "
            f"{100 * outrun[0]:.3g} % of {outrun[1]}: {outrun_cause(truth)}")
    return Health(nonfinite, warnings, flags)


def outrun_cause(scenario=None) -> str:
    """Why the object outran the UAV, in terms of the scenario's truth model, and the remedy.

    ``scenario`` is a :class:`uavisac.simulation.scenario.Scenario` (None: the default CV
    random walk).
    """
    if scenario is not None and getattr(scenario, "trajectory_csv", None):
        return (f"the given trajectory ({scenario.trajectory_csv}) is faster than the UAV can "
                "fly; use a slower path or raise max_speed_mps")
    tau = float(getattr(scenario, "object_speed_tau_s", 0.0) or 0.0)
    if tau > 0:
        return (f"the bounded-speed truth model (object_speed_tau_s={tau:g}) still exceeds "
                "the UAV's speed; lower the initial object speed or process_noise, or raise "
                "max_speed_mps")
    return ("the CV random walk's speed grows as sqrt(q~ t); for a bounded speed set the "
            "scenario key object_speed_tau_s (--scenario-param object_speed_tau_s=5, or "
            "object_speed_tau_s = 5 in the scenario file)")


def assess_montecarlo_stats(stats, trials: int, dof: int = 2,
                            max_speed_mps: float | None = None, scenario=None) -> Health:
    """:func:`assess` of Monte Carlo statistics (``MonteCarloResult.stats`` or a mapping);
    with ``max_speed_mps`` also the ``outrun_rate`` statistic (its warning worded by the
    truth model of ``scenario``, see :func:`outrun_cause`)."""
    def col(name):
        return np.asarray(stats[name].values if hasattr(stats[name], "values")
                          else stats[name], dtype=float)[1:]

    extra = {name: col(name) for name in ("mean_pcrb_pos_actual", "mean_pcrb_vel_actual",
                                          "mean_pcrb_weighted_actual")}
    outrun = None
    if max_speed_mps is not None and "outrun_rate" in stats:
        outrun = (float(np.max(col("outrun_rate"), initial=0.0)),
                  "the trials at the worst slot", max_speed_mps, scenario)
    return assess(col("rmse_pos_m"), col("rmse_vel_mps"), col("mean_cov_pos_pos"),
                  col("mean_cov_vel_vel"), col("nees_mean"), trials, extra, dof, outrun)


def assess_simulation(result) -> Health:
    """:func:`assess` of one trial (a :class:`uavisac.simulation.SimulationResult`).

    Line geometry: errors and variances of (x, v); plane: Euclidean errors against the
    traces of the position and velocity blocks of the covariance.
    """
    tr = np.asarray(result.trace)
    tr = tr[tr[:, 0] >= 1]  # slots 1..N (the objects geometry: every object's rows)
    col = {name: tr[:, i] for i, name in enumerate(result.schema.names)}
    if "est_pos_m" in col:
        err_p = np.abs(col["est_pos_m"] - col["rel_pos_m"])
        err_v = np.abs(col["est_vel_mps"] - col["rel_vel_mps"])
        var_p, var_v, dof = col["cov_pos_pos"], col["cov_vel_vel"], 2
        speed = np.abs(col["object_vel_mps"])
    else:
        speed = np.hypot(col["object_vx_mps"], col["object_vy_mps"])
        err_p = np.hypot(col["est_x_m"] - col["rel_x_m"], col["est_y_m"] - col["rel_y_m"])
        err_v = np.hypot(col["est_vx_mps"] - col["rel_vx_mps"],
                         col["est_vy_mps"] - col["rel_vy_mps"])
        var_p = col["cov_x_x"] + col["cov_y_y"]
        var_v = col["cov_vx_vx"] + col["cov_vy_vy"]
        dof = 4
    vmax = result.params.max_speed_mps
    outrun = (float(np.mean(speed > vmax)) if speed.size else 0.0, "the slots", vmax,
              result.scenario)
    return assess(err_p, err_v, var_p, var_v, col["nees"], 1,
                  {"pcrb_pos_actual": col["pcrb_pos_actual"],
                   "pcrb_vel_actual": col["pcrb_vel_actual"]}, dof, outrun)


# ----------------------------------------------------------------------------- memory
def available_memory_bytes() -> int | None:
    """Memory available to a new allocation (``MemAvailable`` of /proc/meminfo), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return None


#: Bytes per slot of a run's statistics beyond the raw arrays (statistics Dataset, its
#: copies while writing netCDF, and the CSV text), measured: ~3 kB per slot.
_BYTES_PER_SLOT_OVERHEAD = 4096


def montecarlo_memory_bytes(slots: int, traced: int, geometry: str = "line") -> int:
    """Estimated peak memory of a Monte Carlo run of ``slots`` slots with ``traced`` traces.

    Running sums and block sums (``engine.montecarlo``), statistics, full traces and the
    output files' in-memory copies; independent of the number of trials.
    """
    from uavisac.engine.montecarlo import CHUNK_BYTES, N_ACC
    from uavisac.simulation.schema import trace_schema

    N_FIELDS = len(trace_schema(geometry))  # noqa: N806 - the engine's name
    rows = int(slots) + 1
    return int(rows * (8 * N_ACC * 4 + _BYTES_PER_SLOT_OVERHEAD)
               + rows * int(traced) * (8 * N_FIELDS * 3 + _BYTES_PER_SLOT_OVERHEAD)
               + CHUNK_BYTES)


def simulate_memory_bytes(slots: int, geometry: str = "line") -> int:
    """Estimated peak memory of ``simulate`` over ``slots`` slots (trace and its outputs)."""
    from uavisac.simulation.schema import trace_schema

    n_fields = len(trace_schema(geometry))
    return int((int(slots) + 1) * (8 * n_fields * 3 + 2 * _BYTES_PER_SLOT_OVERHEAD))


def check_memory(needed_bytes: int, what: str) -> None:
    """Refuse (ParameterError) a run whose estimated memory exceeds what is available."""
    avail = available_memory_bytes()
    if avail is not None and needed_bytes > avail:
        raise ParameterError(
            f"{what} needs about {_gb(needed_bytes)} of memory, more than the "
            f"{_gb(avail)} available; use fewer slots or traced trials")


def _gb(n: float) -> str:
    return f"{n / 2**30:.3g} GiB" if n >= 2**27 else f"{n / 2**20:.3g} MiB"


# ---------------------------------------------------------------------------- duration
def check_run_size(trials: int, slots: int, what: str, points: int = 1) -> int:
    """The trial-steps ``trials × slots × points`` of a run; refused beyond
    :data:`MAX_TRIAL_STEPS` (an absurd size, or one that overflows the engine's int64).

    Raises
    ------
    ParameterError
        Naming the sizes and the limit.
    """
    steps = int(trials) * int(slots) * int(points)  # Python ints: exact, never overflow
    if steps > MAX_TRIAL_STEPS:
        sizes = f"trials={trials} × slots={slots}" + (f" × {points} points" if points != 1
                                                       else "")
        years = MAX_TRIAL_STEPS / (2 * ENGINE_STEPS_PER_S_PER_CORE) / (365 * 86_400)
        raise ParameterError(
            f"{what} has {float(steps):.3g} trial-steps ({sizes}); allowed: at most "
            f"{MAX_TRIAL_STEPS:.0e} trial-steps (about {years:.2g} years on 2 cores at "
            f"{ENGINE_STEPS_PER_S_PER_CORE:.2g} trial-steps/s per core); use fewer trials "
            "or slots")
    return steps


def estimate_seconds(trial_steps: float, steps_per_s: float, points: int = 0,
                     point_s: float = SWEEP_POINT_S) -> float:
    """Estimated duration of a job, s: ``trial_steps`` at ``steps_per_s`` plus
    ``point_s`` per sweep point (``points``; 0 for a single run)."""
    return float(trial_steps) / steps_per_s + int(points) * point_s


def duration_note(trial_steps: float, steps_per_s: float, what: str, resumes: bool = True,
                  points: int = 0, threshold_s: float | None = None) -> str | None:
    """A line announcing the estimated duration (:func:`estimate_seconds`) when it exceeds
    ``threshold_s`` (default :data:`LONG_JOB_S`, a day), else None."""
    seconds = estimate_seconds(trial_steps, steps_per_s, points)
    if seconds <= (LONG_JOB_S if threshold_s is None else threshold_s):
        return None
    tail = " (interrupt with Ctrl-C; it resumes where it stopped)" if resumes else ""
    per_point = (f" and {SWEEP_POINT_S:g} s per point" if points else "")
    return (f"note: {what} has {float(trial_steps):.3g} trial-steps; at about "
            f"{steps_per_s:.2g} trial-steps/s{per_point} it will take about "
            f"{_duration(seconds)}{tail}")


def _duration(seconds: float) -> str:
    if seconds >= 2 * 365 * 86_400:
        return f"{seconds / (365 * 86_400):.3g} years"
    if seconds >= 2 * 86_400:
        return f"{seconds / 86_400:.3g} days"
    if seconds >= 7200:
        return f"{seconds / 3600:.3g} hours"
    return f"{seconds / 60:.3g} minutes"


def engine_is_compiled(geometry: str = "line", policy: str = "proposed") -> bool | None:
    """Whether numba's on-disk cache holds the Monte Carlo engine's loop of ``geometry`` and
    ``policy`` (None if unknown)."""
    try:
        from uavisac.engine.montecarlo import chunk_loop
        from uavisac.simulation.scenario import Scenario
        from uavisac.simulation.setup import prepare_run

        run = prepare_run(None, Scenario(geometry=geometry, slots=1), policy, None, 0)
        if run.spec.batch:  # the stepped engine's loops, one set per geometry
            from uavisac.engine.stepped import compiled

            loop = compiled(geometry)["step"]
        else:
            loop = chunk_loop(run)
        impl = loop._cache._impl
        index = loop._cache._cache_file._index_path
        return bool(os.path.exists(index)) and impl is not None
    except Exception:  # noqa: BLE001 - numba internals: say nothing when unsure
        return None
