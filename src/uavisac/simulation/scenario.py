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
    policy = "proposed"         # optional run settings
    alpha = 0.5
    seed = 0
    [params]                    # optional: any SystemParams name
    altitude_m = 50

The defaults reproduce the paper's reference set-up (Fig. 2a: Tr(M_p) ≈ 1.014 and
Tr(M̆_m) ≈ 2.38e-4 at n = 40 with α = 0.5).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from uavisac.params import ParameterError, SystemParams, check_names, read_toml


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
        CSV file with the object's trajectory (columns ``time_s``, ``position_m`` and
        optionally ``velocity_mps``); replaces the CV truth model and the initial object
        state. Linear interpolation at the slot times; velocity by differences if absent.
    """

    slots: int = 100
    object_pos_m: float = 0.0
    object_vel_mps: float = 10.0
    uav_pos_m: float = -20.0
    uav_vel_mps: float = 10.0
    prior_std_pos_m: float = 1.0
    prior_std_vel_mps: float = 1.0
    trajectory_csv: str | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "trajectory_csv":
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

    @property
    def prior_cov(self) -> np.ndarray:
        """Prior MSE matrix P_0 = diag(std_pos², std_vel²)."""
        return np.diag([self.prior_std_pos_m**2, self.prior_std_vel_mps**2])

    def replace(self, **changes: Any) -> Scenario:
        """Copy with some fields changed (validated; unknown names refused)."""
        check_names(changes, scenario_names(), "scenario key")
        return dataclasses.replace(self, **changes)

    def trajectory(self, params: SystemParams) -> tuple[np.ndarray, np.ndarray] | None:
        """Object positions and velocities at slots 0..N from the CSV, or None (CV truth)."""
        if self.trajectory_csv is None:
            return None
        return load_trajectory(Path(self.trajectory_csv), self.slots, params.slot_s)


def scenario_names() -> tuple[str, ...]:
    """Names of the scenario fields."""
    return tuple(f.name for f in dataclasses.fields(Scenario))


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
    for key in run:
        if key in params:
            raise ParameterError(f"scenario file {str(path)!r} sets {key} twice (top level "
                                 f"{run[key]!r} and [params] {params[key]!r}); keep one")
    check_names(data, scenario_names() + RUN_KEYS + ("params",), "scenario key")
    if "trajectory_csv" in data and not Path(data["trajectory_csv"]).is_absolute():
        data["trajectory_csv"] = str(path.parent / data["trajectory_csv"])
    return ScenarioFile(Scenario(**data), params, run)


def load_trajectory(path: Path, slots: int, slot_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Object positions and velocities at t = n ΔT, n = 0..slots, from a trajectory CSV."""
    if not path.is_file():
        raise FileNotFoundError(f"trajectory file {str(path)!r} not found")
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # an empty file is a warning of genfromtxt
            table = np.genfromtxt(path, delimiter=",", names=True, dtype=float,
                                  encoding="utf-8")
    except (ValueError, IndexError, UserWarning, UnicodeDecodeError) as exc:
        why = " ".join(str(exc).split())
        raise ParameterError(f"trajectory file {str(path)!r} could not be read: {why}; "
                             "allowed: a CSV with a header time_s,position_m[,velocity_mps] "
                             "and >= 2 rows") from None
    names = table.dtype.names or ()
    for col in ("time_s", "position_m"):
        if col not in names:
            raise ParameterError(
                f"trajectory file {str(path)!r} lacks column {col!r} (has: {', '.join(names)})"
            )
    t = np.atleast_1d(table["time_s"])
    p = np.atleast_1d(table["position_m"])
    if t.size < 2 or not np.all(np.isfinite(t)) or not np.all(np.isfinite(p)):
        raise ParameterError(f"trajectory file {str(path)!r} needs >= 2 finite rows")
    if np.any(np.diff(t) <= 0):
        raise ParameterError(f"trajectory file {str(path)!r}: time_s must increase strictly")
    ts = np.arange(slots + 1) * slot_s
    if t[0] > 0 or t[-1] < ts[-1] - 1e-9:
        raise ParameterError(
            f"trajectory file {str(path)!r} covers t in [{t[0]:g}, {t[-1]:g}] s; the run "
            f"needs [0, {ts[-1]:g}] s"
        )
    pos = np.interp(ts, t, p)
    if "velocity_mps" in names:
        vel = np.interp(ts, t, np.atleast_1d(table["velocity_mps"]))
    else:
        vel = np.gradient(pos, slot_s) if ts.size > 1 else np.zeros_like(pos)
    return pos, vel
