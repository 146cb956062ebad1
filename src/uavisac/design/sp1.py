"""Optimal relative motion state of the measurement-MSE-only case (SP1), paper Sec. III-B.

Problem (SP1), eq. ``opt-sp``::

    min_{x >= 0, v}  g(x, v) = α CRB_x(x) + (1 - α) CRB_v(x, v).

The optimal relative velocity is v* = 0 (g is quadratic in v with its minimum there), so the
problem reduces to minimising the one-dimensional function g(x, 0). With s = x² + H²,
L = c a_2 (m) and K = P_A N_sym N_t N_r β_r / σ² (m⁴) the two bounds are

    CRB_x(x)    = (a_1² L² / K) s⁵ / (L² H⁴ + 4 a_1² x² s²),
    CRB_v(x, 0) = (a_3² c² / (4 K f_c²)) s³ / x²,

and everything of Lemma 1 and Proposition 1 follows from them:

* ξ(H) = 4 a_1² H² - 5 c² a_2² (the paper prints ``5 c a_2²``; erratum E2).
* Lemma 1: g(x, 0) is convex on [x_l, ∞), x_l = 0 if ξ <= 0, else H / sqrt(χ̄) with
  χ̄ = 2 (1 + 5 c² a_2² / ξ)^(1/2).
* Proposition 1: the minimiser x* is the unique stationary point of g(x, 0) in
  [x_l, x_u], x_u = H / sqrt(2). α = 0: x* = x_u (φ* = arctan sqrt(2) = 54.7356°).
  α = 1: x* = 0 if ξ <= 0, else H / sqrt(χ_1) with χ_1 = χ̄ cos(arctan(sqrt(5) c a_2 /
  sqrt(ξ)) / 3), the root of the cubic ξ χ³ - 12 a_1² H² χ - 8 a_1² H² = 0.
* 0 < α < 1: safeguarded Newton's method on g'(x, 0) = 0 in the bracket [x_l, x_u], with
  the analytic g' and g'' below and bisection whenever a Newton step leaves the bracket.

Everything in this module is verified numerically (brute force, mpmath) in
``tests/test_sp1.py``; see ``docs/errata.md`` for where the paper's formulas were corrected.

This module deliberately imports neither scipy nor matplotlib so that ``uavisac
optimal-state`` answers quickly.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from uavisac.bounds import crb_pos, crb_vel, sp1_objective
from uavisac.model import rate_bps_hz
from uavisac.params import SystemParams, check_alpha

__all__ = [
    "OptimalState",
    "chi1",
    "chi_bar",
    "critical_altitude_m",
    "objective",
    "objective_derivatives",
    "optimal_state",
    "x_lower",
    "x_star_alpha0",
    "x_star_alpha1",
    "x_upper",
    "xi",
]

_MAX_ITER = 100
_XTOL_REL = 1e-14


@dataclasses.dataclass(frozen=True)
class OptimalState:
    """Solution of (SP1) (eq. ``opt-sp``, Proposition 1).

    Attributes
    ----------
    x_star_m : float
        Optimal relative position x* >= 0 (object minus UAV along the path), m. By the
        symmetry of g, -x* is optimal too.
    v_star_mps : float
        Optimal relative velocity v* = 0, m/s.
    phi_star_deg : float
        Fixed elevation angle φ* = arctan(H / x*), degrees (90 when x* = 0).
    crb_pos_m2 : float
        CRB_x(x*), m².
    crb_vel_m2ps2 : float
        CRB_v(x*, 0), m²/s² (+inf when x* = 0: the Doppler carries no velocity information).
    rate_bps_hz : float
        Achievable rate R(x*), bps/Hz.
    x_lower_m, x_upper_m : float
        The bracket [x_l, x_u] of Lemma 1 / Proposition 1, m.
    iterations : int
        Newton/bisection iterations (0 for the closed forms).
    converged : bool
        Whether the stationarity tolerance was met.
    method : str
        ``"closed-form alpha=0"``, ``"closed-form alpha=1"`` or ``"newton"``.
    message : str
        Human-readable description of how the solution was found.
    alpha : float
        Weighting factor α used.
    altitude_m : float
        Altitude H used, m.
    """

    x_star_m: float
    v_star_mps: float
    phi_star_deg: float
    crb_pos_m2: float
    crb_vel_m2ps2: float
    rate_bps_hz: float
    x_lower_m: float
    x_upper_m: float
    iterations: int
    converged: bool
    method: str
    message: str
    alpha: float
    altitude_m: float

    def to_dict(self) -> dict[str, float | int | bool | str]:
        """All fields as a plain dict (the order of the fields above)."""
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- closed forms
def xi(params: SystemParams) -> float:
    """ξ(H) = 4 a_1² H² - 5 c² a_2² of Lemma 1, m² (a_1 in rad, c a_2 in m).

    The paper prints ``4 a_1² H² - 5 c a_2²``, which is dimensionally inconsistent and gives
    H~ ≈ 2.3 mm instead of the paper's own H~ ≈ 40.25 m (erratum E2). ξ = 0 at
    H~ = sqrt(5) c a_2 / (2 a_1).
    """
    ca2 = params.c_mps * params.a2
    return 4.0 * params.a1**2 * params.altitude_m**2 - 5.0 * ca2 * ca2


def critical_altitude_m(params: SystemParams) -> float:
    """H~ = sqrt(5) c a_2 / (2 a_1), m: the altitude where ξ(H) = 0 (Fig. 2b, α = 1)."""
    return math.sqrt(5.0) * params.c_mps * params.a2 / (2.0 * params.a1)


def chi_bar(params: SystemParams) -> float:
    """χ̄ = 2 (1 + 5 c² a_2² / ξ)^(1/2) of Lemma 1 (dimensionless); +inf when ξ <= 0.

    Equivalently χ̄ = 4 a_1 H / sqrt(ξ).
    """
    x = xi(params)
    if x <= 0.0:
        return math.inf
    ca2 = params.c_mps * params.a2
    return 2.0 * math.sqrt(1.0 + 5.0 * ca2 * ca2 / x)


def chi1(params: SystemParams) -> float:
    """χ_1 = χ̄ cos(arctan(sqrt(5) c a_2 / sqrt(ξ)) / 3) of Proposition 1; +inf when ξ <= 0.

    χ_1 is the largest real root of ξ χ³ - 12 a_1² H² χ - 8 a_1² H² = 0 (the stationarity
    condition of CRB_x in χ = (H / x)²), written in trigonometric form.
    """
    x = xi(params)
    if x <= 0.0:
        return math.inf
    theta = math.atan(math.sqrt(5.0) * params.c_mps * params.a2 / math.sqrt(x))
    return chi_bar(params) * math.cos(theta / 3.0)


def x_lower(params: SystemParams) -> float:
    """x_l of Lemma 1, m: 0 if ξ(H) <= 0, else H / sqrt(χ̄)."""
    cb = chi_bar(params)
    return 0.0 if math.isinf(cb) else params.altitude_m / math.sqrt(cb)


def x_upper(params: SystemParams) -> float:
    """x_u = H / sqrt(2) of Proposition 1, m (the minimiser of CRB_v(x, 0))."""
    return params.altitude_m / math.sqrt(2.0)


def x_star_alpha0(params: SystemParams) -> float:
    """Closed-form x* for α = 0 (Proposition 1): H / sqrt(2), m."""
    return x_upper(params)


def x_star_alpha1(params: SystemParams) -> float:
    """Closed-form x* for α = 1 (Proposition 1): 0 if ξ <= 0, else H / sqrt(χ_1), m."""
    c1 = chi1(params)
    return 0.0 if math.isinf(c1) else params.altitude_m / math.sqrt(c1)


# ----------------------------------------------------------------------- analytic g', g''
def _crb_x_derivatives(x: float, params: SystemParams) -> tuple[float, float]:
    """dCRB_x/dx (m) and d²CRB_x/dx² (1) at x >= 0.

    With u = x², s = u + H², L = c a_2 and D = L² H⁴ + 4 a_1² u s², CRB_x = C s⁵ / D
    (C = a_1² L² / K). Then dCRB_x/du = C s⁴ N / D² with
    N = -H⁴ ξ + 4 a_1² u² (2u + 3H²) (written so that no cancellation occurs near ξ = 0),
    dN/du = 24 a_1² u s, dD/du = 4 a_1² s (3u + H²), and d/dx = 2x d/du,
    d²/dx² = 2 d/du + 4u d²/du².
    """
    h2 = params.altitude_m**2
    a1s = params.a1**2
    l2 = (params.c_mps * params.a2) ** 2
    c = a1s * l2 / params.radar_snr_const
    u = x * x
    s = u + h2
    d = l2 * h2 * h2 + 4.0 * a1s * u * s * s
    n = -h2 * h2 * xi(params) + 4.0 * a1s * u * u * (2.0 * u + 3.0 * h2)
    dn = 24.0 * a1s * u * s
    dd = 4.0 * a1s * s * (3.0 * u + h2)
    f1 = c * s**4 * n / d**2  # dCRB_x/du
    f2 = c * (4.0 * s**3 * n / d**2 + s**4 * dn / d**2 - 2.0 * s**4 * n * dd / d**3)
    return 2.0 * x * f1, 2.0 * f1 + 4.0 * u * f2


def _crb_v_derivatives(x: float, params: SystemParams) -> tuple[float, float]:
    """dCRB_v(x, 0)/dx and d²CRB_v(x, 0)/dx² at x > 0.

    CRB_v(x, 0) = C_v (x⁴ + 3H² x² + 3H⁴ + H⁶ / x²) with C_v = a_3² c² / (4 K f_c²), so
    CRB_v' = 2 C_v s² (2x² - H²) / x³ and CRB_v'' = C_v (12 x² + 6 H² + 6 H⁶ / x⁴) > 0.
    """
    h2 = params.altitude_m**2
    cv = (params.a3 * params.c_mps) ** 2 / (
        4.0 * params.radar_snr_const * params.carrier_hz**2
    )
    u = x * x
    s = u + h2
    d1 = 2.0 * cv * s * s * (2.0 * u - h2) / (u * x)
    d2 = cv * (12.0 * u + 6.0 * h2 + 6.0 * h2**3 / (u * u))
    return d1, d2


def objective_derivatives(x: float, alpha: float, params: SystemParams) -> tuple[float, float]:
    """Analytic g'(x, 0) and g''(x, 0) of the (SP1) objective (eq. ``opt-sp``) at x > 0.

    Parameters
    ----------
    x : float
        Relative position, m (> 0 unless α = 1).
    alpha : float
        Weighting factor α in [0, 1].
    params : SystemParams

    Returns
    -------
    g1, g2 : float
        dg/dx in m²/m (mixed units of the weighted sum) and d²g/dx².
    """
    px1, px2 = _crb_x_derivatives(x, params)
    if alpha == 1.0:
        return px1, px2
    pv1, pv2 = _crb_v_derivatives(x, params)
    return alpha * px1 + (1.0 - alpha) * pv1, alpha * px2 + (1.0 - alpha) * pv2


# ------------------------------------------------------------------------------- solver
def _newton(alpha: float, lo: float, hi: float, params: SystemParams
            ) -> tuple[float, int, bool]:
    """Safeguarded Newton (rtsafe) for g'(x, 0) = 0 with g'(lo) < 0 <= g'(hi)."""
    x = hi
    g1, g2 = objective_derivatives(x, alpha, params)
    if g1 == 0.0:
        return x, 0, True
    for it in range(1, _MAX_ITER + 1):
        if g1 > 0.0:
            hi = x
        else:
            lo = x
        step = g1 / g2 if (g2 > 0.0 and math.isfinite(g2)) else math.nan
        if abs(step) <= _XTOL_REL * x:  # Newton step at rounding level: converged
            return x, it, True
        x_new = x - step
        if not (lo < x_new < hi):
            x_new = 0.5 * (lo + hi)  # bisection fallback
        x = x_new
        g1, g2 = objective_derivatives(x, alpha, params)
        if g1 == 0.0 or hi - lo <= _XTOL_REL * hi:
            return x, it, True
    return x, _MAX_ITER, False


def optimal_state(params: SystemParams, alpha: float | None = None) -> OptimalState:
    """Optimal relative motion state x* = [x*, 0] of (SP1) (eq. ``opt-sp``, Proposition 1).

    Parameters
    ----------
    params : SystemParams
        System parameters (altitude_m, a1, a2, a3, ... are used).
    alpha : float, optional
        Weighting factor α in [0, 1]; defaults to ``params.alpha``.

    Returns
    -------
    OptimalState
        x* (m), v* = 0, φ* (deg), the bounds and rate at x*, the bracket and solver info.

    Raises
    ------
    ParameterError
        If ``alpha`` is not a number in [0, 1].

    Examples
    --------
    >>> from uavisac.params import SystemParams
    >>> s = optimal_state(SystemParams(), alpha=0.0)
    >>> round(s.phi_star_deg, 4)
    54.7356
    """
    a = params.alpha if alpha is None else check_alpha(alpha)
    h = params.altitude_m
    lo, hi = x_lower(params), x_upper(params)
    ksi = xi(params)
    if a == 0.0:
        x, it, conv, method = x_star_alpha0(params), 0, True, "closed-form alpha=0"
        msg = "alpha = 0: x* = H / sqrt(2) (Proposition 1)"
    elif a == 1.0:
        x, it, conv, method = x_star_alpha1(params), 0, True, "closed-form alpha=1"
        msg = ("alpha = 1, xi(H) <= 0: x* = 0 (Proposition 1)" if ksi <= 0.0 else
               "alpha = 1, xi(H) > 0: x* = H / sqrt(chi_1) (Proposition 1)")
    else:
        x, it, conv = _newton(a, lo, hi, params)
        method = "newton"
        msg = (f"safeguarded Newton on g'(x, 0) = 0 in [x_l, x_u] = [{lo:.6g}, {hi:.6g}] m: "
               + (f"converged in {it} iterations" if conv else
                  f"not converged after {it} iterations"))
    k = params.constants()
    xa = np.float64(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        cx = float(crb_pos(xa, k))
        cv = float(crb_vel(xa, np.float64(0.0), k))
    return OptimalState(
        x_star_m=float(x),
        v_star_mps=0.0,
        phi_star_deg=math.degrees(math.atan2(h, x)),
        crb_pos_m2=cx,
        crb_vel_m2ps2=cv,
        rate_bps_hz=float(rate_bps_hz(xa, k)),
        x_lower_m=lo,
        x_upper_m=hi,
        iterations=it,
        converged=conv,
        method=method,
        message=msg,
        alpha=a,
        altitude_m=h,
    )


def objective(x, alpha: float, params: SystemParams):
    """g(x, 0) of (SP1) (eq. ``opt-sp``), from :func:`uavisac.bounds.sp1_objective`."""
    return sp1_objective(np.asarray(x, float), 0.0, alpha, params.constants())
