"""The geometries, each described once: what the trial loops need to run it.

A :class:`Geometry` names the kernels of one geometry with the signatures the trial loops
call (the single-trial simulator in Python, the Monte Carlo engine compiled), its trace
schema, the lengths of its carried state and output row, the dimension of its state (the
NEES degrees of freedom) and how its model constants are made. :data:`GEOMETRIES` holds
them by name; ``docs/architecture.md`` says how a third one is added.

Uniform kernel signatures (``uavisac._jit.jitable``, inlined):

- ``init(S, out, tkey, init, k)``: slot 0 (truth, prior; the policy's state NaN-filled);
- ``slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth, k, path,
  work)``: slot n >= 1 with the policy kernel ``policy`` (``design.step.policy_kernel``) and
  the object's given path ``path`` (rows per slot, NaN: the truth model);
- ``accumulate(acc, out, gamma, vmax)``: add one output row to the per-slot sums
  :data:`ACC_FIELDS` (the Monte Carlo statistics).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.bounds.steady_state import LINE_STATIONARY, PLANE_STATIONARY, StationaryModel
from uavisac.design.registry import GEOMETRIES as POLICY_GEOMETRIES
from uavisac.design.step import KERNEL_ADAPTERS
from uavisac.params import ParameterError
from uavisac.simulation import closed_loop as cl
from uavisac.simulation import objects_loop as ol
from uavisac.simulation import plane_loop as pl
from uavisac.simulation import signal_loop as sig
from uavisac.simulation.batch import LINE_BATCH, PLANE_BATCH, BatchKernels
from uavisac.simulation.schema import LINE_TRACE, PLANE_TRACE, Schema
from uavisac.simulation.tracking import (
    LINE_TRACKER,
    OBJECTS_TRACKER,
    PLANE_TRACKER,
    TrackerKernels,
)

#: Per-slot sums accumulated over trials (columns of the engine's partial sums).
ACC_FIELDS = (
    "se_pos", "se_vel", "err_pos", "err_vel", "abs_rel_pos", "elev",
    "pcrb_pos_pred", "pcrb_vel_pred", "pcrb_w_pred",
    "pcrb_pos_act", "pcrb_vel_act", "pcrb_w_act",
    "nees", "rate", "qos_violation", "qos_infeasible", "iters",
    "cov_pos", "cov_vel", "tr_mp", "outrun", "projected",
)
(A_SE_POS, A_SE_VEL, A_ERR_POS, A_ERR_VEL, A_ABS_REL_POS, A_ELEV,
 A_PCRB_POS_PRED, A_PCRB_VEL_PRED, A_PCRB_W_PRED,
 A_PCRB_POS_ACT, A_PCRB_VEL_ACT, A_PCRB_W_ACT,
 A_NEES, A_RATE, A_QOS_VIOL, A_QOS_INF, A_ITERS,
 A_COV_POS, A_COV_VEL, A_TR_MP, A_OUTRUN, A_PROJECTED) = range(22)
N_ACC = 22
assert len(ACC_FIELDS) == N_ACC


# ------------------------------------------------------------------------------ the line
@jitable(inline="always")
def line_init(S, out, tkey, init, k):
    """Slot 0 of a line trial (``closed_loop.init_trial``; ``init``: the initial truth then
    (p0_11, p0_12, p0_22))."""
    cl.init_trial(S, out, tkey, init[0], init[1], init[2], init[3], init[4], init[5], init[6],
                  k)


@jitable(inline="always")
def line_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth, k,
              path, work):
    """Slot n of a line trial (``closed_loop.closed_loop_slot``)."""
    cl.closed_loop_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, k,
                        path[n, 0], path[n, 1], truth, work)


#: The output columns the two geometries' rows share, in the order of
#: :func:`_accumulate_common`: elevation, the six PCRBs, NEES, rate, qos_ok, design
#: iterations, trace of M_p, projected.
_LINE_SHARED = (cl.F_ELEV, cl.F_PCRB_POS_PRED, cl.F_PCRB_VEL_PRED, cl.F_PCRB_W_PRED,
                cl.F_PCRB_POS_ACT, cl.F_PCRB_VEL_ACT, cl.F_PCRB_W_ACT, cl.F_NEES, cl.F_RATE,
                cl.F_QOS_OK, cl.F_ITERS, cl.F_TR_MP, cl.F_PROJECTED)
_PLANE_SHARED = (pl.PF_ELEV, pl.PF_PCRB_POS_PRED, pl.PF_PCRB_VEL_PRED, pl.PF_PCRB_W_PRED,
                 pl.PF_PCRB_POS_ACT, pl.PF_PCRB_VEL_ACT, pl.PF_PCRB_W_ACT, pl.PF_NEES,
                 pl.PF_RATE, pl.PF_QOS_OK, pl.PF_ITERS, pl.PF_TR_MP, pl.PF_PROJECTED)


@jitable(inline="always")
def _accumulate_common(acc, out, gamma, c):
    """Add the statistics both geometries share (columns ``c``, as :data:`_LINE_SHARED`)."""
    acc[A_ELEV] += out[c[0]]
    acc[A_PCRB_POS_PRED] += out[c[1]]
    acc[A_PCRB_VEL_PRED] += out[c[2]]
    acc[A_PCRB_W_PRED] += out[c[3]]
    acc[A_PCRB_POS_ACT] += out[c[4]]
    acc[A_PCRB_VEL_ACT] += out[c[5]]
    acc[A_PCRB_W_ACT] += out[c[6]]
    acc[A_NEES] += out[c[7]]
    acc[A_RATE] += out[c[8]]
    if out[c[8]] < gamma:
        acc[A_QOS_VIOL] += 1.0
    if out[c[9]] == 0.0:
        acc[A_QOS_INF] += 1.0
    acc[A_ITERS] += out[c[10]]
    acc[A_TR_MP] += out[c[11]]
    if out[c[12]] == 1.0:
        acc[A_PROJECTED] += 1.0


@jitable(inline="always")
def line_accumulate(acc, out, gamma, vmax):
    """Add a line output row to the per-slot sums."""
    ep = out[cl.F_EST_POS] - out[cl.F_REL_POS]
    ev = out[cl.F_EST_VEL] - out[cl.F_REL_VEL]
    acc[A_SE_POS] += ep * ep
    acc[A_SE_VEL] += ev * ev
    acc[A_ERR_POS] += ep
    acc[A_ERR_VEL] += ev
    acc[A_ABS_REL_POS] += abs(out[cl.F_REL_POS])
    _accumulate_common(acc, out, gamma, _LINE_SHARED)
    acc[A_COV_POS] += out[cl.F_COV11]
    acc[A_COV_VEL] += out[cl.F_COV22]
    if abs(out[cl.F_OBJ_VEL]) > vmax:
        acc[A_OUTRUN] += 1.0


# ----------------------------------------------------------------------------- the plane
@jitable(inline="always")
def plane_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21, lq22, truth, k,
               path, work):
    """Slot n of a plane trial (``plane_loop.plane_closed_loop_slot``)."""
    pl.plane_closed_loop_slot(S, out, tkey, n, policy, alpha, x_star, options, lq11, lq21,
                              lq22, truth, k, path[n, 0], path[n, 1], path[n, 2], path[n, 3],
                              work)


@jitable(inline="always")
def plane_accumulate(acc, out, gamma, vmax):
    """Add a plane output row to the per-slot sums: squared errors and errors as Euclidean
    norms, ρ for the relative distance, block traces for the covariances."""
    ex = out[pl.PF_EST_X] - out[pl.PF_REL_X]
    ey = out[pl.PF_EST_Y] - out[pl.PF_REL_Y]
    evx = out[pl.PF_EST_VX] - out[pl.PF_REL_VX]
    evy = out[pl.PF_EST_VY] - out[pl.PF_REL_VY]
    sp = ex * ex + ey * ey
    sv = evx * evx + evy * evy
    acc[A_SE_POS] += sp
    acc[A_SE_VEL] += sv
    acc[A_ERR_POS] += np.sqrt(sp)
    acc[A_ERR_VEL] += np.sqrt(sv)
    acc[A_ABS_REL_POS] += np.sqrt(out[pl.PF_REL_X] ** 2 + out[pl.PF_REL_Y] ** 2)
    _accumulate_common(acc, out, gamma, _PLANE_SHARED)
    acc[A_COV_POS] += out[pl.PF_COV] + out[pl.PF_COV + 4]
    acc[A_COV_VEL] += out[pl.PF_COV + 7] + out[pl.PF_COV + 9]
    if out[pl.PF_OBJ_VX] ** 2 + out[pl.PF_OBJ_VY] ** 2 > vmax * vmax:
        acc[A_OUTRUN] += 1.0


@dataclasses.dataclass(frozen=True)
class Geometry:
    """One geometry of the closed loop.

    Attributes
    ----------
    name : str
    state_dim : int
        Dimension of the relative state (2: x, v; 4: x, y, v_x, v_y): the NEES degrees of
        freedom.
    trace : Schema
        Columns of its trace (``simulation.schema``).
    n_state : int
        Floats of carried state before the policy's (the policy's follow).
    n_fields : int
        Floats of an output row (``len(trace)``).
    init, slot, accumulate : kernel
        The uniform kernels (module docstring).
    constants : callable
        ``constants(params)``: the model constants its kernels read.
    tracker : TrackerKernels or None
        What the real-time tracker (``engine.realtime.Tracker``) needs: its state layout and
        plan / update kernels (``simulation.tracking``); None: no tracker.
    stationary : StationaryModel or None
        Its steady-state bound (``bounds.steady_state``; ``uavisac steady-state``); None:
        none.
    start_keys : tuple of str
        The ``Scenario`` fields of the initial truth, in the order of the init kernel's
        ``init`` vector (the object's state, then the UAV's).
    scenario_keys : tuple of str
        The ``Scenario`` fields of this geometry only (``start_keys`` and others); another
        geometry's scenario keeps them at their defaults.
    path_columns : (tuple of str, tuple of str)
        Position and velocity columns of a given path's CSV (``trajectory_csv``); the
        loaded path (positions, then velocities) replaces the first entries of ``init``.
    velocity_index : tuple of int
        Indices of the object's velocity in ``init`` (the bounded-speed truth's mean).
    roles : TraceRoles
        Which trace columns the summary reads (``simulator.summarise``).
    batch : BatchKernels or None
        Its part of batch policies and the stepped engine (``simulation.batch``): context
        fields, the context kernel, the given-design kernel, the designs' shapes; None: no
        batch policies.
    signal_slot : callable or None
        Its slot with signal-level measurements (``simulation.signal_loop``; the uniform
        slot signature plus the run's ``SensingSetup``), for
        ``measurement_model = "signal"``; None: not available.
    acc_width : int
        Columns of its per-slot sums (the engine's block sums): :data:`N_ACC`, or more for a
        geometry that accumulates more (the objects geometry: :data:`N_ACC` per object and
        the objective's aggregate); the first :data:`N_ACC` are the statistics of
        :data:`ACC_FIELDS`.
    setup : callable or None
        ``setup(scenario, params) -> (init, path)``: the initial array and the given paths
        of a run when the scenario's own (``Scenario.initial_state``, ``Scenario.path``)
        do not describe it (the objects geometry); None: those.
    output_trace : Schema or None
        The rows of ``simulate``'s output when they are not the trace's (the objects
        geometry: one row per slot and object); None: the trace.
    to_output : callable or None
        ``to_output(trace) -> rows`` of :attr:`output_trace`.
    summary_extra : callable or None
        ``summary_extra(col, se_pos, se_vel) -> dict``: metrics the summary adds (columns
        of the output rows of slots 1..N, squared position and velocity errors).
    units : UnitSums or None
        For a geometry whose per-slot sums hold the statistics of several units (the
        objects geometry: one block of :data:`N_ACC` columns per object) and aggregates
        over them: what the engine's per-unit statistics, ``stats.csv`` / ``stats.nc`` and
        the summary read (``engine.montecarlo.unit_stats``); None: one unit.
    """

    name: str
    state_dim: int
    trace: Schema
    n_state: int
    n_fields: int
    init: Callable
    slot: Callable
    accumulate: Callable
    constants: Callable
    tracker: TrackerKernels | None
    stationary: StationaryModel | None
    start_keys: tuple[str, ...]
    scenario_keys: tuple[str, ...]
    path_columns: tuple[tuple[str, ...], tuple[str, ...]]
    velocity_index: tuple[int, ...]
    roles: TraceRoles
    batch: BatchKernels | None = None
    signal_slot: Callable | None = None
    acc_width: int = N_ACC
    setup: Callable | None = None
    output_trace: Schema | None = None
    to_output: Callable | None = None
    summary_extra: Callable | None = None
    units: UnitSums | None = None

    def policies(self) -> tuple[str, ...]:
        """The names of the registered policies of this geometry (``uavisac policies``)."""
        from uavisac.design.registry import policy_names

        return tuple(policy_names(self.name))


class UnitSums(NamedTuple):
    """The units of a geometry's per-slot sums (:attr:`Geometry.units`).

    Attributes
    ----------
    dim : str
        Name of the units' dimension in ``stats.nc`` and of the column of ``stats.csv``
        (``"object"``); the summary lists the units' metrics under ``dim + "s"``.
    count : callable
        ``count(scenario) -> int``: units of a run; unit i's statistics are the sums'
        columns [i N_ACC, (i + 1) N_ACC).
    aggregates : tuple of (str, int)
        Per-slot sums over the units (name, column): their trial means are stored beside
        the units' statistics, and their slot means in the summary as ``mean_<name>``.
    attrs : callable
        ``attrs(scenario) -> dict``: attributes of the per-unit dataset.
    """

    dim: str
    count: Callable
    aggregates: tuple[tuple[str, int], ...]
    attrs: Callable


class TraceRoles(NamedTuple):
    """Trace columns by role, for summaries: the estimated and true relative position and
    velocity components, the object's velocity components, and the columns reported at the
    last slot (summary key → column)."""

    est_pos: tuple[str, ...]
    rel_pos: tuple[str, ...]
    est_vel: tuple[str, ...]
    rel_vel: tuple[str, ...]
    object_vel: tuple[str, ...]
    final: dict[str, str]


_LINE_ROLES = TraceRoles(("est_pos_m",), ("rel_pos_m",), ("est_vel_mps",), ("rel_vel_mps",),
                         ("object_vel_mps",),
                         {"final_rel_pos_m": "rel_pos_m", "final_rel_vel_mps": "rel_vel_mps"})
_PLANE_ROLES = TraceRoles(("est_x_m", "est_y_m"), ("rel_x_m", "rel_y_m"),
                          ("est_vx_mps", "est_vy_mps"), ("rel_vx_mps", "rel_vy_mps"),
                          ("object_vx_mps", "object_vy_mps"),
                          {"final_rel_x_m": "rel_x_m", "final_rel_y_m": "rel_y_m",
                           "final_altitude_m": "altitude_m"})
_LINE_START = ("object_pos_m", "object_vel_mps", "uav_pos_m", "uav_vel_mps")
_PLANE_START = ("object_x_m", "object_y_m", "object_vx_mps", "object_vy_mps", "uav_x_m",
                "uav_y_m", "uav_vx_mps", "uav_vy_mps")


# --------------------------------------------------------------------------- the objects
#: Columns of the objects geometry's per-slot sums: :data:`N_ACC` per object (object k's at
#: k N_ACC), then the objective's aggregate of the weighted PCRBs (Σ_k w_k or max_k w_k of
#: ``pcrb_weighted_pred``, then of ``pcrb_weighted_actual``).
A_OBJECTS_AGG = ol.MAX_OBJECTS * N_ACC
N_ACC_OBJECTS = A_OBJECTS_AGG + 2


@jitable
def objects_accumulate(acc, out, gamma, vmax):
    """Add an objects output row to the per-slot sums: each object's as the plane's
    (:func:`plane_accumulate`) in its own :data:`N_ACC` columns, and the aggregate."""
    m = int(out[0])
    agg_p = 0.0
    agg_a = 0.0
    for i in range(m):
        r = ol.R_HEAD + i * ol.NO_ROW
        o = out[r:r + ol.NO_ROW]
        plane_accumulate(acc[i * N_ACC:(i + 1) * N_ACC], o, gamma, vmax)
        w = o[ol.R_WEIGHT]
        vp = w * o[pl.PF_PCRB_W_PRED]
        va = w * o[pl.PF_PCRB_W_ACT]
        if out[1] == 0.0:
            agg_p += vp
            agg_a += va
        else:
            if not vp <= agg_p:
                agg_p = vp
            if not va <= agg_a:
                agg_a = va
    acc[A_OBJECTS_AGG] += agg_p
    acc[A_OBJECTS_AGG + 1] += agg_a


#: The geometries by name.
GEOMETRIES: dict[str, Geometry] = {
    "line": Geometry(
        "line", 2, LINE_TRACE, cl.N_STATE, cl.N_FIELDS, line_init, line_slot, line_accumulate,
        lambda p: p.line_constants(), LINE_TRACKER, LINE_STATIONARY, _LINE_START, _LINE_START,
        (("position_m",), ("velocity_mps",)), (1,), _LINE_ROLES, LINE_BATCH,
        sig.signal_slot_line),
    "plane": Geometry(
        "plane", 4, PLANE_TRACE, pl.NP_STATE, pl.NP_FIELDS, pl.init_plane_trial, plane_slot,
        plane_accumulate, lambda p: p.constants(), PLANE_TRACKER, PLANE_STATIONARY,
        _PLANE_START, (*_PLANE_START, "object_turn_rate_dps"),
        (("x_m", "y_m"), ("vx_mps", "vy_mps")), (2, 3), _PLANE_ROLES, PLANE_BATCH,
        sig.plane_signal_slot),
    "objects": Geometry(
        "objects", 4, ol.OBJECTS_TRACE, ol.NO_STATE, ol.NO_FIELDS, ol.objects_init,
        ol.objects_slot, objects_accumulate, lambda p: p.constants(), tracker=OBJECTS_TRACKER,
        stationary=None, start_keys=(), scenario_keys=ol.SCENARIO_KEYS,
        path_columns=(("x_m", "y_m"), ("vx_mps", "vy_mps")), velocity_index=(),
        roles=_PLANE_ROLES, acc_width=N_ACC_OBJECTS, setup=ol.objects_init_array,
        output_trace=ol.LONG_TRACE, to_output=ol.long_trace,
        summary_extra=ol.summary_metrics, units=UnitSums(
            "object", lambda scenario: len(scenario.objects),
            (("objective_pred", A_OBJECTS_AGG), ("objective_actual", A_OBJECTS_AGG + 1)),
            lambda scenario: {"objective": scenario.objective,
                              "served_object": scenario.served_object})),
}
assert all(g.n_fields == len(g.trace) for g in GEOMETRIES.values())
# each geometry has its policies' module and its policy-kernel adapter in the design layer
assert tuple(GEOMETRIES) == POLICY_GEOMETRIES == tuple(KERNEL_ADAPTERS)
assert all(set(g.roles.final.values()) <= set((g.output_trace or g.trace).names)
           for g in GEOMETRIES.values())


def get_geometry(name: str) -> Geometry:
    """The :class:`Geometry` called ``name`` (ParameterError listing the allowed names)."""
    try:
        return GEOMETRIES[name]
    except (KeyError, TypeError):
        raise ParameterError(f"geometry={name!r} is not allowed; allowed: "
                             f"{', '.join(GEOMETRIES)}") from None


__all__ = ["ACC_FIELDS", "A_OBJECTS_AGG", "GEOMETRIES", "N_ACC", "N_ACC_OBJECTS", "Geometry",
           "TraceRoles", "UnitSums", "get_geometry", "line_accumulate", "line_init", "line_slot",
           "objects_accumulate", "plane_accumulate", "plane_slot"]
