"""Downlink communication link (paper Sec. II-B-3 and constraint ``opt-cstrt-a``).

SNR_C = P_A N_t G_c / σ_C²,  G_c = λ² / (16 π² d²),  R = log2(1 + SNR_C),
and the QoS region R >= γ_C is ``|x|`` <= x_c with
x_c = (P_A λ² N_t / (16 π² σ_C² (2^γ_C - 1)) - H²)^(1/2)   (below ``opt-obj-1k``).
"""

from __future__ import annotations

import numpy as np

from uavisac import params as _params
from uavisac._jit import jitable


@jitable
def snr(x, k):
    """Receive SNR of the device (linear) at relative position x, m."""
    h = k.altitude_m
    return k.snr_const_m2 / (x * x + h * h)


@jitable
def rate_bps_hz(x, k):
    """Achievable rate R = log2(1 + SNR_C), bps/Hz, at relative position x, m."""
    return np.log2(1.0 + snr(x, k))


#: QoS radius x_c from the gain 2^γ_C − 1 at altitude H (kernel): the one source is
#: :func:`uavisac.params.qos_radius_from_gain` (which :class:`~uavisac.params.SystemParams`
#: needs without importing the model), registered here for compiled code.
qos_radius_from_gain = jitable(_params.qos_radius_from_gain)


@jitable
def rate_from_distance(d2, k):
    """Achievable rate log2(1 + snr_const_m2 / d²), bps/Hz, at squared distance d² (m²).

    The form of the plane geometry, whose altitude varies per slot.
    """
    return np.log2(1.0 + k.snr_const_m2 / d2)


def qos_radius(snr_const_m2: float, altitude_m: float, rate_threshold_bps_hz: float) -> float:
    """QoS radius x_c: the largest ``|x|`` with R(x) >= γ_C, m (inf for γ_C = 0, nan if none)."""
    return float(qos_radius_from_gain(snr_const_m2, 2.0**rate_threshold_bps_hz - 1.0,
                                      altitude_m))
