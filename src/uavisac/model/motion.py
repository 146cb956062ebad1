"""Constant-velocity state evolution of the relative state (paper eq. ``SEmodel``).

x_n = G x_{n-1} - u_{A,n} + z_{s,n},   z_{s,n} ~ N(0, Q_s),

with x = [relative position (object - UAV), relative velocity] and
u_{A,n} = [(v_{A,n} - v_{A,n-1}) ΔT, v_{A,n} - v_{A,n-1}].

The prediction kernels (:func:`predict_state`, :func:`predict_cov`, :func:`plane_predict_cov`)
are the one source of x̆ = G x − u_A and M_p = G M Gᵀ + Q_s for the filters
(:mod:`uavisac.estimation`) and the PCRB recursions (:mod:`uavisac.bounds`), which both
import them from here; :func:`inverse_2x2` is their shared 2 × 2 inverse.
"""

from __future__ import annotations

import numpy as np

from uavisac._jit import jitable
from uavisac.sym4 import Sym4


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


@jitable
def predict_state(x, v, dpos_m, dvel_mps, k):
    """State prediction x̆ = G x − u_A of eq. ``SEmodel`` (without noise) on one axis.

    Parameters
    ----------
    x, v : float
        Relative position (m) and velocity (m/s) of the previous slot.
    dpos_m, dvel_mps : float
        Control input u_{A,n} = ((v_{A,n} − v_{A,n−1}) ΔT, v_{A,n} − v_{A,n−1}), m and m/s.
    k : ModelConstants
        Uses slot_s.

    Returns
    -------
    xp, vp : float
        Predicted relative position (m) and velocity (m/s).
    """
    dt = k.slot_s
    xp = x + dt * v - dpos_m
    vp = v - dvel_mps
    return xp, vp


@jitable
def predict_cov(m11, m12, m22, k):
    """Covariance prediction M_p = G M Gᵀ + Q_s of eq. ``SEmodel`` on one axis.

    Parameters
    ----------
    m11, m12, m22 : float
        MSE matrix M of the previous slot (m², m²/s, m²/s²).
    k : ModelConstants
        Uses slot_s and process_noise.

    Returns
    -------
    p11, p12, p22 : float
        M_p (m², m²/s, m²/s²).
    """
    dt = k.slot_s
    q = k.process_noise
    p11 = m11 + 2.0 * dt * m12 + dt * dt * m22 + q * dt * dt * dt / 3.0
    p12 = m12 + dt * m22 + q * dt * dt / 2.0
    p22 = m22 + q * dt
    return p11, p12, p22


@jitable
def plane_predict_cov(m, k):
    """Covariance prediction M_p = G M Gᵀ + Q_s of the plane state s = [x, y, v_x, v_y].

    Each horizontal axis is :func:`predict_cov`; the cross-axis block
    C = cov((x, v_x), (y, v_y)) moves by G C Gᵀ (Q_s has no cross terms).

    Parameters
    ----------
    m : Sym4
        MSE matrix M of the previous slot (m², m²/s, m²/s²), state order (x, y, v_x, v_y).
    k : ModelConstants
        Uses slot_s and process_noise.

    Returns
    -------
    Sym4
        M_p.
    """
    dt = k.slot_s
    p00, p02, p22 = predict_cov(m.m00, m.m02, m.m22, k)
    p11, p13, p33 = predict_cov(m.m11, m.m13, m.m33, k)
    p03 = m.m03 + dt * m.m23
    p12 = m.m12 + dt * m.m23
    p01 = m.m01 + dt * (m.m03 + m.m12) + dt * dt * m.m23
    return Sym4(p00, p01, p02, p03, p11, p12, p13, p22, m.m23, p33)


@jitable
def inverse_2x2(a, b, d):
    """Inverse of the symmetric 2 × 2 matrix [[a, b], [b, d]] as (i11, i12, i22)."""
    det = a * d - b * b
    return d / det, -b / det, a / det
