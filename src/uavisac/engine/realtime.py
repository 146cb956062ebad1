"""Real-time tracking: one UAV, one compiled call per slot (design + EKF update).

For users who drive a real or simulated UAV slot by slot. One tracker, :class:`Tracker`,
serves every geometry through its descriptor's tracker kernels
(``simulation.geometry.Geometry.tracker``, :mod:`uavisac.simulation.tracking`: the state
layout derived from named fields, a plan and an update kernel);
:class:`RealTimeTracker` (line) and :class:`PlaneRealTimeTracker` (plane) give it their
geometry's arguments and result types. The tracker holds the filter's posterior of the
relative state and the UAV's position and velocity; per slot (the line's names)

1. :meth:`RealTimeTracker.plan` runs steps 1–3 of the closed loop
   (:func:`uavisac.simulation.closed_loop.plan_slot`: prediction, design by the policy,
   fly) and returns the waypoint (the UAV position and velocity for the slot);
2. the UAV flies there and measures y = (elevation rad, delay s, Doppler Hz);
3. :meth:`RealTimeTracker.update` runs the EKF update of the closed loop
   (:func:`uavisac.estimation.ekf.iekf_update` with ``closed_loop.UPDATE_ITERATIONS``)
   at the prediction of step 1.

:meth:`RealTimeTracker.step` does 3 of the current slot and 1 of the next in one compiled
call (the hot path). The equations are those of the closed loop: driven with the
measurements of a ``simulate`` trace, the tracker reproduces that trace's waypoints and
estimates.
"""

from __future__ import annotations

import dataclasses
import functools

import numba
import numpy as np

from uavisac.engine import _cache
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.geometry import GEOMETRIES, get_geometry
from uavisac.simulation.tracking import (  # noqa: F401 (the layouts, re-exported)
    PR_EST,
    PR_PLANNED,
    PR_SLOT,
    R_M11,
    R_M12,
    R_M22,
    R_PLANNED,
    R_SLOT,
    R_UAV_POS,
    R_UAV_VEL,
    R_VHAT,
    R_XHAT,
    state_layout,
)

_cache.install()


def _compiled(fn, name, spec):
    """``fn`` compiled as ``name`` (cached on disk; a policy's source is part of the stamp)."""
    fn.__name__ = fn.__qualname__ = name
    fn.__uavisac_stamp__ = spec.source_sha256.encode()
    return numba.njit(cache=True, error_model="numpy")(fn)


@functools.cache
def tracker_functions(geometry: str, spec):
    """The ``(plan, update, step)`` of the ``geometry`` tracker for the policy ``spec``:
    plan the next slot ``plan(st, wp, alpha, x_star, options, k, work)``; update with this
    slot's measurement ``update(st, y, k)``; update then plan the next in one call (the hot
    path) ``step(st, wp, y, True, alpha, x_star, options, k, work)``. ``update`` and
    ``step`` are compiled (the geometry's ``TrackerKernels`` inlined); ``plan`` is ``step``
    with its update switched off, so that the design, the largest part of the machine code,
    is compiled once per tracker, not twice."""
    from uavisac.design.step import policy_kernel

    tk = get_geometry(geometry).tracker
    plan_k = tk.plan
    update_k = tk.update
    kernel = policy_kernel(spec)

    def rt_update(st, y, k):
        update_k(st, y, k)

    def rt_step(st, wp, y, update, alpha, x_star, options, k, work):
        if update:
            update_k(st, y, k)
        plan_k(st, wp, kernel, alpha, x_star, options, k, work)

    tag = f"{geometry}_{spec.ident}"
    step = _compiled(rt_step, f"rt_step_{tag}", spec)
    no_measurement = np.empty(len(tk.measurement))

    def plan(st, wp, alpha, x_star, options, k, work):
        step(st, wp, no_measurement, False, alpha, x_star, options, k, work)

    return plan, _compiled(rt_update, f"rt_update_{tag}", spec), step


class Tracker:
    """Slot-by-slot design and tracking for one UAV in any geometry (one compiled call per
    slot): the tracker over the geometry descriptor's ``tracker`` kernels
    (``simulation.tracking``). :class:`RealTimeTracker` (line) and
    :class:`PlaneRealTimeTracker` (plane) give it their geometry's arguments and results.

    Parameters
    ----------
    params : SystemParams
    policy : str or PolicySpec
        A registered policy of the geometry (``uavisac policies``), ``PATH.py:NAME`` or
        ``MODULE:NAME``; it runs compiled (numba).
    alpha : float or None
        Weight α (default ``params.alpha``).
    x0, P0 : array_like
        Prior mean and MSE matrix of the relative state (the geometry's state dimension).
    uav : dict
        The UAV's start (the geometry's ``TrackerKernels.start``).
    geometry : str
        A registered geometry (``simulation.geometry.GEOMETRIES``).
    """

    def __init__(self, params: SystemParams, policy, alpha: float | None, x0, P0, uav: dict,
                 geometry: str):
        from uavisac.design.step import work_factory
        from uavisac.simulation.setup import fixed_angle_target, resolve_alpha

        geom = get_geometry(geometry)
        tk = geom.tracker
        if tk is None:
            allowed = [g for g, d in GEOMETRIES.items() if d.tracker is not None]
            raise ParameterError(f"the {geometry} geometry has no real-time tracker; allowed: "
                                 f"{', '.join(allowed)}")
        spec = _resolve(policy, geometry)
        self.params = params
        self.geometry = geometry
        self.policy = spec.ref
        self._spec = spec
        self._tk = tk
        self.alpha = resolve_alpha(params, alpha)
        self._x_star = fixed_angle_target(params, self.alpha)
        self._options = spec.options_for(params)
        st = np.full(tk.n_state + spec.state_length, np.nan)
        tk.start(st, params, x0, P0, uav)
        self._k = geom.constants(params)
        self._work = work_factory(spec)()
        self._plan_fn, self._update_fn, self._step_fn = _compile_tracker(geometry, spec)
        self._st = st
        self._wp = np.full(len(tk.waypoint), np.nan)
        self._y = np.empty(len(tk.measurement))
        self._i_planned = tk.offsets["planned"]
        self._i_slot = tk.offsets["slot"]

    @property
    def slot(self) -> int:
        """Index of the last planned slot (0 before the first plan)."""
        return int(self._st[self._i_slot])

    @property
    def planned(self) -> bool:
        """Whether a slot is planned and waits for its measurement."""
        return bool(self._st[self._i_planned])

    @property
    def state(self) -> dict[str, np.ndarray]:
        """The tracker state by field (copies; ``simulation.tracking`` layouts)."""
        return {name: self._st[o:o + n].copy() for (name, n), o in
                zip(self._tk.fields, self._tk.offsets.values(), strict=True)}

    def waypoint_row(self) -> dict[str, float]:
        """The last waypoint by column (``TrackerKernels.waypoint``)."""
        return dict(zip(self._tk.waypoint, (float(v) for v in self._wp), strict=True))

    def _measurement(self, y) -> np.ndarray:
        m = self._y
        try:  # the hot path: a sequence of numbers of the right length
            if len(y) == m.size:
                m[:] = y
                return m
        except (TypeError, ValueError):
            pass
        raise ParameterError(
            f"measurement={y!r} must be {m.size} numbers ({', '.join(self._tk.measurement)})")

    @property
    def estimate(self):
        """The current posterior: the tracker state by field (the subclasses: their
        geometry's result type)."""
        return self.state

    def _waypoint(self):
        return self.waypoint_row()

    def plan(self):
        """Plan the next slot (closed-loop steps 1–3): the waypoint (the subclasses: their
        geometry's waypoint type)."""
        self.plan_raw()
        return self._waypoint()

    def update(self, measurement):
        """The filter's update of the planned slot with the measurement (the geometry's
        ``TrackerKernels.measurement``; NaN components: missing, all NaN: prediction only);
        returns :attr:`estimate`."""
        self.update_raw(measurement)
        return self.estimate

    def step(self, measurement):
        """Update the planned slot with its measurement and plan the next (one compiled
        call); returns (estimate, next waypoint)."""
        self._step(measurement)
        return self.estimate, self._waypoint()

    def plan_raw(self) -> np.ndarray:
        """Plan the next slot (closed-loop steps 1–3); the waypoint row (a view)."""
        if self.planned:
            raise RuntimeError("slot already planned: call update() with its measurement")
        self._plan_fn(self._st, self._wp, self.alpha, self._x_star, self._options, self._k,
                      self._work)
        return self._wp

    def update_raw(self, measurement) -> None:
        """The filter's update of the planned slot with the measurement vector (NaN
        components: missing; all NaN: prediction only)."""
        if not self.planned:
            raise RuntimeError("no slot planned: call plan() first")
        self._update_fn(self._st, self._measurement(measurement), self._k)

    def step_raw(self, *measurement: float) -> np.ndarray:
        """Update the planned slot with its measurement (components as arguments) and plan
        the next in one compiled call; returns the waypoint row (a view). For the tightest
        loops; the estimate is in :attr:`estimate`."""
        return self._step(measurement)

    def _step(self, measurement) -> np.ndarray:
        if not self._st[self._i_planned]:
            raise RuntimeError("no slot planned: call plan() first")
        self._step_fn(self._st, self._wp, self._measurement(measurement), True, self.alpha,
                      self._x_star, self._options, self._k, self._work)
        return self._wp


def _resolve(policy, geometry):
    from uavisac.design.registry import PolicySpec, get_policy

    if isinstance(policy, PolicySpec) and policy.geometry == geometry:
        return policy
    return get_policy(policy.ref if isinstance(policy, PolicySpec) else policy, geometry)


def _compile_tracker(geometry, spec):
    """The tracker's compiled functions of ``spec``; a policy numba cannot compile is
    refused on first use (ParameterError, one line naming numba's first error)."""
    fns = tracker_functions(geometry, spec)
    if spec.builtin:
        return fns

    def guarded(fn):
        def call(*args):
            try:
                return fn(*args)
            except (numba.core.errors.NumbaError,
                    numba.core.errors.UnsupportedBytecodeError) as exc:
                first = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), "")
                raise ParameterError(f"policy {spec.ref!r} cannot be compiled by numba "
                                     f"({type(exc).__name__}: {first[:200]})") from None
        return call

    return tuple(guarded(f) for f in fns)


@dataclasses.dataclass(frozen=True)
class Waypoint:
    """The UAV motion planned for a slot.

    Attributes
    ----------
    slot : int
    uav_pos_m, uav_vel_mps : float
        Where the UAV must be at the end of the slot and its velocity during it.
    design_pos_m : float
        Designed relative position x̆_n.
    design_iters : int
    qos_ok : bool
        False when the QoS region was out of reach.
    pcrb_pos_pred, pcrb_vel_pred : float
        Predicted PCRBs at the design.
    """

    slot: int
    uav_pos_m: float
    uav_vel_mps: float
    design_pos_m: float
    design_iters: int
    qos_ok: bool
    pcrb_pos_pred: float
    pcrb_vel_pred: float


@dataclasses.dataclass(frozen=True)
class Estimate:
    """EKF posterior of the relative state after a slot's update."""

    slot: int
    rel_pos_m: float
    rel_vel_mps: float
    cov: np.ndarray


class RealTimeTracker(Tracker):
    """Slot-by-slot design and tracking for one UAV on the line (one compiled call per slot).

    Parameters
    ----------
    params : SystemParams
    policy : str or PolicySpec
        A registered line policy (``uavisac policies``), ``PATH.py:NAME`` or
        ``MODULE:NAME``; it runs compiled (numba), one compiled call per slot.
    alpha : float or None
        Weight α (default ``params.alpha``).
    x0 : array_like, shape (2,)
        Prior mean of the relative state [position m, velocity m/s] (object − UAV).
    P0 : array_like, shape (2, 2)
        Prior MSE matrix (symmetric positive definite).
    uav_pos, uav_vel : float
        The UAV's current position (m) and velocity (m/s).

    Examples
    --------
    >>> trk = RealTimeTracker(SystemParams(), "proposed", 0.5, [20.0, 0.0], np.eye(2), -20.0, 10.0)
    >>> wp = trk.plan()                      # fly to wp.uav_pos_m, then measure y
    >>> est = trk.update(y)                  # doctest: +SKIP
    >>> est, wp = trk.step(y)                # update + plan of the next slot, one call
    """

    def __init__(self, params: SystemParams, policy, alpha: float | None, x0, P0,
                 uav_pos: float, uav_vel: float):
        super().__init__(params, policy, alpha, x0, P0,
                         {"pos_m": uav_pos, "vel_mps": uav_vel}, "line")

    @property
    def estimate(self) -> Estimate:
        """The current posterior (after the last update; the prior before the first)."""
        s = self._st
        cov = np.array([[s[R_M11], s[R_M12]], [s[R_M12], s[R_M22]]])
        return Estimate(self.slot - int(s[R_PLANNED]), float(s[R_XHAT]), float(s[R_VHAT]), cov)

    @property
    def uav(self) -> tuple[float, float]:
        """The UAV's (position m, velocity m/s) as last planned."""
        return float(self._st[R_UAV_POS]), float(self._st[R_UAV_VEL])

    def _waypoint(self) -> Waypoint:
        w = self._wp
        return Waypoint(self.slot, float(w[0]), float(w[1]), float(w[2]), int(w[3]),
                        bool(w[4]), float(w[5]), float(w[6]))



@dataclasses.dataclass(frozen=True)
class PlaneWaypoint:
    """The UAV motion planned for a plane slot (where to be at its end and how to fly).

    Attributes
    ----------
    slot : int
    uav_x_m, uav_y_m, altitude_m : float
        The UAV's position at the end of the slot, m.
    uav_vx_mps, uav_vy_mps, uav_vz_mps : float
        Its velocity during the slot, m/s.
    design_x_m, design_y_m : float
        Designed relative position r̆_n, m.
    design_iters : int
    qos_ok : bool
    pcrb_pos_pred, pcrb_vel_pred : float
        Predicted PCRBs (traces of the position and velocity blocks) at the design.
    """

    slot: int
    uav_x_m: float
    uav_y_m: float
    altitude_m: float
    uav_vx_mps: float
    uav_vy_mps: float
    uav_vz_mps: float
    design_x_m: float
    design_y_m: float
    design_iters: int
    qos_ok: bool
    pcrb_pos_pred: float
    pcrb_vel_pred: float


class PlaneRealTimeTracker(Tracker):
    """Slot-by-slot design and tracking in the plane geometry (one compiled call per slot).

    The equations are the plane closed loop's
    (:func:`uavisac.simulation.plane_loop.plane_plan_slot` and
    :func:`uavisac.estimation.ekf_plane.plane_iekf_update_info`): driven with the
    measurements of a plane ``simulate`` trace it reproduces that trace's waypoints and
    estimates.

    Parameters
    ----------
    params : SystemParams
    policy : str or PolicySpec
        A registered plane policy, ``PATH.py:NAME`` or ``MODULE:NAME``.
    alpha : float or None
    s0 : array_like, shape (4,)
        Prior mean of the relative state [x, y, v_x, v_y] (object − UAV), m and m/s.
    P0 : array_like, shape (4, 4)
        Prior MSE matrix (symmetric positive definite).
    uav_xy : (float, float)
        The UAV's current horizontal position, m.
    uav_vxy : (float, float)
        Its current horizontal velocity, m/s.
    altitude_m : float, optional
        Its current altitude (default ``params.altitude_m``).
    """

    def __init__(self, params: SystemParams, policy, alpha: float | None, s0, P0, uav_xy,
                 uav_vxy, altitude_m: float | None = None):
        super().__init__(params, policy, alpha, s0, P0,
                         {"x_m": uav_xy[0], "y_m": uav_xy[1], "vx_mps": uav_vxy[0],
                          "vy_mps": uav_vxy[1], "altitude_m": altitude_m}, "plane")

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The current posterior (mean [x, y, v_x, v_y], 4 × 4 MSE matrix)."""
        from uavisac.sym4 import Sym4, sym4_to_array

        s = self._st
        return s[PR_EST:PR_EST + 4].copy(), sym4_to_array(Sym4(*s[PR_EST + 4:PR_EST + 14]))

    def _waypoint(self) -> PlaneWaypoint:
        w = self._wp
        return PlaneWaypoint(self.slot, float(w[0]), float(w[1]), float(w[4]), float(w[2]),
                             float(w[3]), float(w[5]), float(w[6]), float(w[7]), int(w[8]),
                             bool(w[9]), float(w[10]), float(w[11]))



@dataclasses.dataclass(frozen=True)
class ObjectsWaypoint:
    """The UAV motion and the power split planned for an objects slot.

    Attributes
    ----------
    slot : int
    uav_x_m, uav_y_m, altitude_m : float
        The UAV's position at the end of the slot, m.
    uav_vx_mps, uav_vy_mps, uav_vz_mps : float
        Its velocity during the slot, m/s.
    design_x_m, design_y_m : float
        The served object's designed relative position r̆_s, m.
    design_iters : int
    qos_ok : bool
    power_shares : tuple of float
        Each object's power share β_k (sum 1; 0: the object is not measured this slot).
    pcrb_pos_pred, pcrb_vel_pred : tuple of float
        Each object's predicted PCRBs (traces of the position and velocity blocks) at its
        prediction with its beam's constants.
    """

    slot: int
    uav_x_m: float
    uav_y_m: float
    altitude_m: float
    uav_vx_mps: float
    uav_vy_mps: float
    uav_vz_mps: float
    design_x_m: float
    design_y_m: float
    design_iters: int
    qos_ok: bool
    power_shares: tuple[float, ...]
    pcrb_pos_pred: tuple[float, ...]
    pcrb_vel_pred: tuple[float, ...]


class ObjectsRealTimeTracker(Tracker):
    """Slot-by-slot design, power split and tracking of M objects by one UAV (issue 18; one
    compiled call per slot).

    The equations are the objects closed loop's (the steps of
    :func:`uavisac.simulation.objects_loop.objects_slot`, through
    ``simulation.tracking.OBJECTS_TRACKER``): driven with the measurements of an objects
    ``simulate`` trace it reproduces that trace's waypoints, shares and estimates.

    Parameters
    ----------
    params : SystemParams
    policy : str or PolicySpec
        A registered objects policy (``uavisac policies``), ``PATH.py:NAME`` or
        ``MODULE:NAME``.
    alpha : float or None
    priors : sequence of (s0, P0)
        Per object (1 <= M <= 16) the prior mean of its relative state [x, y, v_x, v_y]
        (object − UAV, m and m/s) and its 4 × 4 MSE matrix (symmetric positive definite).
    uav_xy : (float, float)
        The UAV's current horizontal position, m.
    uav_vxy : (float, float)
        Its current horizontal velocity, m/s.
    altitude_m : float, optional
        Its current altitude (default ``params.altitude_m``).
    served_object : int
        The object the served device rides on (0..M − 1).
    weights : sequence of float, optional
        The objective's weights w_k >= 0, not all 0 (default all 1).
    objective : {"sum", "max"}
    """

    def __init__(self, params: SystemParams, policy, alpha: float | None, priors, uav_xy,
                 uav_vxy, altitude_m: float | None = None, served_object: int = 0,
                 weights=None, objective: str = "sum"):
        try:
            pairs = [tuple(p) for p in priors]
        except TypeError:
            pairs = None
        if not pairs or any(len(p) != 2 for p in pairs):
            raise ParameterError(f"priors={priors!r} is not allowed; allowed: 1..16 "
                                 "(s0, P0) pairs")
        super().__init__(params, policy, alpha, [p[0] for p in pairs], [p[1] for p in pairs],
                         {"x_m": uav_xy[0], "y_m": uav_xy[1], "vx_mps": uav_vxy[0],
                          "vy_mps": uav_vxy[1], "altitude_m": altitude_m,
                          "served_object": served_object, "weights": weights,
                          "objective": objective}, "objects")
        self.n_objects = len(pairs)
        self._y[:] = np.nan

    @property
    def estimate(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each object's current posterior (mean [x, y, v_x, v_y], 4 × 4 MSE matrix)."""
        from uavisac.simulation.tracking import OT_EST
        from uavisac.sym4 import Sym4, sym4_to_array

        s = self._st
        return [(s[OT_EST + 14 * i:OT_EST + 14 * i + 4].copy(),
                 sym4_to_array(Sym4(*s[OT_EST + 14 * i + 4:OT_EST + 14 * i + 14])))
                for i in range(self.n_objects)]

    def _waypoint(self) -> ObjectsWaypoint:
        from uavisac.simulation.tracking import OW_PCRB_POS, OW_PCRB_VEL, OW_SHARES

        w = self._wp
        m = self.n_objects

        def objs(i0):
            return tuple(float(v) for v in w[i0:i0 + m])

        return ObjectsWaypoint(self.slot, float(w[0]), float(w[1]), float(w[4]), float(w[2]),
                               float(w[3]), float(w[5]), float(w[6]), float(w[7]), int(w[8]),
                               bool(w[9]), objs(OW_SHARES), objs(OW_PCRB_POS),
                               objs(OW_PCRB_VEL))

    def _measurement(self, y) -> np.ndarray:
        m = 4 * self.n_objects
        try:
            a = np.asarray(y, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            a = None
        if a is None or a.size != m:
            raise ParameterError(f"measurement={y!r} must be {m} numbers (per object "
                                 "elevation rad, azimuth rad, delay s, Doppler Hz)")
        self._y[:m] = a
        return self._y



__all__ = ["Estimate", "ObjectsRealTimeTracker", "ObjectsWaypoint", "PlaneRealTimeTracker",
           "PlaneWaypoint", "RealTimeTracker", "Tracker", "Waypoint", "tracker_functions"]
