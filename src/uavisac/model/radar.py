"""Radar measurement model (paper eqs. ``MeasurementModel``, ``measuresigma``,
``predMeaNoiVar`` and ``formu::Hne``).

The measurement of a relative state x = [x, v] (x = object - UAV along the path, m; v the
relative velocity, m/s) at altitude H is

    y = h(x) + z,  h(x) = [φ, τ, μ] = [atan2(H, x), 2 d / c, -2 f_c v x / (c d)],
    d = sqrt(x² + H²),

with independent Gaussian noise z_i ~ N(0, σ_i²).

The elevation is written ``atan2(H, x)`` in (0, π): it equals the paper's arctan(H/x) for
x > 0, is defined for x < 0 and is continuous (π/2) where the object passes under the UAV.
Its derivative is -H / d², the negative of the paper's printed ι (see ``docs/errata.md``).
"""

from __future__ import annotations

import numpy as np

from uavisac._jit import jitable


@jitable(inline="always")
def measurement(x, v, k):
    """Noise-free measurement h(x) of eq. ``MeasurementModel``.

    Parameters
    ----------
    x : array_like
        Relative position, m.
    v : array_like
        Relative velocity, m/s.
    k : ModelConstants
        Model constants (altitude_m, carrier_hz, c_mps used).

    Returns
    -------
    elevation_rad, delay_s, doppler_hz : array_like
        Elevation angle in (0, π) rad, round-trip delay s, Doppler shift Hz.
    """
    h = k.altitude_m
    d = np.sqrt(x * x + h * h)
    elev = np.arctan2(h, x)
    delay = 2.0 * d / k.c_mps
    doppler = -2.0 * k.carrier_hz * v * x / (k.c_mps * d)
    return elev, delay, doppler


@jitable(inline="always")
def jacobian_terms(x, v, k):
    """Entries of the measurement Jacobian H_n (eq. ``formu::Hne``, corrected sign of ι).

    H_n = [[ι, 0], [κ, 0], [ζ, ν]] (rows: elevation, delay, Doppler; columns: x, v) with

        ι = ∂φ/∂x = -H / d²                (the paper prints +H / d²: erratum E1)
        κ = ∂τ/∂x = 2 x / (c d)
        ζ = ∂μ/∂x = -2 f_c v H² / (c d³)
        ν = ∂μ/∂v = -2 f_c x / (c d)

    Parameters
    ----------
    x, v : array_like
        Relative position (m) and velocity (m/s).
    k : ModelConstants
        Model constants.

    Returns
    -------
    iota, kappa, zeta, nu : array_like
        In rad/m, s/m, Hz/m and Hz/(m/s).
    """
    h = k.altitude_m
    d2 = x * x + h * h
    d = np.sqrt(d2)
    iota = -h / d2
    kappa = 2.0 * x / (k.c_mps * d)
    zeta = -2.0 * k.carrier_hz * v * h * h / (k.c_mps * d2 * d)
    nu = -2.0 * k.carrier_hz * x / (k.c_mps * d)
    return iota, kappa, zeta, nu


def jacobian(x, v, k) -> np.ndarray:
    """Measurement Jacobian H_n as an array of shape (..., 3, 2) (eq. ``formu::Hne``).

    Rows: elevation (rad), delay (s), Doppler (Hz); columns: position (m), velocity (m/s).
    """
    x, v = np.broadcast_arrays(np.asarray(x, float), np.asarray(v, float))
    iota, kappa, zeta, nu = jacobian_terms(x, v, k)
    zero = np.zeros_like(iota)
    return np.stack(
        [np.stack([iota, zero], -1), np.stack([kappa, zero], -1), np.stack([zeta, nu], -1)],
        -2,
    )


@jitable(inline="always")
def noise_variances(x, k):
    """Measurement-noise variances σ_1², σ_2², σ_3² at relative position x.

    Implements eq. ``measuresigma``,

        σ_1² = a_1² σ² / (P_A N_sym N_t N_r G_r sin² φ),
        σ_i² = a_i² σ² / (P_A N_sym N_t N_r G_r),  i = 2, 3,   G_r = β_r / d⁴,

    which, with sin φ = H / d, is the same expression as the predicted variances of eq.
    ``predMeaNoiVar`` evaluated at the predicted position: σ_1² ∝ d⁶ / H², σ_{2,3}² ∝ d⁴.
    Evaluated at the true x it gives the true variances, at x̆ the predicted ones.

    Parameters
    ----------
    x : array_like
        Relative position, m.
    k : ModelConstants
        Model constants (var_scale_i = a_i² σ² / (P_A N_sym N_t N_r β_r)).

    Returns
    -------
    var_elev_rad2, var_delay_s2, var_doppler_hz2 : array_like
    """
    h = k.altitude_m
    d2 = x * x + h * h
    d4 = d2 * d2
    return k.var_scale_1 * d4 * d2 / (h * h), k.var_scale_2 * d4, k.var_scale_3 * d4


@jitable(inline="always")
def fisher_constants(altitude_m, k):
    """The constants of the measurement Fisher information at altitude H (one source for the
    line design and the plane bounds).

    With s = x² + H² (line; the plane's ρ² + H²) and c_i = ``var_scale_i`` (eqs.
    ``formu::Hne``, ``predMeaNoiVar``): ι²/σ1² = K1 s⁻⁵, κ²/σ2² = K2 x² s⁻³,
    ν²/σ3² = K3 x² s⁻³ and ζ²/σ3² = K3 H⁴ v² s⁻⁵, where

        K1 = H⁴ / c1,   K2 = 4 / (c² c2),   K3 = 4 f_c² / (c² c3).

    Parameters
    ----------
    altitude_m : float
        UAV altitude H, m (the line's ``k.altitude_m``; the plane's altitude of the slot).
    k : ModelConstants
        Uses c_mps, carrier_hz and var_scale_1..3.

    Returns
    -------
    h2, k1, k2, k3 : float
        H² (m²), K1 (m⁸), K2 (m²), K3 (m² s²); radians counted as 1.
    """
    h2 = altitude_m * altitude_m
    cc = k.c_mps * k.c_mps
    k1 = h2 * h2 / k.var_scale_1
    k2 = 4.0 / (cc * k.var_scale_2)
    k3 = 4.0 * k.carrier_hz * k.carrier_hz / (cc * k.var_scale_3)
    return h2, k1, k2, k3
