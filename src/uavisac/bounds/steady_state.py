"""Steady-state bound of a stationary relative geometry (issue 9).

When the relative position is held, x_n = x, v_n = 0 for every slot, the measurement Fisher
information J = J(x, 0) (``uavisac.bounds.pcrb.fisher_information``) is the same in every
slot and the PCRB recursion M⁺ = ((G M Gᵀ + Q_s)⁻¹ + J)⁻¹
(:func:`uavisac.bounds.pcrb.pcrb_recursion_step`) converges, from any positive definite
start, to its fixed point M_ss(x). That fixed point is the posterior of a discrete
algebraic Riccati equation (DARE) for the prediction MSE P = G M Gᵀ + Q_s,

    P = G P Gᵀ − G P Cᵀ (I + C P Cᵀ)⁻¹ C P Gᵀ + Q_s,   J = Cᵀ C,   M_ss = (P⁻¹ + J)⁻¹,

solved by a doubling algorithm (:func:`steady_state_mse`). The weighted steady-state bound

    b(x) = α [M_ss(x)]_11 + (1 − α) [M_ss(x)]_22

is the smallest long-run weighted PCRB any policy can hold at a fixed relative position;
x_ss(H, α) minimises it globally over 0 <= x <= x_c (x_c the QoS radius of (P1.k a), +inf
without a rate threshold). b is even in x, so −x_ss is optimal too.

Unlike (SP1) (``uavisac.design.sp1``), which minimises the measurement-only CRBs, the prior
carried from slot to slot enters here: the CV model's velocity is observable through the
position track, so x = 0 (right above, no Doppler velocity information) gives a finite bound.

The search and the DARE are Python-level (NumPy, scipy's bounded Brent); the only
geometry-specific part is the Fisher-information evaluation :func:`stationary_information`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from uavisac.bounds.pcrb import fisher_information, pcrb_recursion_step
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.params import SystemParams

__all__ = [
    "GEOMETRIES",
    "LINE_STATIONARY",
    "PLANE_STATIONARY",
    "STATIONARY",
    "StationaryModel",
    "SteadyState",
    "plane_motion_matrices",
    "plane_stationary_information",
    "plane_steady_state_mse",
    "plane_steady_state_weighted",
    "stationary_information",
    "steady_state",
    "steady_state_mse",
    "steady_state_weighted",
]

#: Points of the global grid search over the elevation angle (uniform in φ from the lowest
#: admissible angle to 90°, plus x = 0); the best grid point is refined by bounded Brent.
N_GRID = 241
#: Lowest elevation searched when there is no QoS radius, degrees (x <= H cot 1°).
MIN_ELEVATION_DEG = 1.0
#: Relative tolerance of the fixed-point check M = step(M).
FIXED_POINT_RTOL = 1e-9


@dataclasses.dataclass(frozen=True)
class SteadyState:
    """Steady-state bound at the best stationary relative position (scipy-style result).

    Attributes
    ----------
    x_ss_m : float
        Minimiser x_ss >= 0 of the weighted steady-state bound, m (−x_ss is optimal too).
    phi_ss_deg : float
        Elevation arctan(H / x_ss), degrees (90 at x_ss = 0).
    pcrb_pos_m2, pcrb_vel_m2ps2 : float
        [M_ss]_11 (m²) and [M_ss]_22 (m²/s²) at x_ss.
    pcrb_weighted : float
        α [M_ss]_11 + (1 − α) [M_ss]_22 at x_ss.
    pcrb_cross_m2ps : float
        [M_ss]_12, m²/s.
    alpha : float
    altitude_m : float
    qos_radius_m : float
        Upper end x_c of the search (+inf without a rate threshold), m.
    qos_active : bool
        Whether x_ss sits on the QoS radius (the constraint binds).
    evaluations : int
        DARE solutions computed by the search.
    converged : bool
        Whether the DARE solution is a fixed point of the recursion (relative residual
        <= :data:`FIXED_POINT_RTOL`) and the refinement converged.
    message : str
    geometry : str
        ``line`` or ``plane`` (then x_ss_m is the ring radius ρ_ss and the PCRBs are block
        traces).
    """

    x_ss_m: float
    phi_ss_deg: float
    pcrb_pos_m2: float
    pcrb_vel_m2ps2: float
    pcrb_weighted: float
    pcrb_cross_m2ps: float
    alpha: float
    altitude_m: float
    qos_radius_m: float
    qos_active: bool
    evaluations: int
    converged: bool
    message: str
    geometry: str = "line"

    def to_dict(self) -> dict[str, float | int | bool | str]:
        """All fields as a plain dict (the order of the fields above)."""
        return dataclasses.asdict(self)


def stationary_information(x_m, k):
    """Fisher information J(x, 0) of a held relative position (line geometry), (j11, j12, j22)."""
    x = np.asarray(x_m, dtype=float)
    return fisher_information(x, 0.0 * x, k)


#: Iteration limit of the doubling algorithm (it converges quadratically: ~10 are used).
SDA_MAX_ITER = 60


def steady_state_mse(j11, j12, j22, params: SystemParams):
    """Fixed point M_ss of M = ((G M Gᵀ + Q_s)⁻¹ + J)⁻¹ for a constant information J.

    The prediction MSE P = G M_ss Gᵀ + Q_s solves the DARE P = G P (I + J P)⁻¹ Gᵀ + Q_s,
    solved by the structure-preserving doubling algorithm (Chu, Fan, Lin 2005; quadratic
    convergence, vectorised over arrays of J): with A_0 = Gᵀ, B_0 = J, C_0 = Q_s and
    W = I + B_k C_k, A_{k+1} = A_k W⁻¹ A_k, B_{k+1} = B_k + A_k W⁻¹ B_k A_kᵀ,
    C_{k+1} = C_k + A_kᵀ C_k W⁻¹ A_k → P. Then M_ss = (P⁻¹ + J)⁻¹. Checked against
    :func:`scipy.linalg.solve_discrete_are` and against iterating the recursion in the
    tests (scipy's solver is not used here: on a loaded machine its BLAS threading made it
    ~10 ms per call).

    Parameters
    ----------
    j11, j12, j22 : array_like
        Constant Fisher information per slot (positive semi-definite, j11 > 0).
    params : SystemParams
        Uses slot_s and process_noise.

    Returns
    -------
    m11, m12, m22 : ndarray
        M_ss (m², m²/s, m²/s²), shaped like the broadcast J; zeros when process_noise = 0
        (the MSE then decays to 0).
    """
    j11, j12, j22 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (j11, j12, j22)))
    shape = j11.shape
    if params.process_noise == 0.0:
        z = np.zeros(shape)
        return z, z.copy(), z.copy()
    n = j11.size
    jm = np.empty((n, 2, 2))
    jm[:, 0, 0] = j11.ravel()
    jm[:, 0, 1] = jm[:, 1, 0] = j12.ravel()
    jm[:, 1, 1] = j22.ravel()
    m = _dare_posterior(jm, transition_matrix(params.slot_s),
                        process_noise_cov(params.slot_s, params.process_noise))
    return (m[:, 0, 0].reshape(shape), (0.5 * (m[:, 0, 1] + m[:, 1, 0])).reshape(shape),
            m[:, 1, 1].reshape(shape))


def _dare_posterior(jm: np.ndarray, g: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Fixed point M_ss = (P⁻¹ + J)⁻¹ of the recursion for a stack of information matrices.

    The doubling iteration of :func:`steady_state_mse` for any state dimension: ``jm`` has
    shape (n, d, d) (one constant J per entry), ``g`` and ``q`` are G and Q_s (d, d).
    Returns M_ss, shape (n, d, d).
    """
    n, dim, _ = jm.shape
    a = np.broadcast_to(g.T, (n, dim, dim)).copy()
    b = jm.copy()
    c = np.broadcast_to(q, (n, dim, dim)).copy()
    eye = np.eye(dim)
    for _ in range(SDA_MAX_ITER):
        w = eye + b @ c
        wa = np.linalg.solve(w, a)                       # W⁻¹ A
        wb = np.linalg.solve(w, b)                       # W⁻¹ B
        at = np.swapaxes(a, 1, 2)
        c_new = c + at @ c @ wa
        b = b + a @ wb @ at
        a = a @ wa
        done = np.all(np.abs(c_new - c) <= 1e-15 * np.abs(c_new).max(axis=(1, 2))[:, None, None])
        c = c_new
        if done:
            break
    p = 0.5 * (c + np.swapaxes(c, 1, 2))
    info = np.linalg.inv(p) + jm
    return np.linalg.inv(info)


def _fixed_point_residual(m, j, k) -> float:
    m11, m12, m22 = m
    n11, n12, n22 = pcrb_recursion_step(m11, m12, m22, j[0], j[1], j[2], k)
    return max(abs(n11 - m11) / abs(m11), abs(n22 - m22) / abs(m22),
               abs(n12 - m12) / math.sqrt(abs(m11 * m22)))


def steady_state_weighted(x_m, alpha: float, params: SystemParams) -> np.ndarray:
    """Weighted steady-state bound b(x) = α [M_ss]_11 + (1 − α) [M_ss]_22 at held x (array)."""
    j11, j12, j22 = stationary_information(x_m, params.constants())
    m11, _, m22 = steady_state_mse(j11, j12, j22, params)
    return alpha * m11 + (1.0 - alpha) * m22


#: The plane geometry evaluates the ring at ρ >= this fraction of H (at ρ = 0 exactly the
#: model's azimuth row is 0 and y would be unobservable; the limit ρ → 0⁺, which the
#: direction-cosine update of errata E22 realises at the nadir, is finite and continuous).
PLANE_MIN_RHO_REL = 1e-9


def plane_stationary_information(rho_m, altitude_m: float, k) -> np.ndarray:
    """Fisher information J(s) of a held ring position s = [ρ, 0, 0, 0] (plane geometry).

    The plane's J (``uavisac.bounds.plane.plane_fisher_information``) at relative position
    (ρ, 0), zero relative velocity, altitude H and v_z = 0. The ring |r| = ρ is
    rotation-invariant (J at angle ψ is R(ψ) J Rᵀ(ψ), and so is the fixed point, whose
    traces are unchanged), so the x-axis stands for every point of it.

    Returns
    -------
    ndarray, shape (n, 4, 4)
        One J per entry of ``rho_m`` (flattened), state order x, y, v_x, v_y.
    """
    from uavisac.bounds.plane import plane_fisher_information
    from uavisac.sym4 import sym4_to_array

    rho = np.atleast_1d(np.asarray(rho_m, dtype=float)).ravel()
    floor = PLANE_MIN_RHO_REL * altitude_m
    return np.stack([sym4_to_array(plane_fisher_information(max(float(r), floor), 0.0, 0.0,
                                                            0.0, altitude_m, 0.0, k))
                     for r in rho])


def plane_motion_matrices(params: SystemParams) -> tuple[np.ndarray, np.ndarray]:
    """G and Q_s of the plane state [x, y, v_x, v_y]: eq. ``SEmodel`` on each axis,
    the two axes independent (G ⊗ I₂ and Q_s ⊗ I₂ in this state order)."""
    eye = np.eye(2)
    return (np.kron(transition_matrix(params.slot_s), eye),
            np.kron(process_noise_cov(params.slot_s, params.process_noise), eye))


def plane_steady_state_mse(rho_m, params: SystemParams) -> np.ndarray:
    """Fixed point M_ss(ρ) (4 × 4, state order x, y, v_x, v_y) of a held ring position.

    M = ((G M Gᵀ + Q_s)⁻¹ + J(ρ))⁻¹ with the plane's G, Q_s (:func:`plane_motion_matrices`)
    and J (:func:`plane_stationary_information`), by the doubling algorithm of
    :func:`steady_state_mse`. Zeros when process_noise = 0. Shape (n, 4, 4).
    """
    k = params.constants()
    jm = plane_stationary_information(rho_m, params.altitude_m, k)
    if params.process_noise == 0.0:
        return np.zeros_like(jm)
    g, q = plane_motion_matrices(params)
    return _dare_posterior(jm, g, q)


def plane_steady_state_weighted(rho_m, alpha: float, params: SystemParams) -> np.ndarray:
    """b(ρ) = α (M_11 + M_22) + (1 − α)(M_33 + M_44) of the held ring ρ (array over ρ)."""
    m = plane_steady_state_mse(rho_m, params)
    b = alpha * (m[:, 0, 0] + m[:, 1, 1]) + (1.0 - alpha) * (m[:, 2, 2] + m[:, 3, 3])
    return b.reshape(np.shape(rho_m))


def _matrix_residual(m: np.ndarray, j: np.ndarray, g: np.ndarray, q: np.ndarray) -> float:
    nxt = np.linalg.inv(np.linalg.inv(g @ m @ g.T + q) + j)
    scale = np.sqrt(np.outer(np.diag(m), np.diag(m)))
    return float(np.max(np.abs(nxt - m) / scale))


def _line_moments(x_m: float, params: SystemParams):
    """(M_pos, M_cross, M_vel) of the line's held position x and its fixed-point residual."""
    k = params.constants()
    j = stationary_information(x_m, k)
    m = tuple(float(v) for v in steady_state_mse(*j, params))
    resid = (_fixed_point_residual(m, [float(v) for v in j], k) if params.process_noise
             else 0.0)
    return m, resid


def _plane_moments(rho_m: float, params: SystemParams):
    """Block traces (M_pos, M_cross, M_vel) of the plane's held ring ρ and the residual."""
    mm = plane_steady_state_mse(rho_m, params)[0]
    m = (mm[0, 0] + mm[1, 1], mm[0, 2] + mm[1, 3], mm[2, 2] + mm[3, 3])
    g, q = plane_motion_matrices(params)
    jm = plane_stationary_information(rho_m, params.altitude_m, params.constants())[0]
    resid = _matrix_residual(mm, jm, g, q) if params.process_noise else 0.0
    return m, resid


@dataclasses.dataclass(frozen=True)
class StationaryModel:
    """What :func:`steady_state` needs of a geometry: what is held and its bounds.

    Attributes
    ----------
    name : str
        The geometry.
    held : str
        What is held (for messages): the line's relative position, the plane's ring radius.
    weighted : callable
        ``weighted(x, alpha, params)``: b(x) over an array of held values x, m.
    moments : callable
        ``moments(x, params)``: ((M_pos, M_cross, M_vel), fixed-point residual) at x.
    """

    name: str
    held: str
    weighted: object
    moments: object


#: The line: x held on the line, b = α M_11 + (1 − α) M_22.
LINE_STATIONARY = StationaryModel("line", "relative position", steady_state_weighted,
                                  _line_moments)
#: The plane: the ring |r| = ρ held, b = α (M_11 + M_22) + (1 − α)(M_33 + M_44).
PLANE_STATIONARY = StationaryModel("plane", "ring radius rho", plane_steady_state_weighted,
                                   _plane_moments)
#: The stationary models by geometry name (``simulation.geometry.Geometry.stationary``
#: holds each geometry's).
STATIONARY = {m.name: m for m in (LINE_STATIONARY, PLANE_STATIONARY)}
GEOMETRIES = tuple(STATIONARY)


def steady_state(params: SystemParams, alpha: float | None = None,
                 geometry: str | StationaryModel = "line") -> SteadyState:
    """Best stationary relative position x_ss and its steady-state bound (issue 9).

    Global search: the weighted bound b(x) on :data:`N_GRID` points uniform in the
    elevation angle from max(arctan(H / x_c), :data:`MIN_ELEVATION_DEG`) to 90° (x = 0),
    then bounded Brent (``scipy.optimize.minimize_scalar``) between the neighbours of the
    best grid point.

    Parameters
    ----------
    params : SystemParams
        System parameters (altitude, radar constants, slot, process noise, QoS threshold).
    alpha : float, optional
        Weight α in [0, 1]; defaults to ``params.alpha``.
    geometry : {"line", "plane"} or StationaryModel
        ``line``: held x on the line, b = α M_11 + (1 − α) M_22 (:func:`steady_state_mse`).
        ``plane``: held ring |r| = ρ, b = α (M_11 + M_22) + (1 − α)(M_33 + M_44)
        (:func:`plane_steady_state_mse`, with the azimuth constant ``a4``); ``x_ss_m`` is
        then the ring radius ρ_ss, the PCRBs are traces of the position / velocity blocks and
        ``pcrb_cross_m2ps`` is the trace of the cross block.

    Returns
    -------
    SteadyState

    Raises
    ------
    ParameterError
        If ``alpha`` is not a number in [0, 1] or ``geometry`` is unknown.
    """
    from scipy.optimize import minimize_scalar

    from uavisac.params import ParameterError, check_alpha

    model = geometry if isinstance(geometry, StationaryModel) else STATIONARY.get(
        geometry if isinstance(geometry, str) else None)
    if model is None:
        raise ParameterError(f"parameter geometry={geometry!r} is unknown; allowed: "
                             f"{', '.join(GEOMETRIES)}")
    a = params.alpha if alpha is None else check_alpha(alpha)
    h = params.altitude_m
    k = params.constants()
    xc = k.qos_radius_m
    weighted = model.weighted
    phi_lo = max(math.atan2(h, xc), math.radians(MIN_ELEVATION_DEG))
    phi = np.linspace(phi_lo, 0.5 * math.pi, N_GRID)
    xs = h * np.cos(phi) / np.sin(phi)
    xs[-1] = 0.0
    if math.isfinite(xc):
        xs[0] = min(xs[0], xc)
    xs = xs[::-1]  # increasing x: 0 ... x_max
    evals = 0

    def b(x):
        nonlocal evals
        evals += 1
        return float(weighted(x, a, params))

    vals = weighted(xs, a, params)
    evals += xs.size
    i = int(np.argmin(vals))
    x_best, f_best = float(xs[i]), float(vals[i])
    refined = True
    if 0 < i < xs.size - 1 or (i == 0 and xs.size > 1):
        lo = float(xs[max(i - 1, 0)])
        hi = float(xs[min(i + 1, xs.size - 1)])
        res = minimize_scalar(b, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-9 * max(h, 1.0), "maxiter": 200})
        refined = bool(res.success)
        if res.fun < f_best:
            x_best, f_best = float(res.x), float(res.fun)
    m, resid = model.moments(x_best, params)
    fixed = resid <= FIXED_POINT_RTOL
    qos_active = math.isfinite(xc) and x_best >= xc * (1.0 - 1e-9)
    msg = (f"grid of {N_GRID} elevations in [{math.degrees(phi_lo):.4g}, 90] deg + bounded "
           f"Brent; fixed-point residual {resid:.2e}"
           + ("; the QoS radius binds" if qos_active else ""))
    if not refined:
        msg += "; Brent refinement did not converge"
    return SteadyState(
        x_ss_m=x_best,
        phi_ss_deg=math.degrees(math.atan2(h, x_best)),
        pcrb_pos_m2=float(m[0]),
        pcrb_vel_m2ps2=float(m[2]),
        pcrb_weighted=float(a * m[0] + (1.0 - a) * m[2]),
        pcrb_cross_m2ps=float(m[1]),
        alpha=a,
        altitude_m=h,
        qos_radius_m=float(xc),
        qos_active=bool(qos_active),
        evaluations=evals,
        converged=bool(fixed and refined),
        message=msg,
        geometry=model.name,
    )
