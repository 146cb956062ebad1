"""Declared schemas of the output tables: one place per table for names, order and units.

A :class:`Schema` is an ordered tuple of (name, unit) columns. The compiled kernels write
rows whose column indices are module constants (``F_*`` in the closed-loop modules, checked
against the schema at import), and every writer (CSV, netCDF), dataset and summary takes its
names and units from here: adding a column touches the schema and the kernel that fills it.
"""

from __future__ import annotations

from collections.abc import Iterable


class Schema:
    """An ordered set of columns with units.

    Parameters
    ----------
    name : str
        Table name (e.g. ``"trace"``).
    columns : iterable of (str, str)
        Column names and units, in order.
    """

    def __init__(self, name: str, columns: Iterable[tuple[str, str]]):
        self.name = name
        self.columns = tuple(columns)
        self.names = tuple(c for c, _ in self.columns)
        self.units = dict(self.columns)
        self._index = {c: i for i, c in enumerate(self.names)}
        if len(self._index) != len(self.names):
            raise ValueError(f"schema {name!r} repeats a column")

    def __len__(self) -> int:
        return len(self.names)

    def index(self, column: str) -> int:
        """Position of ``column``."""
        return self._index[column]


#: Trace of one trial in the line geometry (rows: slots 0..N; `uavisac simulate` trace.csv).
LINE_TRACE = Schema("trace", (
    ("slot", "1"), ("time_s", "s"),
    ("object_pos_m", "m"), ("object_vel_mps", "m/s"), ("uav_pos_m", "m"),
    ("uav_vel_mps", "m/s"), ("rel_pos_m", "m"), ("rel_vel_mps", "m/s"), ("elev_rad", "rad"),
    ("design_pos_m", "m"), ("pred_pos_m", "m"), ("pred_vel_mps", "m/s"),
    ("meas_elev_rad", "rad"), ("meas_delay_s", "s"), ("meas_doppler_hz", "Hz"),
    ("est_pos_m", "m"), ("est_vel_mps", "m/s"), ("cov_pos_pos", "m2"),
    ("cov_pos_vel", "m2/s"), ("cov_vel_vel", "m2/s2"),
    ("trace_Mp", "mixed (m2 + m2/s2)"), ("trace_Mm_pred", "mixed"),
    ("pcrb_pos_pred", "m2"), ("pcrb_vel_pred", "m2/s2"), ("pcrb_weighted_pred", "mixed"),
    ("pcrb_pos_actual", "m2"), ("pcrb_vel_actual", "m2/s2"),
    ("pcrb_weighted_actual", "mixed"),
    ("rate_bps_hz", "bps/Hz"), ("qos_ok", "bool"), ("design_iters", "1"), ("nees", "1"),
    ("projected", "bool"),
))

_STATE4 = ("x", "y", "vx", "vy")
_COV_UNITS = {"x": "m", "y": "m", "vx": "m/s", "vy": "m/s"}


def _cov_columns():
    out = []
    for i, a in enumerate(_STATE4):
        for b in _STATE4[i:]:
            ua, ub = _COV_UNITS[a], _COV_UNITS[b]
            unit = {("m", "m"): "m2", ("m", "m/s"): "m2/s", ("m/s", "m/s"): "m2/s2"}[(ua, ub)]
            out.append((f"cov_{a}_{b}", unit))
    return out


#: Trace of one trial in the plane geometry.
PLANE_TRACE = Schema("trace", (
    ("slot", "1"), ("time_s", "s"), ("altitude_m", "m"),
    ("uav_x_m", "m"), ("uav_y_m", "m"), ("uav_vx_mps", "m/s"), ("uav_vy_mps", "m/s"),
    ("uav_vz_mps", "m/s"),
    ("object_x_m", "m"), ("object_y_m", "m"), ("object_vx_mps", "m/s"),
    ("object_vy_mps", "m/s"),
    ("rel_x_m", "m"), ("rel_y_m", "m"), ("rel_vx_mps", "m/s"), ("rel_vy_mps", "m/s"),
    ("elev_rad", "rad"),
    ("design_x_m", "m"), ("design_y_m", "m"), ("design_altitude_m", "m"),
    ("pred_x_m", "m"), ("pred_y_m", "m"), ("pred_vx_mps", "m/s"), ("pred_vy_mps", "m/s"),
    ("meas_elev_rad", "rad"), ("meas_azim_rad", "rad"), ("meas_delay_s", "s"),
    ("meas_doppler_hz", "Hz"),
    ("est_x_m", "m"), ("est_y_m", "m"), ("est_vx_mps", "m/s"), ("est_vy_mps", "m/s"),
    *_cov_columns(),
    ("trace_Mp", "mixed (m2 + m2/s2)"),
    ("pcrb_pos_pred", "m2"), ("pcrb_vel_pred", "m2/s2"), ("pcrb_weighted_pred", "mixed"),
    ("pcrb_pos_actual", "m2"), ("pcrb_vel_actual", "m2/s2"),
    ("pcrb_weighted_actual", "mixed"),
    ("rate_bps_hz", "bps/Hz"), ("qos_ok", "bool"), ("design_iters", "1"), ("nees", "1"),
    ("projected", "bool"),
))

#: Per-slot Monte Carlo statistics (`uavisac montecarlo` stats.csv, besides ``slot``). In
#: the plane geometry the errors are Euclidean norms (mean_err_* the mean norm) and
#: mean_abs_rel_pos_m is the mean horizontal distance ρ. ``outrun_rate``: the fraction of
#: trials whose object is faster than the UAV can fly (max_speed_mps) in that slot.
#: ``projected_rate``: the fraction whose policy's design was outside the feasible set and
#: projected onto it (``design.step``; 0 for the built-in policies).
STATS = Schema("stats", (
    ("time_s", "s"),
    ("rmse_pos_m", "m"), ("rmse_vel_mps", "m/s"),
    ("mean_err_pos_m", "m"), ("mean_err_vel_mps", "m/s"),
    ("mean_abs_rel_pos_m", "m"), ("mean_elev_rad", "rad"),
    ("mean_pcrb_pos_pred", "m2"), ("mean_pcrb_vel_pred", "m2/s2"),
    ("mean_pcrb_weighted_pred", "mixed"),
    ("mean_pcrb_pos_actual", "m2"), ("mean_pcrb_vel_actual", "m2/s2"),
    ("mean_pcrb_weighted_actual", "mixed"),
    ("mean_cov_pos_pos", "m2"), ("mean_cov_vel_vel", "m2/s2"),
    ("mean_trace_Mp", "mixed (m2 + m2/s2)"),
    ("nees_mean", "1"), ("nees_lo95", "1"), ("nees_hi95", "1"),
    ("mean_rate_bps_hz", "bps/Hz"), ("qos_violation_rate", "1"),
    ("qos_infeasible_rate", "1"), ("mean_design_iters", "1"),
    ("outrun_rate", "1"), ("projected_rate", "1"),
))


def trace_schema(geometry: str) -> Schema:
    """The trace schema of ``geometry`` (its descriptor's, ``simulation.geometry``; the
    objects geometry: the wide row of ``simulation.objects_loop.OBJECTS_TRACE``)."""
    from uavisac.simulation.geometry import get_geometry

    return get_geometry(geometry).trace


__all__ = ["LINE_TRACE", "PLANE_TRACE", "STATS", "Schema", "trace_schema"]
