"""Radar measurement model of the plane geometry (paper footnote 1: planar array, any
horizontal motion, variable altitude).

The relative state is s = [x, y, v_x, v_y] (object minus UAV, horizontal; m and m/s). The
UAV's altitude H (m) above the object's plane and its vertical speed v_z (m/s) are known
inputs of each slot (its own flight). With ρ = √(x² + y²) and d = √(ρ² + H²) a uniform
planar array measures

    φ = atan2(H, ρ)                          elevation, rad, in (0, π/2]
    θ = atan2(y, x)                          azimuth, rad, in (−π, π]
    τ = 2 d / c                              round-trip delay, s
    μ = −2 f_c (x v_x + y v_y + H v_z)/(c d)  Doppler, Hz

with independent Gaussian noise whose variances scale as in eq. ``measuresigma`` /
``predMeaNoiVar`` (K = P_A N_sym N_t N_r β_r / σ², c_i = a_i² / K = ``var_scale_i``):

    σ_φ² = c_1 d⁶ / H²,  σ_θ² = c_4 d⁶ / ρ²,  σ_τ² = c_2 d⁴,  σ_μ² = c_3 d⁴.

The azimuth variance grows as 1/cos²φ (a planar array resolves azimuth in proportion to the
projected aperture); at ρ = 0 the azimuth is undefined and carries no information (its
weight 1/σ_θ² is 0, never NaN).

With y = v_y = v_z = 0 and x > 0 these are the paper's eq. ``MeasurementModel`` (the line
geometry, :mod:`uavisac.model.radar`). The line writes its elevation as atan2(H, x) in
(0, π) and therefore differs from the plane's for x < 0 (π − φ); both carry the same
information.

Jacobian rows (∂/∂[x, y, v_x, v_y]), with u = (x, y)/ρ (u = (1, 0) at ρ = 0, the line
geometry's convention at x = 0):

    ∂φ = (−H/d²) (u_x, u_y, 0, 0)
    ∂θ = (1/ρ) (−u_y, u_x, 0, 0)             (0 at ρ = 0)
    ∂τ = (2ρ/(c d)) (u_x, u_y, 0, 0)
    ∂μ = −(2 f_c/c) ((v_x − g x/d²)/d, (v_y − g y/d²)/d, x/d, y/d),  g = x v_x + y v_y + H v_z

All functions are kernels: floats or NumPy arrays in, tuples out, compiled into the Monte
Carlo engine unchanged (:mod:`uavisac._jit`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavisac._jit import jitable
from uavisac.sym4 import Sym4


class PlaneJacobian(NamedTuple):
    """Non-zero entries of the plane measurement Jacobian (rows φ, θ, τ, μ).

    Attributes
    ----------
    elev_x, elev_y : rad/m
    azim_x, azim_y : rad/m
    delay_x, delay_y : s/m
    dopp_x, dopp_y : Hz/m
    dopp_vx, dopp_vy : Hz/(m/s)
    """

    elev_x: float
    elev_y: float
    azim_x: float
    azim_y: float
    delay_x: float
    delay_y: float
    dopp_x: float
    dopp_y: float
    dopp_vx: float
    dopp_vy: float


def wrap_angle(a):
    """Angle(s) wrapped to (−π, π], rad (NumPy arrays; see :func:`wrap_angle_scalar`)."""
    a = np.asarray(a, dtype=float)
    b = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))
    # floor maps a = π to −π (the interval is closed at +π), and the rounded quotient can
    # land one period off next to the odd multiples of π: fold once more.
    b = np.where(b <= -np.pi, b + 2.0 * np.pi, b)
    return np.where(b > np.pi, b - 2.0 * np.pi, b)


@jitable
def wrap_angle_scalar(a):
    """Scalar :func:`wrap_angle` (the form compiled into the filter): (−π, π], rad."""
    if -np.pi < a <= np.pi:  # already wrapped (the formula below returns a itself)
        return a
    b = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))
    if b <= -np.pi:
        b += 2.0 * np.pi
    elif b > np.pi:
        b -= 2.0 * np.pi
    return b


@jitable(inline="always")
def plane_measurement(x, y, vx, vy, h, vz, k):
    """Noise-free measurement h(s) of the plane geometry (see the module docstring).

    Parameters
    ----------
    x, y : array_like
        Relative position (object − UAV), m.
    vx, vy : array_like
        Relative velocity, m/s.
    h : array_like
        UAV altitude above the object's plane, m (> 0).
    vz : array_like
        UAV vertical speed, m/s (the object's vertical speed is 0).
    k : ModelConstants
        Uses ``carrier_hz`` and ``c_mps``.

    Returns
    -------
    elevation_rad, azimuth_rad, delay_s, doppler_hz : array_like
    """
    rho = np.sqrt(x * x + y * y)
    d = np.sqrt(rho * rho + h * h)
    elev = np.arctan2(h, rho)
    azim = np.arctan2(y, x)
    # atan2 returns −π for y = −0.0 or y < 0 tiny (rounded) with x < 0: map it to +π
    azim = azim + (azim == -np.pi) * (2.0 * np.pi)
    delay = 2.0 * d / k.c_mps
    doppler = -2.0 * k.carrier_hz * (x * vx + y * vy + h * vz) / (k.c_mps * d)
    return elev, azim, delay, doppler


@jitable(inline="always")
def plane_noise_variances(x, y, h, k):
    """Noise variances σ_φ², σ_θ², σ_τ², σ_μ² at relative position (x, y), altitude h.

    Eq. ``measuresigma`` / ``predMeaNoiVar`` extended by the azimuth: true variances at the
    true state, predicted ones at the prediction. σ_θ² is +inf at ρ = 0 (under NumPy
    semantics; use :func:`plane_information_weights` for the weights).

    Returns
    -------
    var_elev_rad2, var_azim_rad2, var_delay_s2, var_doppler_hz2 : array_like
    """
    rho2 = x * x + y * y
    d2 = rho2 + h * h
    d4 = d2 * d2
    d6 = d4 * d2
    return (k.var_scale_1 * d6 / (h * h), k.var_scale_4 * d6 / rho2, k.var_scale_2 * d4,
            k.var_scale_3 * d4)


@jitable(inline="always")
def plane_information_weights(x, y, h, k):
    """Inverse variances 1/σ_φ², 1/σ_θ², 1/σ_τ², 1/σ_μ² (0 for the azimuth at ρ = 0).

    Returns
    -------
    w_elev, w_azim, w_delay, w_doppler : array_like
        In rad⁻², rad⁻², s⁻², Hz⁻².
    """
    rho2 = x * x + y * y
    d2 = rho2 + h * h
    d4 = d2 * d2
    i6 = 1.0 / (d4 * d2)
    return (h * h * i6 / k.var_scale_1, rho2 * i6 / k.var_scale_4, 1.0 / (k.var_scale_2 * d4),
            1.0 / (k.var_scale_3 * d4))


@jitable(inline="always")
def plane_jacobian_terms(x, y, vx, vy, h, vz, k):
    """Non-zero entries of the measurement Jacobian at (x, y, v_x, v_y), altitude h.

    See the module docstring for the formulas; at ρ = 0 the radial direction is taken as
    u = (1, 0) and the azimuth row is 0.

    Returns
    -------
    PlaneJacobian
    """
    rho2 = x * x + y * y
    rho = np.sqrt(rho2)
    d2 = rho2 + h * h
    d = np.sqrt(d2)
    pos = rho > 0.0
    inv_rho = 1.0 / rho if pos else 0.0
    ux = x * inv_rho if pos else 1.0
    uy = y * inv_rho
    e = -h / d2
    t = 2.0 * rho / (k.c_mps * d)
    g = x * vx + y * vy + h * vz
    f = -2.0 * k.carrier_hz / (k.c_mps * d)
    return PlaneJacobian(
        e * ux, e * uy,
        -uy * inv_rho, ux * inv_rho,
        t * ux, t * uy,
        f * (vx - g * x / d2), f * (vy - g * y / d2),
        f * x, f * y,
    )


@jitable
def plane_fisher_from_terms(jt, w_elev, w_azim, w_delay, w_dopp):
    """Measurement Fisher information J = Σ_i w_i h_iᵀ h_i from the Jacobian entries ``jt``
    (:class:`PlaneJacobian`) and the information weights w_i = 1/σ_i² (elevation, azimuth,
    delay, Doppler; :func:`plane_information_weights`).

    The one assembly of J for the filter (:mod:`uavisac.estimation.ekf_plane`) and the bounds
    (:func:`uavisac.bounds.plane.plane_fisher_information`).

    Returns
    -------
    Sym4
        Upper triangle of J in state order (x, y, v_x, v_y); m⁻², m⁻¹(m/s)⁻¹, (m/s)⁻².
    """
    ax = jt.elev_x * w_elev
    ay = jt.elev_y * w_elev
    bx = jt.azim_x * w_azim
    by = jt.azim_y * w_azim
    cx = jt.delay_x * w_delay
    cy = jt.delay_y * w_delay
    mx = jt.dopp_x * w_dopp
    my = jt.dopp_y * w_dopp
    mvx = jt.dopp_vx * w_dopp
    mvy = jt.dopp_vy * w_dopp
    return Sym4(
        ax * jt.elev_x + bx * jt.azim_x + cx * jt.delay_x + mx * jt.dopp_x,
        ax * jt.elev_y + bx * jt.azim_y + cx * jt.delay_y + mx * jt.dopp_y,
        mx * jt.dopp_vx,
        mx * jt.dopp_vy,
        ay * jt.elev_y + by * jt.azim_y + cy * jt.delay_y + my * jt.dopp_y,
        my * jt.dopp_vx,
        my * jt.dopp_vy,
        mvx * jt.dopp_vx,
        mvx * jt.dopp_vy,
        mvy * jt.dopp_vy,
    )


def plane_jacobian(x, y, vx, vy, h, vz, k) -> np.ndarray:
    """Measurement Jacobian of the plane geometry as an array of shape (..., 4, 4).

    Rows: elevation (rad), azimuth (rad), delay (s), Doppler (Hz); columns x, y (m),
    v_x, v_y (m/s). Python convenience over :func:`plane_jacobian_terms` (broadcasts).
    """
    arrs = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, y, vx, vy, h, vz)))
    out = np.zeros(arrs[0].shape + (4, 4))
    it = np.nditer(arrs[0], flags=["multi_index"])
    for _ in it:
        i = it.multi_index
        j = plane_jacobian_terms(*(float(a[i]) for a in arrs), k)
        out[i] = [[j.elev_x, j.elev_y, 0.0, 0.0], [j.azim_x, j.azim_y, 0.0, 0.0],
                  [j.delay_x, j.delay_y, 0.0, 0.0], [j.dopp_x, j.dopp_y, j.dopp_vx, j.dopp_vy]]
    return out


__all__ = ["PlaneJacobian", "plane_fisher_from_terms", "plane_information_weights",
           "plane_jacobian",
           "plane_jacobian_terms", "plane_measurement", "plane_noise_variances", "wrap_angle",
           "wrap_angle_scalar"]
