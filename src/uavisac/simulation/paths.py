"""Example object paths of the plane geometry (the files in ``examples/`` are written by
these functions, ``python examples/make_paths.py``).

- :func:`road_bend`: a road with a 90° bend: 80 m east at 10 m/s, a quarter circle of radius
  20 m turning left, then north.
- :func:`roundabout`: a closed loop: laps of a circle of radius 30 m at 10 m/s around (0, 30),
  starting at the origin heading east.

Each returns the columns (time_s, x_m, y_m, vx_mps, vy_mps) sampled every ``dt_s``;
:func:`write_path_csv` writes them in the trajectory-CSV format of the plane geometry
(``Scenario.trajectory_csv``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: Columns of a plane trajectory CSV.
PATH_COLUMNS = ("time_s", "x_m", "y_m", "vx_mps", "vy_mps")


def road_bend(speed_mps: float = 10.0, straight_m: float = 80.0, radius_m: float = 20.0,
              duration_s: float = 30.0, dt_s: float = 0.05):
    """A road with a 90° left bend (see the module docstring); arrays of the path columns."""
    t = np.arange(0.0, duration_s + dt_s / 2, dt_s)
    s = speed_mps * t  # arc length travelled
    arc = 0.5 * math.pi * radius_m
    x = np.empty_like(t)
    y = np.empty_like(t)
    vx = np.empty_like(t)
    vy = np.empty_like(t)
    a = s <= straight_m
    x[a], y[a], vx[a], vy[a] = s[a], 0.0, speed_mps, 0.0
    b = (s > straight_m) & (s <= straight_m + arc)
    th = (s[b] - straight_m) / radius_m
    x[b] = straight_m + radius_m * np.sin(th)
    y[b] = radius_m * (1.0 - np.cos(th))
    vx[b] = speed_mps * np.cos(th)
    vy[b] = speed_mps * np.sin(th)
    c = s > straight_m + arc
    x[c] = straight_m + radius_m
    y[c] = radius_m + (s[c] - straight_m - arc)
    vx[c], vy[c] = 0.0, speed_mps
    return t, x, y, vx, vy


def roundabout(speed_mps: float = 10.0, radius_m: float = 30.0, laps: int = 2,
               dt_s: float = 0.05):
    """Laps of a circle (see the module docstring); arrays of the path columns."""
    period = 2.0 * math.pi * radius_m / speed_mps
    t = np.arange(0.0, laps * period + dt_s / 2, dt_s)
    th = speed_mps * t / radius_m
    return (t, radius_m * np.sin(th), radius_m * (1.0 - np.cos(th)), speed_mps * np.cos(th),
            speed_mps * np.sin(th))


def write_path_csv(path: Path, cols) -> Path:
    """Write path columns (time_s, x_m, y_m, vx_mps, vy_mps) as a trajectory CSV."""
    from uavisac.io import write_csv

    return write_csv(Path(path), dict(zip(PATH_COLUMNS, cols, strict=True)))


__all__ = ["PATH_COLUMNS", "road_bend", "roundabout", "write_path_csv"]
