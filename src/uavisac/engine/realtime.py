"""Real-time tracking: one UAV, one compiled call per slot (design + EKF update).

For users who drive a real or simulated UAV slot by slot. The tracker holds the EKF
posterior (x̂, v̂, M) of the relative state and the UAV's position and velocity; per slot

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
import math

import numba
import numpy as np

from uavisac.bounds.pcrb import predicted_pcrb
from uavisac.bounds.plane import plane_predicted_pcrb
from uavisac.engine import _cache
from uavisac.estimation.ekf import iekf_update
from uavisac.estimation.ekf_plane import PlaneEstimate, plane_iekf_update_info
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.closed_loop import UPDATE_ITERATIONS, plan_slot
from uavisac.simulation.plane_loop import PLANE_UPDATE_ITERATIONS, plane_plan_slot
from uavisac.sym4 import Sym4

_cache.install()

# state vector of the tracker
def state_layout(*fields: tuple[str, int]) -> tuple[dict[str, int], int]:
    """Offsets of consecutive fields ``(name, length)`` in a float state vector, and its
    length: the trackers' layouts are derived from their fields, not numbered by hand."""
    offsets, n = {}, 0
    for name, length in fields:
        offsets[name] = n
        n += length
    return offsets, n


_R, N_RSTATE = state_layout(
    ("xhat", 1), ("vhat", 1), ("m11", 1), ("m12", 1), ("m22", 1),  # posterior
    ("uav_pos", 1), ("uav_vel", 1),                                # the UAV
    ("xp", 1), ("vp", 1), ("p11", 1), ("p12", 1), ("p22", 1),     # the slot's prediction
    ("planned", 1), ("slot", 1))
(R_XHAT, R_VHAT, R_M11, R_M12, R_M22, R_UAV_POS, R_UAV_VEL, R_XP, R_VP, R_P11, R_P12, R_P22,
 R_PLANNED, R_SLOT) = _R.values()
#: The policy's own state (its ``state_length`` floats) follows the tracker's.
R_POLICY = N_RSTATE
# waypoint output
(W_UAV_POS, W_UAV_VEL, W_DESIGN, W_ITERS, W_QOS_OK, W_PCRB_POS, W_PCRB_VEL) = range(7)
N_WAYPOINT = 7


@numba.njit(cache=True, error_model="numpy", inline="always")
def _plan(st, wp, policy, alpha, x_star, options, k, work):
    pl = plan_slot(int(st[R_SLOT]) + 1, st[R_XHAT], st[R_VHAT], st[R_M11], st[R_M12],
                   st[R_M22], st[R_UAV_POS], st[R_UAV_VEL], policy, alpha, x_star, options, k,
                   st[R_POLICY:], work)
    st[R_UAV_POS] = pl.uav_pos
    st[R_UAV_VEL] = pl.uav_vel
    st[R_XP] = pl.xp
    st[R_VP] = pl.vp
    st[R_P11] = pl.p11
    st[R_P12] = pl.p12
    st[R_P22] = pl.p22
    st[R_PLANNED] = 1.0
    st[R_SLOT] += 1.0
    pp, pv = predicted_pcrb(pl.xp, pl.vp, pl.r11, pl.r12, pl.r22, k)
    wp[W_UAV_POS] = pl.uav_pos
    wp[W_UAV_VEL] = pl.uav_vel
    wp[W_DESIGN] = pl.x_design
    wp[W_ITERS] = pl.iterations
    wp[W_QOS_OK] = 1.0 if pl.qos_ok else 0.0
    wp[W_PCRB_POS] = pp
    wp[W_PCRB_VEL] = pv


@numba.njit(cache=True, error_model="numpy", inline="always")
def _update(st, y1, y2, y3, k):
    x, v, m11, m12, m22 = iekf_update(st[R_XP], st[R_VP], st[R_P11], st[R_P12], st[R_P22],
                                      y1, y2, y3, UPDATE_ITERATIONS, k)
    st[R_XHAT] = x
    st[R_VHAT] = v
    st[R_M11] = m11
    st[R_M12] = m12
    st[R_M22] = m22
    st[R_PLANNED] = 0.0


@numba.njit(cache=True, error_model="numpy")
def rt_update(st, y1, y2, y3, k):
    """Compiled: EKF update of the planned slot with the measurement (y1, y2, y3)."""
    _update(st, y1, y2, y3, k)


def _compiled(fn, spec):
    """``fn`` compiled (cached on disk; a policy's source is part of the stamp)."""
    fn.__name__ = fn.__qualname__ = f"{fn.__name__}_{spec.geometry}_{spec.ident}"
    fn.__uavisac_stamp__ = spec.source_sha256.encode()
    return numba.njit(cache=True, error_model="numpy")(fn)


@functools.cache
def line_tracker_functions(spec):
    """The compiled ``(plan, step)`` of the line tracker for the policy ``spec``: plan the
    next slot, and update with this slot's measurement then plan the next (the hot path)."""
    from uavisac.design.step import policy_kernel

    kernel = policy_kernel(spec)

    def rt_plan(st, wp, alpha, x_star, options, k, work):
        _plan(st, wp, kernel, alpha, x_star, options, k, work)

    def rt_step(st, wp, y1, y2, y3, alpha, x_star, options, k, work):
        _update(st, y1, y2, y3, k)
        _plan(st, wp, kernel, alpha, x_star, options, k, work)

    return _compiled(rt_plan, spec), _compiled(rt_step, spec)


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


class RealTimeTracker:
    """Slot-by-slot design and tracking for one UAV (one compiled call per slot).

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

    def __init__(self, params: SystemParams, policy: str, alpha: float | None, x0, P0,
                 uav_pos: float, uav_vel: float):
        from uavisac.simulation.setup import fixed_angle_target, resolve_alpha

        spec = _resolve(policy, "line")
        self.params = params
        self.policy = spec.ref
        self._spec = spec
        self.alpha = resolve_alpha(params, alpha)
        self._x_star = fixed_angle_target(params, self.alpha)
        self._options = spec.options_for(params)
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        P0 = np.asarray(P0, dtype=float)
        if x0.shape != (2,) or not np.all(np.isfinite(x0)):
            raise ParameterError(f"x0={x0.tolist()!r} must be 2 finite numbers")
        if (P0.shape != (2, 2) or not np.all(np.isfinite(P0)) or not np.allclose(P0, P0.T)
                or np.any(np.linalg.eigvalsh(P0) <= 0)):
            raise ParameterError(f"P0={P0.tolist()!r} is not symmetric positive definite")
        for name, v in (("uav_pos", uav_pos), ("uav_vel", uav_vel)):
            if not math.isfinite(v):
                raise ParameterError(f"{name}={v!r} is not finite")
        from uavisac.design.step import work_factory

        self._k = params.line_constants()
        self._work = work_factory(spec)()
        self._plan_fn, self._step_fn = _compile_tracker(line_tracker_functions, spec)
        self._st = np.zeros(N_RSTATE + spec.state_length)
        self._st[[R_XHAT, R_VHAT]] = x0
        self._st[R_POLICY:] = np.nan
        self._st[[R_M11, R_M12, R_M22]] = P0[0, 0], P0[0, 1], P0[1, 1]
        self._st[R_UAV_POS] = uav_pos
        self._st[R_UAV_VEL] = uav_vel
        self._wp = np.full(N_WAYPOINT, np.nan)

    # ------------------------------------------------------------------------- state
    @property
    def slot(self) -> int:
        """Index of the last planned slot (0 before the first plan)."""
        return int(self._st[R_SLOT])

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
        return Waypoint(self.slot, float(w[W_UAV_POS]), float(w[W_UAV_VEL]),
                        float(w[W_DESIGN]), int(w[W_ITERS]), bool(w[W_QOS_OK]),
                        float(w[W_PCRB_POS]), float(w[W_PCRB_VEL]))

    @staticmethod
    def _measurement(y) -> tuple[float, float, float]:
        y1, y2, y3 = (float(v) for v in y)
        return y1, y2, y3

    # ------------------------------------------------------------------------- slots
    def plan(self) -> Waypoint:
        """Plan the next slot: design and the UAV's waypoint (closed-loop steps 1–3)."""
        if self._st[R_PLANNED]:
            raise RuntimeError("slot already planned: call update() with its measurement")
        self._plan_fn(self._st, self._wp, self.alpha, self._x_star, self._options, self._k,
                      self._work)
        return self._waypoint()

    def update(self, measurement) -> Estimate:
        """EKF update of the planned slot with y = (elevation rad, delay s, Doppler Hz).

        NaN components are missing measurements (all NaN: prediction only).
        """
        if not self._st[R_PLANNED]:
            raise RuntimeError("no slot planned: call plan() first")
        y1, y2, y3 = self._measurement(measurement)
        rt_update(self._st, y1, y2, y3, self._k)
        return self.estimate

    def step(self, measurement) -> tuple[Estimate, Waypoint]:
        """Update the planned slot with its measurement and plan the next (one compiled call).

        Returns the new estimate and the next waypoint.
        """
        if not self._st[R_PLANNED]:
            raise RuntimeError("no slot planned: call plan() first")
        y1, y2, y3 = self._measurement(measurement)
        s = self._st
        self._step_fn(s, self._wp, y1, y2, y3, self.alpha, self._x_star, self._options,
                      self._k, self._work)
        return self.estimate, self._waypoint()

    def step_raw(self, y1: float, y2: float, y3: float) -> np.ndarray:
        """:meth:`step` without result objects: returns the waypoint array (a view).

        ``[uav_pos, uav_vel, design, iters, qos_ok, pcrb_pos_pred, pcrb_vel_pred]``; the
        estimate is in :attr:`estimate`. For the tightest loops.
        """
        self._step_fn(self._st, self._wp, y1, y2, y3, self.alpha, self._x_star, self._options,
                      self._k, self._work)
        return self._wp


def _resolve(policy, geometry):
    from uavisac.design.registry import PolicySpec, get_policy

    if isinstance(policy, PolicySpec) and policy.geometry == geometry:
        return policy
    return get_policy(policy.ref if isinstance(policy, PolicySpec) else policy, geometry)


def _compile_tracker(functions, spec):
    """The tracker's compiled functions of ``spec``; a policy numba cannot compile is
    refused on first use (ParameterError, one line naming numba's first error)."""
    fns = functions(spec)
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


__all__ = ["Estimate", "RealTimeTracker", "Waypoint", "line_tracker_functions"]


# ------------------------------------------------------------------------ plane geometry
# state vector of the plane tracker: posterior (4 + 10), UAV (x, y, vx, vy, h), prediction
# (4 + 10), M_p^-1 (10), previous design (2), planned flag, slot, the slot's vz, the
# policy's own state (its ``state_length`` floats)
_PR, N_PRSTATE = state_layout(
    ("est", 14), ("uav_x", 1), ("uav_y", 1), ("uav_vx", 1), ("uav_vy", 1), ("uav_h", 1),
    ("pred", 14), ("info", 10), ("prev_x", 1), ("prev_y", 1), ("planned", 1), ("slot", 1),
    ("uav_vz", 1))
(PR_EST, PR_UAV_X, PR_UAV_Y, PR_UAV_VX, PR_UAV_VY, PR_UAV_H, PR_PRED, PR_INFO, PR_PREV_X,
 PR_PREV_Y, PR_PLANNED, PR_SLOT, PR_UAV_VZ) = _PR.values()
PR_POLICY = N_PRSTATE
# waypoint of the plane tracker
(PW_UAV_X, PW_UAV_Y, PW_UAV_VX, PW_UAV_VY, PW_UAV_H, PW_UAV_VZ, PW_DES_X, PW_DES_Y, PW_ITERS,
 PW_QOS_OK, PW_PCRB_POS, PW_PCRB_VEL) = range(12)
N_PWAYPOINT = 12


@numba.njit(cache=True, error_model="numpy", inline="always")
def _load_est(st, i0):
    return PlaneEstimate(st[i0], st[i0 + 1], st[i0 + 2], st[i0 + 3],
                         Sym4(st[i0 + 4], st[i0 + 5], st[i0 + 6], st[i0 + 7], st[i0 + 8],
                              st[i0 + 9], st[i0 + 10], st[i0 + 11], st[i0 + 12],
                              st[i0 + 13]))


@numba.njit(cache=True, error_model="numpy", inline="always")
def _store_est(st, i0, e):
    st[i0] = e.x_m
    st[i0 + 1] = e.y_m
    st[i0 + 2] = e.vx_mps
    st[i0 + 3] = e.vy_mps
    c = e.cov
    st[i0 + 4] = c.m00
    st[i0 + 5] = c.m01
    st[i0 + 6] = c.m02
    st[i0 + 7] = c.m03
    st[i0 + 8] = c.m11
    st[i0 + 9] = c.m12
    st[i0 + 10] = c.m13
    st[i0 + 11] = c.m22
    st[i0 + 12] = c.m23
    st[i0 + 13] = c.m33


@numba.njit(cache=True, error_model="numpy", inline="always")
def _plane_plan(st, wp, policy, alpha, x_star, options, k, work):
    dt = k.slot_s
    pl = plane_plan_slot(int(st[PR_SLOT]) + 1, _load_est(st, PR_EST), st[PR_UAV_VX],
                         st[PR_UAV_VY], st[PR_UAV_H], st[PR_PREV_X], st[PR_PREV_Y], policy,
                         alpha, x_star, options, k, st[PR_POLICY:], work)
    st[PR_UAV_X] += pl.uav_vx_mps * dt
    st[PR_UAV_Y] += pl.uav_vy_mps * dt
    st[PR_UAV_VX] = pl.uav_vx_mps
    st[PR_UAV_VY] = pl.uav_vy_mps
    st[PR_UAV_H] = pl.altitude_m
    st[PR_UAV_VZ] = pl.uav_vz_mps
    _store_est(st, PR_PRED, pl.pred)
    i = pl.prior_info
    st[PR_INFO:PR_INFO + 10] = (i.m00, i.m01, i.m02, i.m03, i.m11, i.m12, i.m13, i.m22,
                                i.m23, i.m33)
    st[PR_PREV_X] = pl.design_x_m
    st[PR_PREV_Y] = pl.design_y_m
    st[PR_PLANNED] = 1.0
    st[PR_SLOT] += 1.0
    p = pl.pred
    pp, pv = plane_predicted_pcrb(p.x_m, p.y_m, p.vx_mps, p.vy_mps, pl.altitude_m,
                                  pl.uav_vz_mps, i, k)
    wp[PW_UAV_X] = st[PR_UAV_X]
    wp[PW_UAV_Y] = st[PR_UAV_Y]
    wp[PW_UAV_VX] = pl.uav_vx_mps
    wp[PW_UAV_VY] = pl.uav_vy_mps
    wp[PW_UAV_H] = pl.altitude_m
    wp[PW_UAV_VZ] = pl.uav_vz_mps
    wp[PW_DES_X] = pl.design_x_m
    wp[PW_DES_Y] = pl.design_y_m
    wp[PW_ITERS] = pl.iterations
    wp[PW_QOS_OK] = 1.0 if pl.qos_ok else 0.0
    wp[PW_PCRB_POS] = pp
    wp[PW_PCRB_VEL] = pv


@numba.njit(cache=True, error_model="numpy", inline="always")
def _plane_update(st, y1, y2, y3, y4, k):
    s = st
    info = Sym4(s[PR_INFO], s[PR_INFO + 1], s[PR_INFO + 2], s[PR_INFO + 3], s[PR_INFO + 4],
                s[PR_INFO + 5], s[PR_INFO + 6], s[PR_INFO + 7], s[PR_INFO + 8], s[PR_INFO + 9])
    post = plane_iekf_update_info(_load_est(st, PR_PRED), info, y1, y2, y3, y4, st[PR_UAV_H],
                                  st[PR_UAV_VZ], PLANE_UPDATE_ITERATIONS, k)
    _store_est(st, PR_EST, post)
    st[PR_PLANNED] = 0.0


@numba.njit(cache=True, error_model="numpy")
def rt_plane_update(st, y1, y2, y3, y4, k):
    """Compiled: plane EKF update of the planned slot with (elevation, azimuth, delay,
    Doppler)."""
    _plane_update(st, y1, y2, y3, y4, k)


@functools.cache
def plane_tracker_functions(spec):
    """The compiled ``(plan, step)`` of the plane tracker for the policy ``spec``."""
    from uavisac.design.step import policy_kernel

    kernel = policy_kernel(spec)

    def rt_plane_plan(st, wp, alpha, x_star, options, k, work):
        _plane_plan(st, wp, kernel, alpha, x_star, options, k, work)

    def rt_plane_step(st, wp, y1, y2, y3, y4, alpha, x_star, options, k, work):
        _plane_update(st, y1, y2, y3, y4, k)
        _plane_plan(st, wp, kernel, alpha, x_star, options, k, work)

    return _compiled(rt_plane_plan, spec), _compiled(rt_plane_step, spec)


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


class PlaneRealTimeTracker:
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

    def __init__(self, params: SystemParams, policy: str, alpha: float | None, s0, P0,
                 uav_xy, uav_vxy, altitude_m: float | None = None):
        from uavisac.design.step import work_factory
        from uavisac.simulation.setup import fixed_angle_target, resolve_alpha

        spec = _resolve(policy, "plane")
        self.params = params
        self.policy = spec.ref
        self._spec = spec
        self.alpha = resolve_alpha(params, alpha)
        self._x_star = fixed_angle_target(params, self.alpha)
        self._options = spec.options_for(params)
        self._work = work_factory(spec)()
        s0 = np.asarray(s0, dtype=float).reshape(-1)
        P0 = np.asarray(P0, dtype=float)
        if s0.shape != (4,) or not np.all(np.isfinite(s0)):
            raise ParameterError(f"s0={s0.tolist()!r} must be 4 finite numbers")
        if (P0.shape != (4, 4) or not np.all(np.isfinite(P0)) or not np.allclose(P0, P0.T)
                or np.any(np.linalg.eigvalsh(P0) <= 0)):
            raise ParameterError(f"P0={P0.tolist()!r} is not symmetric positive definite")
        h = params.altitude_m if altitude_m is None else float(altitude_m)
        for name, v in (("uav_xy", uav_xy[0]), ("uav_xy", uav_xy[1]), ("uav_vxy", uav_vxy[0]),
                        ("uav_vxy", uav_vxy[1]), ("altitude_m", h)):
            if not math.isfinite(v):
                raise ParameterError(f"{name}={v!r} is not finite")
        if h <= 0:
            raise ParameterError(f"altitude_m={h!r} out of range; allowed: > 0")
        self._k = params.constants()
        self._plan_fn, self._step_fn = _compile_tracker(plane_tracker_functions, spec)
        st = np.full(N_PRSTATE + spec.state_length, np.nan)
        st[PR_EST:PR_EST + 4] = s0
        st[PR_EST + 4:PR_EST + 14] = [P0[i, j] for i in range(4) for j in range(i, 4)]
        st[[PR_UAV_X, PR_UAV_Y]] = uav_xy
        st[[PR_UAV_VX, PR_UAV_VY]] = uav_vxy
        st[PR_UAV_H] = h
        st[PR_UAV_VZ] = 0.0
        st[PR_PLANNED] = 0.0
        st[PR_SLOT] = 0.0
        self._st = st
        self._wp = np.full(N_PWAYPOINT, np.nan)

    @property
    def slot(self) -> int:
        """Index of the last planned slot (0 before the first plan)."""
        return int(self._st[PR_SLOT])

    @property
    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The current posterior (mean [x, y, v_x, v_y], 4 × 4 MSE matrix)."""
        from uavisac.sym4 import sym4_to_array

        s = self._st
        return s[PR_EST:PR_EST + 4].copy(), sym4_to_array(Sym4(*s[PR_EST + 4:PR_EST + 14]))

    def _waypoint(self) -> PlaneWaypoint:
        w = self._wp
        return PlaneWaypoint(self.slot, float(w[PW_UAV_X]), float(w[PW_UAV_Y]),
                             float(w[PW_UAV_H]), float(w[PW_UAV_VX]), float(w[PW_UAV_VY]),
                             float(w[PW_UAV_VZ]), float(w[PW_DES_X]), float(w[PW_DES_Y]),
                             int(w[PW_ITERS]), bool(w[PW_QOS_OK]), float(w[PW_PCRB_POS]),
                             float(w[PW_PCRB_VEL]))

    def plan(self) -> PlaneWaypoint:
        """Plan the next slot (closed-loop steps 1–3)."""
        if self._st[PR_PLANNED]:
            raise RuntimeError("slot already planned: call update() with its measurement")
        self._plan_fn(self._st, self._wp, self.alpha, self._x_star, self._options, self._k,
                      self._work)
        return self._waypoint()

    def update(self, measurement):
        """EKF update with y = (elevation rad, azimuth rad, delay s, Doppler Hz) (NaN:
        missing)."""
        if not self._st[PR_PLANNED]:
            raise RuntimeError("no slot planned: call plan() first")
        y1, y2, y3, y4 = (float(v) for v in measurement)
        rt_plane_update(self._st, y1, y2, y3, y4, self._k)
        return self.estimate

    def step(self, measurement):
        """Update the planned slot and plan the next (one compiled call); returns
        (estimate, next waypoint)."""
        if not self._st[PR_PLANNED]:
            raise RuntimeError("no slot planned: call plan() first")
        y1, y2, y3, y4 = (float(v) for v in measurement)
        self._step_fn(self._st, self._wp, y1, y2, y3, y4, self.alpha, self._x_star,
                      self._options, self._k, self._work)
        return self.estimate, self._waypoint()


__all__ += ["PlaneRealTimeTracker", "PlaneWaypoint", "plane_tracker_functions"]
