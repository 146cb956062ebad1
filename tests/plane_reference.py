"""Independent references for the plane geometry's tests (not collected: no ``test_``).

The plane measurement and its noise variances written from issue 8 and eq. ``measuresigma``
in mpmath, from the raw SystemParams fields (never from uavisac.model).
"""

from __future__ import annotations

import mpmath


def mp_plane_model(params):
    """h(s; H, v_z) and σ²(s; H) of the plane in mpmath from the raw parameters.

    σ_φ² = a1² / (K' G_r sin²φ), σ_θ² = a4² / (K' G_r cos²φ), σ_τ,μ² = a_i² / (K' G_r),
    G_r = β_r / d⁴, K' = P_A N_sym N_t N_r / σ² (eq. measuresigma with the planar array).
    """
    mpf = mpmath.mpf
    c = mpf(300000000)
    fc = mpf(params.carrier_hz)

    def dbm_w(p):
        return mpf(10) ** ((mpf(p) - 30) / 10)

    lam = c / fc
    beta_r = lam**2 * mpf(params.rcs_m2) / (64 * mpmath.pi**3)
    k0 = (dbm_w(params.tx_power_dbm) * params.n_symbols * params.n_tx * params.n_rx
          / dbm_w(params.radar_noise_dbm))
    a1, a2, a3, a4 = (mpf(params.a1), mpf(params.a2), mpf(params.a3), mpf(params.a4))

    def h(s, H, vz, ref=None):
        """Measurement; the azimuth is taken continuous around the direction ``ref``."""
        x, y, vx, vy = s
        rho = mpmath.sqrt(x * x + y * y)
        d = mpmath.sqrt(x * x + y * y + H * H)
        if ref is None:
            az = mpmath.atan2(y, x)
        else:
            xr, yr = ref
            az = mpmath.atan2(yr, xr) + mpmath.atan2(xr * y - yr * x, xr * x + yr * y)
        return [mpmath.atan2(H, rho), az, 2 * d / c, -2 * fc * (x * vx + y * vy + H * vz) / (c * d)]

    def var(s, H):
        x, y = s[0], s[1]
        d2 = x * x + y * y + H * H
        gr = beta_r / d2**2
        return [a1**2 / (k0 * gr * (H * H / d2)), a4**2 / (k0 * gr * ((x * x + y * y) / d2)),
                a2**2 / (k0 * gr), a3**2 / (k0 * gr)]

    return h, var
