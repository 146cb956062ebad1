"""What a trajectory-design policy sees in one slot: the policy context of each geometry.

A policy (:func:`uavisac.policy`) is a function ``f(ctx, state, work)`` called once per slot
n >= 1 with the context below; it returns the designed predicted relative position of
problem (P1) (eq. ``opt-obj``): the line a float x̆_n, the plane ``(x̆_n, y̆_n)`` or, for a
policy that also designs the altitude, ``(x̆_n, y̆_n, H̆_n)``. The framework then projects
a design outside the feasible set onto it (counted in the statistic ``projected_rate``),
flies v_{A,n} = (η_{n−1} − r̆_n)/ΔT, and runs the truth, measurement, filter and bounds of
the slot. This module is the one documented place of the fields and their units.

``state`` is the policy's own per-trial buffer (float64, the length the policy declares;
NaN-filled before slot 1, kept across slots; the receding-horizon plan lives there).
``work`` is a scratch buffer (float64, declared length; contents undefined on entry),
shared by the trials a thread runs, for the policy's temporary arrays.

All fields are floats unless said otherwise; positions are relative to the UAV (object −
UAV, m), velocities m/s, angles rad.
"""

from __future__ import annotations

from typing import Any, NamedTuple


class LineInfo(NamedTuple):
    """Prior information M_p⁻¹ = [[r11, r12], [r12, r22]] of the line (m⁻², m⁻¹s, s²m⁻²)."""

    r11: float
    r12: float
    r22: float


class LineContext(NamedTuple):
    """Policy context of the line geometry (paper Sec. II-C, problem (P1.k)).

    Attributes
    ----------
    slot : int
        Slot index n >= 1.
    eta : float
        η_{n−1} = x̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT, m: the relative position reached when
        the UAV keeps its velocity (centre of the speed interval, ``opt-cstrt-b``).
    xhat, vhat : float
        Posterior estimate x̂_{n−1} (m), v̂_{n−1} (m/s) of the previous slot.
    x_keep : float
        x̂_{n−1} + v̂_{n−1} ΔT, m: the prediction of the relative position with the UAV at
        rest (the paper's SCA starts from it).
    lo, hi : float
        The feasible interval [max(−x_c, η − v_max ΔT), min(x_c, η + v_max ΔT)] of (P1.k)
        (``opt-1k-cstrt-a``, ``opt-1k-cstrt-b``), m. Empty interval: lo = hi = the E11
        point (the speed interval's point nearest to the QoS region).
    feasible : bool
        Whether the interval is non-empty. When it is not, the policy's design is ignored
        and the slot flies to the E11 point (``qos_ok`` = 0); the policy is still called, so
        that it may update its ``state``.
    alpha : float
        Weight α of (P1) (position bound weight), in [0, 1].
    x_star : float
        The optimal relative position x* >= 0 of (SP1) (Prop. 1) for this α, m.
    info : LineInfo
        Prior information M_p⁻¹ of slot n.
    options : tuple
        The policy's options (its ``options`` at registration; ``()`` for none).
    k : LineConstants or ModelConstants
        The model constants (``uavisac.params``): altitude_m, slot_s, max_speed_mps,
        qos_radius_m, var_scale_1..3, ...
    """

    slot: int
    eta: float
    xhat: float
    vhat: float
    x_keep: float
    lo: float
    hi: float
    feasible: bool
    alpha: float
    x_star: float
    info: LineInfo
    options: Any
    k: Any


class PlaneContext(NamedTuple):
    """Policy context of the plane geometry (paper footnote 1).

    Attributes
    ----------
    slot : int
        Slot index n >= 1.
    eta_x, eta_y : float
        η_{n−1} = r̂_{n−1} + v̂_{n−1} ΔT + v_{A,n−1} ΔT, m: centre of the speed disc.
    xhat, yhat, vxhat, vyhat : float
        Posterior estimate of the previous slot, m and m/s.
    reach_m : float
        Radius v_max ΔT of the speed disc ``|r̆ − η|`` <= v_max ΔT, m.
    qos_radius_m : float
        Radius x_c(H) of the QoS disc ``|r̆|`` <= x_c at ``hold_altitude_m``, m (inf: no QoS
        constraint); at another altitude H: ``design.p1_plane.plane_qos_radius(H, k)``.
    altitude_m : float
        The UAV's altitude H_{n−1}, m.
    alt_lo_m, alt_hi_m : float
        The reachable altitudes at which the feasible set is not empty, m (equal when the
        UAV may not climb, ``max_climb_mps`` = 0).
    hold_altitude_m : float
        H_{n−1} clamped to [alt_lo_m, alt_hi_m]: the altitude of a policy that returns only
        (x̆, y̆), m.
    feasible : bool
        Whether any reachable altitude has a non-empty feasible set. When none has, the
        design is ignored (the E11 rule: full speed towards ρ = 0 at alt_lo_m).
    alpha : float
        Weight α of (P1).
    x_star : float
        x* >= 0 of (SP1) for this α, m (the line's optimal relative position).
    info : Sym4
        Prior information M_p⁻¹ of slot n (``uavisac.sym4.Sym4``, state order x, y, v_x,
        v_y).
    prev_x, prev_y : float
        The previous slot's design r̆_{n−1}, m (NaN at n = 1).
    options : tuple
        The policy's options (``()`` for none).
    k : ModelConstants
        The model constants.
    """

    slot: int
    eta_x: float
    eta_y: float
    xhat: float
    yhat: float
    vxhat: float
    vyhat: float
    reach_m: float
    qos_radius_m: float
    altitude_m: float
    alt_lo_m: float
    alt_hi_m: float
    hold_altitude_m: float
    feasible: bool
    alpha: float
    x_star: float
    info: Any
    prev_x: float
    prev_y: float
    options: Any
    k: Any


class ObjectsContext(NamedTuple):
    """Policy context of the objects geometry (issue 18: one UAV, M objects in the plane,
    power split over M beams).

    The per-object fields are arrays of shape (>= M,) (``info``: (>= M, 10)); object k's
    entries are its :class:`PlaneContext` fields. A policy returns
    ``(x̆_s, y̆_s, H̆, iterations)``, the **served** object's designed relative position
    (every other object's is r̆_k = η_k − (η_s − r̆_s): one UAV displacement), and writes the
    power shares β_k into ``shares`` (pre-filled with 1/M; the framework clips them to
    [0, 1] and renormalises them to sum 1).

    Attributes
    ----------
    slot : int
    m : int
        Number of objects M (1..16).
    served : int
        Index of the served object (its device gets its beam's power: the QoS disc depends
        on its share).
    objective : int
        0: Σ_k w_k f_k ("sum"); 1: max_k w_k f_k ("max").
    weights : ndarray
        w_k >= 0.
    eta_x, eta_y, xhat, yhat, vxhat, vyhat : ndarray
        Per object, as in :class:`PlaneContext`, m and m/s.
    info : ndarray, shape (>= M, 10)
        Prior informations M_p,k⁻¹ (upper triangles in ``uavisac.sym4.Sym4`` order).
    reach_m : float
        v_max ΔT, m.
    qos_radius_m : float
        The served object's QoS radius at ``hold_altitude_m`` with all the power
        (β_s = 1), m; with share β: ``model.communication.qos_radius_from_gain(β
        snr_const_m2, qos_gain, H)``.
    altitude_m, alt_lo_m, alt_hi_m, hold_altitude_m : float
        As in :class:`PlaneContext` (for the served object at β_s = 1), m.
    feasible : bool
        Whether the served object's QoS region is in reach (at β_s = 1).
    alpha, x_star : float
    prev_x, prev_y : float
        The served object's previous design r̆_{s,n−1}, m (NaN at n = 1).
    shares : ndarray
        The power shares β_k, written by the policy.
    options : tuple
    k : ModelConstants
        The model constants at full power (``design.objects.power_constants`` (k, β): at
        share β).
    """

    slot: int
    m: int
    served: int
    objective: int
    weights: Any
    eta_x: Any
    eta_y: Any
    xhat: Any
    yhat: Any
    vxhat: Any
    vyhat: Any
    info: Any
    reach_m: float
    qos_radius_m: float
    altitude_m: float
    alt_lo_m: float
    alt_hi_m: float
    hold_altitude_m: float
    feasible: bool
    alpha: float
    x_star: float
    prev_x: float
    prev_y: float
    shares: Any
    options: Any
    k: Any


__all__ = ["LineContext", "LineInfo", "ObjectsContext", "PlaneContext"]
