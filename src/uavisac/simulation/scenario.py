"""Scenarios: initial truth, prior, horizon and (optionally) a given object trajectory.

A scenario is given by flags or by a TOML file::

    slots = 100                 # horizon N (slots of slot_s seconds)
    object_pos_m = 0.0          # initial truth
    object_vel_mps = 10.0
    uav_pos_m = -20.0           # the UAV starts 20 m behind the object ...
    uav_vel_mps = 10.0          # ... with zero relative velocity
    prior_std_pos_m = 1.0       # prior P0 = diag(std_pos², std_vel²); the prior mean is the
    prior_std_vel_mps = 1.0     # true initial relative state plus an error drawn from N(0, P0)
    trajectory_csv = "obj.csv"  # optional: columns time_s, position_m [, velocity_mps]
    geometry = "line"           # "line" (default) or "plane"
    policy = "proposed"         # optional run settings
    alpha = 0.5
    seed = 0
    [params]                    # optional: any SystemParams name
    altitude_m = 50

The defaults reproduce the paper's reference set-up (Fig. 2a: Tr(M_p) ≈ 1.014 and
Tr(M̆_m) ≈ 2.38e-4 at n = 40 with α = 0.5).

The ``plane`` geometry (paper footnote 1: object and UAV in parallel planes) has its own
initial-state keys, the line's reference set-up placed on the x-axis by default::

    geometry = "plane"
    object_x_m = 0.0            # object at the origin ...
    object_y_m = 0.0
    object_vx_mps = 10.0        # ... moving at 10 m/s along x
    object_vy_mps = 0.0
    uav_x_m = -20.0             # the UAV 20 m behind, same velocity
    uav_y_m = 0.0
    uav_vx_mps = 10.0
    uav_vy_mps = 0.0
    object_turn_rate_dps = 0.0  # coordinated turn of the truth (the filter keeps its CV model)
    object_speed_tau_s = 0.0    # both geometries: mean-reverting velocity (0 = CV random walk)
    trajectory_csv = "road.csv" # optional: columns time_s, x_m, y_m [, vx_mps, vy_mps]

The prior standard deviations apply per axis. Keys of the other geometry must keep their
defaults (a line key in a plane scenario, or the reverse, is refused).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from uavisac.io import read_toml
from uavisac.params import (
    ParameterError,
    SystemParams,
    check_names,
    merge_sources,
)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """Initial truth, prior and horizon of a closed-loop run.

    Parameters
    ----------
    slots : int
        Number of slots N >= 1.
    object_pos_m, object_vel_mps : float
        Initial object position (m) and velocity (m/s).
    uav_pos_m, uav_vel_mps : float
        Initial UAV position (m) and velocity (m/s).
    prior_std_pos_m, prior_std_vel_mps : float
        Prior standard deviations (> 0) of the relative position and velocity.
    trajectory_csv : str or None
        CSV file with the object's trajectory (line: columns ``time_s``, ``position_m`` and
        optionally ``velocity_mps``; plane: ``time_s``, ``x_m``, ``y_m`` and optionally
        ``vx_mps``, ``vy_mps``); replaces the truth model and the initial object state (the
        same path for every trial; the measurement noise differs). Linear interpolation at
        the slot times; velocity by differences if absent.
    geometry : {"line", "plane"}
        The paper's straight line with a ULA (default), or the plane with a planar array.
    object_x_m, object_y_m, object_vx_mps, object_vy_mps : float
        Plane geometry: initial object position (m) and velocity (m/s).
    uav_x_m, uav_y_m, uav_vx_mps, uav_vy_mps : float
        Plane geometry: initial UAV position (m) and horizontal velocity (m/s).
    object_turn_rate_dps : float
        Plane geometry: the truth moves on a coordinated turn at this rate, deg/s (positive
        counter-clockwise), with the CV process noise on top; 0 = constant velocity.
    objects : tuple
        Objects geometry (issue 18): the ``[[objects]]`` tables (mappings of
        ``simulation.objects_loop.OBJECT_KEYS``), stored as tuples in that order; empty: one
        object, the plane's default. The UAV starts at ``uav_x_m`` … ``uav_vy_mps``.
    served_object : int
        Objects geometry: the index of the object whose device is served (QoS).
    objective : {"sum", "max"}
        Objects geometry: Σ_k w_k f_k or max_k w_k f_k.
    object_speed_tau_s : float
        Both geometries: the object's velocity reverts to its initial value with this time
        constant, s (each slot its deviation is multiplied by exp(−ΔT/τ) before the CV
        process noise is added), so that its speed stays bounded (stationary deviation std
        √(q~ ΔT / (1 − e^(−2ΔT/τ))) ≈ √(q~ τ / 2) per axis; 3.5 m/s for q~ = 5, τ = 5 s).
        0 (default): the paper's CV random walk, whose speed grows without bound (√(q~ t)).
        The filter keeps its CV model.
    measurement_model : {"gaussian", "signal"}
        The paper's Gaussian measurements (default), or estimates from synthesised echoes
        (``uavisac.simulation.signal_loop``; ``simulate`` only; needs a ``waveform``).
    waveform : dict or None
        A ``[waveform]`` table (``kind = "ofdm"``, ``subcarriers``, ``subcarrier_spacing_hz``,
        ``symbols``; or ``kind = "single-carrier"``, ``bandwidth_hz``, ``symbols``): its a_i
        and resource elements replace a1..a4 and n_symbols in both measurement models.
    """

    slots: int = 100
    object_pos_m: float = 0.0
    object_vel_mps: float = 10.0
    uav_pos_m: float = -20.0
    uav_vel_mps: float = 10.0
    prior_std_pos_m: float = 1.0
    prior_std_vel_mps: float = 1.0
    trajectory_csv: str | None = None
    geometry: str = "line"
    object_x_m: float = 0.0
    object_y_m: float = 0.0
    object_vx_mps: float = 10.0
    object_vy_mps: float = 0.0
    uav_x_m: float = -20.0
    uav_y_m: float = 0.0
    uav_vx_mps: float = 10.0
    uav_vy_mps: float = 0.0
    object_turn_rate_dps: float = 0.0
    object_speed_tau_s: float = 0.0
    measurement_model: str = "gaussian"
    waveform: dict | None = None
    objects: tuple = ()
    served_object: int = 0
    objective: str = "sum"

    def __post_init__(self) -> None:
        from uavisac.simulation.geometry import GEOMETRIES

        _check_trajectory_name(self.trajectory_csv)
        _check_measurement_model(self)
        if not isinstance(self.geometry, str) or self.geometry not in GEOMETRIES:
            raise ParameterError(
                f"scenario geometry={self.geometry!r} is not allowed; allowed: "
                f"{', '.join(GEOMETRIES)}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("trajectory_csv", "geometry", "measurement_model", "waveform",
                          "objects", "objective"):
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value
            ):
                raise ParameterError(f"scenario {f.name}={value!r} is not a finite number")
        if int(self.slots) != self.slots or self.slots < 1:
            raise ParameterError(
                f"scenario slots={self.slots!r} out of range; allowed: integer >= 1"
            )
        object.__setattr__(self, "slots", int(self.slots))
        for name in ("prior_std_pos_m", "prior_std_vel_mps"):
            if getattr(self, name) <= 0:
                raise ParameterError(
                    f"scenario {name}={getattr(self, name)!r} out of range; allowed: > 0"
                )
        from uavisac.simulation.objects_loop import check_objects_scenario  # issue 18

        objs = check_objects_scenario(self)
        object.__setattr__(self, "objects", objs)
        own = set(GEOMETRIES[self.geometry].scenario_keys)
        for g in GEOMETRIES.values():
            for name in g.scenario_keys:
                if name not in own and getattr(self, name) != _DEFAULTS[name]:
                    owners = [o.name for o in GEOMETRIES.values() if name in o.scenario_keys]
                    raise ParameterError(
                        f"scenario {name}={getattr(self, name)!r} applies to the "
                        f"{' and '.join(owners)} geometry only; this scenario has "
                        f"geometry={self.geometry!r}")
        if self.object_speed_tau_s < 0:
            raise ParameterError(
                f"scenario object_speed_tau_s={self.object_speed_tau_s!r} out of range; "
                "allowed: 0 (off) or > 0 s")
        if abs(self.object_turn_rate_dps) > 360.0:
            raise ParameterError(
                f"scenario object_turn_rate_dps={self.object_turn_rate_dps!r} out of range; "
                "allowed: [-360, 360]")

    @property
    def prior_cov(self) -> np.ndarray:
        """Prior MSE matrix P_0 = diag(std_pos², std_vel²)."""
        return np.diag([self.prior_std_pos_m**2, self.prior_std_vel_mps**2])

    def replace(self, **changes: Any) -> Scenario:
        """Copy with some fields changed (validated; unknown names refused)."""
        check_names(changes, scenario_names(), "scenario key")
        return dataclasses.replace(self, **changes)

    def trajectory(self, params: SystemParams) -> tuple[np.ndarray, np.ndarray] | None:
        """Line geometry: object positions and velocities at slots 0..N from the CSV, or
        None (CV truth)."""
        if self.trajectory_csv is None:
            return None
        return load_trajectory(Path(self.trajectory_csv), self.slots, params.slot_s)

    def path(self, params: SystemParams) -> np.ndarray:
        """The object's given path at slots 0..N as an array (slots + 1, 4), NaN without one.

        Columns: line (position m, velocity m/s, NaN, NaN); plane (x m, y m, v_x m/s,
        v_y m/s). NaN rows mean "move by the truth model".
        """
        from uavisac.simulation.geometry import get_geometry

        out = np.full((self.slots + 1, 4), np.nan)
        if self.trajectory_csv is None:
            return out
        pos, vel = get_geometry(self.geometry).path_columns
        out[:, :2 * len(pos)] = load_path(Path(self.trajectory_csv), self.slots,
                                          params.slot_s, pos, vel)
        return out

    def initial_state(self) -> np.ndarray:
        """Initial truth: line (obj pos, obj vel, UAV pos, UAV vel); plane (obj x, y, v_x,
        v_y, UAV x, y, v_x, v_y). A given path replaces the object's part (see
        :meth:`path`)."""
        from uavisac.simulation.geometry import get_geometry

        return np.array([getattr(self, name)
                         for name in get_geometry(self.geometry).start_keys], dtype=float)


_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Scenario)}


def scenario_names() -> tuple[str, ...]:
    """Names of the scenario fields."""
    return tuple(f.name for f in dataclasses.fields(Scenario))


@dataclasses.dataclass(frozen=True)
class ScenarioKeySpec:
    """Documentation of one scenario key (``uavisac params``, ``--scenario-param``).

    Attributes
    ----------
    unit, meaning : str
    geometry : str
        ``"line"``, ``"plane"`` or ``"both"``: the geometries the key applies to.
    allowed : str
        The allowed values as text (checked by :class:`Scenario`).
    option : str
        How to set it on the command line (``--scenario-param`` unless it has its own).
    """

    unit: str
    meaning: str
    geometry: str = "both"
    allowed: str = "finite"
    option: str = "--scenario-param"


#: Every scenario key, documented (an import-time check keeps this and the fields equal).
SCENARIO_KEYS: dict[str, ScenarioKeySpec] = {
    "slots": ScenarioKeySpec("1", "horizon N in slots", allowed="integer >= 1",
                             option="--slots"),
    "object_pos_m": ScenarioKeySpec("m", "initial object position", "line"),
    "object_vel_mps": ScenarioKeySpec("m/s", "initial object velocity", "line"),
    "uav_pos_m": ScenarioKeySpec("m", "initial UAV position", "line"),
    "uav_vel_mps": ScenarioKeySpec("m/s", "initial UAV velocity", "line"),
    "prior_std_pos_m": ScenarioKeySpec("m", "prior standard deviation of the relative "
                                       "position (per axis)", allowed="> 0"),
    "prior_std_vel_mps": ScenarioKeySpec("m/s", "prior standard deviation of the relative "
                                         "velocity (per axis)", allowed="> 0"),
    "trajectory_csv": ScenarioKeySpec("", "CSV file of the object's given path",
                                      allowed="a file", option="scenario file"),
    "geometry": ScenarioKeySpec("", "line, plane or objects", allowed="line, plane, objects",
                                option="--geometry"),
    "object_x_m": ScenarioKeySpec("m", "initial object x", "plane"),
    "object_y_m": ScenarioKeySpec("m", "initial object y", "plane"),
    "object_vx_mps": ScenarioKeySpec("m/s", "initial object velocity along x", "plane"),
    "object_vy_mps": ScenarioKeySpec("m/s", "initial object velocity along y", "plane"),
    "uav_x_m": ScenarioKeySpec("m", "initial UAV x", "plane"),
    "uav_y_m": ScenarioKeySpec("m", "initial UAV y", "plane"),
    "uav_vx_mps": ScenarioKeySpec("m/s", "initial UAV velocity along x", "plane"),
    "uav_vy_mps": ScenarioKeySpec("m/s", "initial UAV velocity along y", "plane"),
    "object_turn_rate_dps": ScenarioKeySpec("deg/s", "coordinated-turn rate of the truth "
                                            "(0: constant velocity)", "plane",
                                            allowed="[-360, 360]"),
    "object_speed_tau_s": ScenarioKeySpec("s", "time constant of the object's mean-reverting "
                                          "velocity (0: the CV random walk, unbounded "
                                          "speed)", allowed="0 or > 0"),
    "measurement_model": ScenarioKeySpec("", "gaussian (the paper's) or signal (estimates "
                                         "from synthesised echoes; montecarlo runs it trial by "
                                         "trial in Python)",
                                         allowed="gaussian, signal", option="scenario file"),
    "waveform": ScenarioKeySpec("", "[waveform] table: its a_i and resource elements "
                                "replace a1..a4 and n_symbols", allowed="a table",
                                option="scenario file"),
    "objects": ScenarioKeySpec("", "[[objects]] tables: x_m, y_m, vx_mps, vy_mps, optional "
                               "turn_rate_dps, trajectory_csv, prior_std_pos_m, "
                               "prior_std_vel_mps, weight", "objects",
                               allowed="1..16 tables", option="scenario file or --objects"),
    "served_object": ScenarioKeySpec("1", "index of the object whose device is served",
                                     "objects", allowed="0..M-1", option="scenario file"),
    "objective": ScenarioKeySpec("", "sum or max of the weighted objects' PCRBs", "objects",
                                 allowed="sum, max", option="scenario file"),
}
if set(SCENARIO_KEYS) != set(scenario_names()):  # pragma: no cover - a programming error
    raise RuntimeError("SCENARIO_KEYS and the Scenario fields differ: "
                       f"{sorted(set(SCENARIO_KEYS) ^ set(scenario_names()))}")

#: Scenario keys that ``--scenario-param NAME=VALUE`` sets (the numeric ones without an
#: option of their own).
SCENARIO_PARAM_KEYS = tuple(n for n, k in SCENARIO_KEYS.items() if k.option ==
                            "--scenario-param")


def scenario_param_sources(items) -> list[tuple[str, dict[str, float]]]:
    """``--scenario-param NAME=VALUE`` items as sources of :func:`uavisac.params.merge_sources`.

    Raises
    ------
    ParameterError
        For a malformed item, a name that is not a settable scenario key (with the closest
        suggestion) or a value that is not a number.
    """
    from uavisac.params import parse_assignment, parse_number

    sources = []
    for item in items or ():
        name, text = parse_assignment(item, "--scenario-param")
        if name in SCENARIO_KEYS and name not in SCENARIO_PARAM_KEYS:
            raise ParameterError(f"--scenario-param {item!r}: {name} is set with "
                                 f"{SCENARIO_KEYS[name].option}, not --scenario-param")
        check_names([name], SCENARIO_PARAM_KEYS, "scenario key",
                    "allowed: see `uavisac params`, table 'scenario keys'")
        sources.append((f"--scenario-param {name}={text}",
                        {name: parse_number(name, text, what="scenario key")}))
    return sources


RUN_KEYS = ("policy", "alpha", "seed")


@dataclasses.dataclass(frozen=True)
class ScenarioFile:
    """Contents of a scenario TOML file: scenario, parameter overrides, run settings."""

    scenario: Scenario
    params: dict[str, Any]
    run: dict[str, Any]


def load_scenario_file(path: Path) -> ScenarioFile:
    """Read a scenario TOML file (see module docstring); unknown keys are refused."""
    path = Path(path)
    data = read_toml(path, "scenario file")
    params = data.pop("params", {})
    if not isinstance(params, dict):
        raise ParameterError(f"scenario file {str(path)!r}: [params] must be a table")
    SystemParams.check_names(params)
    run = {key: data.pop(key) for key in RUN_KEYS if key in data}
    merge_sources([(f"the top level of scenario file {str(path)!r}", run),
                   (f"[params] of scenario file {str(path)!r}", params)])  # no conflict
    check_names(data, scenario_names() + RUN_KEYS + ("params",), "scenario key")
    _check_trajectory_name(data.get("trajectory_csv"))
    if "trajectory_csv" in data and not Path(data["trajectory_csv"]).is_absolute():
        data["trajectory_csv"] = str(path.parent / data["trajectory_csv"])
    for o in data.get("objects", ()) if isinstance(data.get("objects"), list) else ():
        csv = o.get("trajectory_csv") if isinstance(o, dict) else None
        if isinstance(csv, str) and not Path(csv).is_absolute():  # relative to the file
            o["trajectory_csv"] = str(path.parent / csv)
    return ScenarioFile(Scenario(**data), params, run)


def _check_measurement_model(scenario: Scenario) -> None:
    """``measurement_model`` and ``waveform`` of a scenario, checked (one line each)."""
    from uavisac.simulation.signal_loop import MEASUREMENT_MODELS, scenario_waveform

    if scenario.measurement_model not in MEASUREMENT_MODELS:
        raise ParameterError(f"scenario measurement_model={scenario.measurement_model!r} is "
                             f"not allowed; allowed: {', '.join(MEASUREMENT_MODELS)}")
    if scenario.waveform is not None and not isinstance(scenario.waveform, dict):
        raise ParameterError(f"scenario waveform={scenario.waveform!r} is not allowed; "
                             "allowed: a [waveform] table")
    scenario_waveform(scenario)
    if scenario.measurement_model == "signal":
        if scenario.waveform is None:
            raise ParameterError("scenario measurement_model='signal' needs a [waveform] "
                                 "table (kind = \"ofdm\" or \"single-carrier\")")


def _check_trajectory_name(value: Any) -> None:
    """``trajectory_csv`` must be None or a non-empty file name (a string)."""
    if value is not None and (not isinstance(value, str) or not value.strip()):
        raise ParameterError(f"scenario trajectory_csv={value!r} is not allowed; allowed: the "
                             'name of a CSV file, e.g. trajectory_csv = "road.csv"')


def load_trajectory(path: Path, slots: int, slot_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Line geometry: object positions and velocities at t = n ΔT, n = 0..slots, from a
    trajectory CSV (columns time_s, position_m [, velocity_mps])."""
    out = load_path(path, slots, slot_s, ("position_m",), ("velocity_mps",))
    return out[:, 0], out[:, 1]


def load_path(path: Path, slots: int, slot_s: float, pos_cols: tuple[str, ...],
              vel_cols: tuple[str, ...]) -> np.ndarray:
    """A path CSV sampled at t = n ΔT, n = 0..slots: array (slots + 1, 2 len(pos_cols)).

    Positions (columns ``pos_cols``) are interpolated linearly; velocities from the columns
    ``vel_cols`` when all are present, else by differences of the sampled positions.
    """
    import io
    import warnings

    from uavisac.io import read_input_text

    text = read_input_text(path, "trajectory file")  # a UTF-8 byte-order mark is accepted
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # an empty file is a warning of genfromtxt
            table = np.genfromtxt(io.StringIO(text), delimiter=",", names=True, dtype=float)
    except (ValueError, IndexError, UserWarning) as exc:
        why = " ".join(str(exc).split())
        raise ParameterError(f"trajectory file {str(path)!r} could not be read: {why}; "
                             "allowed: a CSV with a header time_s,position_m[,velocity_mps] "
                             "and >= 2 rows") from None
    names = table.dtype.names or ()
    for col in ("time_s", *pos_cols):
        if col not in names:
            raise ParameterError(
                f"trajectory file {str(path)!r} lacks column {col!r} (has: {', '.join(names)})"
            )
    t = np.atleast_1d(table["time_s"])
    ps = [np.atleast_1d(table[c]) for c in pos_cols]
    if t.size < 2 or not np.all(np.isfinite(t)) or not all(np.all(np.isfinite(p)) for p in ps):
        raise ParameterError(f"trajectory file {str(path)!r} needs >= 2 finite rows")
    if np.any(np.diff(t) <= 0):
        raise ParameterError(f"trajectory file {str(path)!r}: time_s must increase strictly")
    ts = np.arange(slots + 1) * slot_s
    if t[0] > 0 or t[-1] < ts[-1] - 1e-9:
        raise ParameterError(
            f"trajectory file {str(path)!r} covers t in [{t[0]:g}, {t[-1]:g}] s; the run "
            f"needs [0, {ts[-1]:g}] s"
        )
    npos = len(pos_cols)
    out = np.empty((ts.size, 2 * npos))
    have_vel = all(c in names for c in vel_cols)
    with np.errstate(all="ignore"):  # huge values are refused below, not warned about
        for i, p in enumerate(ps):
            out[:, i] = np.interp(ts, t, p)
            if have_vel:
                v = np.atleast_1d(table[vel_cols[i]])
                if not np.all(np.isfinite(v)):
                    raise ParameterError(
                        f"trajectory file {str(path)!r}: column {vel_cols[i]!r} is not finite")
                out[:, npos + i] = np.interp(ts, t, v)
            else:
                out[:, npos + i] = (np.gradient(out[:, i], slot_s) if ts.size > 1
                                    else np.zeros(ts.size))
    if not np.all(np.isfinite(out)):
        what = "the positions or velocities" if have_vel else "the velocities (differences)"
        raise ParameterError(
            f"trajectory file {str(path)!r}: its values are too large — {what} sampled "
            "at the slots are not finite; allowed: positions and speeds well below 1e300")
    return out
