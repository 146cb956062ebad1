"""System model of paper Sec. II: state evolution, radar measurements, communication link.

All functions are pure and vectorised: they take NumPy arrays (or floats) of relative states
and a :class:`uavisac.params.ModelConstants`, broadcast like NumPy ufuncs, and are written in
the subset of NumPy that numba compiles, so the Monte Carlo engine calls the very same code.
"""

from uavisac.model.communication import qos_radius, rate_bps_hz, snr
from uavisac.model.motion import process_noise_cov, transition_matrix
from uavisac.model.radar import (
    jacobian,
    jacobian_terms,
    measurement,
    noise_variances,
)

__all__ = [
    "jacobian",
    "jacobian_terms",
    "measurement",
    "noise_variances",
    "process_noise_cov",
    "qos_radius",
    "rate_bps_hz",
    "snr",
    "transition_matrix",
]
