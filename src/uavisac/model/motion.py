"""Constant-velocity state evolution of the relative state (paper eq. ``SEmodel``).

x_n = G x_{n-1} - u_{A,n} + z_{s,n},   z_{s,n} ~ N(0, Q_s),

with x = [relative position (object - UAV), relative velocity] and
u_{A,n} = [(v_{A,n} - v_{A,n-1}) ΔT, v_{A,n} - v_{A,n-1}].
"""

from __future__ import annotations

import numpy as np


def transition_matrix(slot_s: float) -> np.ndarray:
    """State transition matrix G = [[1, ΔT], [0, 1]] (below eq. ``SEmodel``).

    Parameters
    ----------
    slot_s : float
        Slot length ΔT, s.
    """
    return np.array([[1.0, slot_s], [0.0, 1.0]])


def process_noise_cov(slot_s: float, process_noise: float) -> np.ndarray:
    """Process-noise covariance Q_s = q~ [[ΔT³/3, ΔT²/2], [ΔT²/2, ΔT]] (below ``SEmodel``).

    Parameters
    ----------
    slot_s : float
        Slot length ΔT, s.
    process_noise : float
        Intensity q~, m²/s³.

    Returns
    -------
    ndarray, shape (2, 2)
        Covariance in [m², m²/s; m²/s, m²/s²].
    """
    dt = slot_s
    return process_noise * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])


def control_input(uav_vel_new_mps, uav_vel_old_mps, slot_s: float):
    """UAV motion increment u_{A,n} of eq. ``SEmodel`` as a tuple (position, velocity) part.

    Returns
    -------
    tuple of array_like
        ((v_new - v_old) ΔT [m], v_new - v_old [m/s]).
    """
    dv = uav_vel_new_mps - uav_vel_old_mps
    return dv * slot_s, dv
