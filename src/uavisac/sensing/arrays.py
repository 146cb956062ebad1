"""Antenna arrays: the paper's ULA steering vectors (line) and a uniform planar array (plane).

Line geometry (paper Sec. II-B): half-wavelength ULAs along the direction of motion with
element positions p_m = (N − 1)/2 − m, m = 0..N−1 (in half wavelengths, centred), and

    a(φ) = [e^{jπ(N_t−1)cos φ/2}, ..., e^{−jπ(N_t−1)cos φ/2}]ᵀ,   a_m(φ) = e^{jπ p_m cos φ},

b(φ) the same with N_r elements. The transmit beam steered at a predicted elevation φ̆ is
f = a(φ̆)/√N_t (‖f‖ = 1); the two-way array gain of an object at φ is

    |a(φ)ᴴ f|² N_r,

N_t N_r when the beam is aligned (φ = φ̆), less when it is not.

Plane geometry: a horizontal uniform planar array facing down, M_x × M_y elements with
M_x M_y = N and M_y the largest divisor of N not above √N (32 → 8 × 4; a perfect square
gives a square array). Element (i, l) (index m = i M_y + l) sits at (p_x, p_y) =
((M_x − 1)/2 − i, (M_y − 1)/2 − l) half wavelengths; the x axis of the array is the x axis
of the plane. An object at elevation φ (below the horizon) and azimuth θ has direction
cosines (u_x, u_y) = cos φ (cos θ, sin θ) and

    a_m(φ, θ) = e^{jπ (p_x u_x + p_y u_y)}.

With M_y = 1 and θ = 0 this is the line's ULA.
"""

from __future__ import annotations

import math

import numpy as np

from uavisac.params import ParameterError


def _check_count(name: str, n) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= 1024:
        raise ParameterError(f"parameter {name}={n!r} out of range; allowed: integer in "
                             "[1, 1024]")
    return int(n)


def ula_positions(n_elements: int) -> np.ndarray:
    """Element positions p_m = (N − 1)/2 − m of a centred ULA, in half wavelengths.

    Parameters
    ----------
    n_elements : int
        N, number of elements (1..1024).

    Returns
    -------
    numpy.ndarray
        Shape (N,), half wavelengths (dimensionless).
    """
    n = _check_count("n_elements", n_elements)
    return (n - 1) / 2.0 - np.arange(n, dtype=float)


def ula_steering(elevation_rad, n_elements: int) -> np.ndarray:
    """The paper's ULA steering vector a(φ) (or b(φ)), a_m = e^{jπ p_m cos φ}.

    Parameters
    ----------
    elevation_rad : array_like
        Elevation φ, rad (any shape S).
    n_elements : int
        N.

    Returns
    -------
    numpy.ndarray
        Complex, shape S + (N,).
    """
    p = ula_positions(n_elements)
    u = np.cos(np.asarray(elevation_rad, dtype=float))[..., None]
    return np.exp(1j * np.pi * p * u)


def upa_layout(n_elements: int) -> tuple[int, int]:
    """(M_x, M_y) of the planar array with N elements: M_y the largest divisor ≤ √N.

    Parameters
    ----------
    n_elements : int
        N (1..1024).

    Returns
    -------
    tuple of int
        (M_x, M_y), M_x M_y = N, M_x ≥ M_y.
    """
    n = _check_count("n_elements", n_elements)
    my = max(d for d in range(1, math.isqrt(n) + 1) if n % d == 0)
    return n // my, my


def upa_positions(n_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """Element positions (p_x, p_y) of the planar array, half wavelengths, each shape (N,)."""
    mx, my = upa_layout(n_elements)
    px = np.repeat((mx - 1) / 2.0 - np.arange(mx, dtype=float), my)
    py = np.tile((my - 1) / 2.0 - np.arange(my, dtype=float), mx)
    return px, py


def upa_steering(elevation_rad, azimuth_rad, n_elements: int) -> np.ndarray:
    """Planar-array steering vector a_m(φ, θ) = e^{jπ cos φ (p_x cos θ + p_y sin θ)}.

    Parameters
    ----------
    elevation_rad, azimuth_rad : array_like
        φ (rad, from the horizontal, downwards) and θ (rad), broadcast to a shape S.
    n_elements : int
        N.

    Returns
    -------
    numpy.ndarray
        Complex, shape S + (N,).
    """
    px, py = upa_positions(n_elements)
    phi = np.asarray(elevation_rad, dtype=float)[..., None]
    theta = np.asarray(azimuth_rad, dtype=float)[..., None]
    return np.exp(1j * np.pi * np.cos(phi) * (px * np.cos(theta) + py * np.sin(theta)))


def steering(n_elements: int, elevation_rad, azimuth_rad=None) -> np.ndarray:
    """The line's ULA (``azimuth_rad`` None) or the plane's UPA steering vector."""
    if azimuth_rad is None:
        return ula_steering(elevation_rad, n_elements)
    return upa_steering(elevation_rad, azimuth_rad, n_elements)


def transmit_beam(n_tx: int, elevation_rad, azimuth_rad=None) -> np.ndarray:
    """Transmit beam f = a(φ̆)/√N_t steered at a predicted direction (‖f‖ = 1).

    Parameters
    ----------
    n_tx : int
        N_t.
    elevation_rad, azimuth_rad : array_like
        The predicted direction φ̆ (and θ̆ in the plane), rad.

    Returns
    -------
    numpy.ndarray
        Complex, shape S + (N_t,).
    """
    return steering(n_tx, elevation_rad, azimuth_rad) / math.sqrt(_check_count("n_tx", n_tx))


def transmit_gain(beam, n_tx: int, elevation_rad, azimuth_rad=None):
    """The transmit array's power gain |a(φ)ᴴ f|² toward the object (N_t when aligned)."""
    a = steering(n_tx, elevation_rad, azimuth_rad)
    return np.abs(np.sum(np.conj(a) * beam, axis=-1)) ** 2
