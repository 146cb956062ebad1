"""Cramér–Rao bounds of the echo, and the a_i of eq. ``measuresigma`` they imply.

Signal of one slot (N_r receive antennas × N_sym resource elements; :mod:`.echo`):

    s = α c(φ[, θ]) ⊗ w(τ, μ),   c = b(φ) (a(φ)ᴴ f),

with α the unknown complex amplitude (√(P_A G_r) and the channel phase e^{−j4πd/λ}), f the
transmit beam, w the waveform template (:mod:`.waveforms`) and white noise of variance σ².
The Fisher information of η = (φ, [θ,] τ, μ) with α a nuisance parameter is

    F = (2|α|²/σ²) Re(Dᴴ P⊥ D),   D = [∂s/∂η_i]/α,   P⊥ = I − s sᴴ/‖s‖²

(:func:`fisher_matrix`; evaluated from the Kronecker structure). With an aligned beam and
centred arrays and grids, F is diagonal and, with the paper's SNR = |α|² N_sym N_t N_r / σ²,

    CRB_φ = a_1² / (SNR sin² φ),   a_1² = 6 / (π² (N_r² − 1))            (line, ULA)
    CRB_τ = a_2² / SNR,            a_2  = 1 / (2√2 π β)                  (β RMS bandwidth)
    CRB_μ = a_3² / SNR,            a_3  = 1 / (2√2 π T_rms)              (T_rms RMS duration)

and, in the plane with the M_x × M_y array and the object at azimuth θ = 0,

    CRB_φ = a_1² / (SNR sin² φ),   a_1² = 6 / (π² (M_x² − 1)),
    CRB_θ = a_4² / (SNR cos² φ),   a_4² = 6 / (π² (M_y² − 1))

(exact at every θ for a square array; for M_x ≠ M_y the angle information depends on θ).
These are the forms of eq. ``measuresigma`` (σ_1² ∝ 1/sin²φ) and of the plane's azimuth
(σ_θ² ∝ 1/cos²φ, :mod:`uavisac.model.plane`): :func:`a_constants`.
"""

from __future__ import annotations

import math

import numpy as np

from uavisac.sensing.arrays import ula_positions, upa_layout, upa_positions
from uavisac.sensing.waveforms import Waveform

_TWO_SQRT2_PI = 2.0 * math.sqrt(2.0) * math.pi


def a_constants(waveform: Waveform, n_rx: int, geometry: str = "line") -> dict:
    """Closed-form a_1 (rad), a_2 (s), a_3 (Hz) and, in the plane, a_4 (rad).

    Parameters
    ----------
    waveform : Waveform
        Gives the RMS bandwidth and duration.
    n_rx : int
        N_r (the receive array does the angle estimation).
    geometry : str
        ``"line"`` (ULA) or ``"plane"`` (UPA, :func:`~uavisac.sensing.arrays.upa_layout`).

    Returns
    -------
    dict
        ``a1``, ``a2``, ``a3`` (and ``a4`` in the plane; inf for a one-row array).
    """
    out = {}
    if geometry == "plane":
        mx, my = upa_layout(n_rx)
        out["a1"] = _angle_a(mx)
        out["a4"] = _angle_a(my)
    else:
        out["a1"] = _angle_a(len(ula_positions(n_rx)))
    out["a2"] = 1.0 / (_TWO_SQRT2_PI * waveform.rms_bandwidth_hz)
    out["a3"] = 1.0 / (_TWO_SQRT2_PI * waveform.rms_duration_s)
    return out


def _angle_a(m: int) -> float:
    return math.inf if m < 2 else math.sqrt(6.0 / (math.pi**2 * (m * m - 1)))


def crb_closed_form(snr, elevation_rad, waveform: Waveform, n_rx: int,
                    geometry: str = "line") -> dict:
    """The aligned-beam CRBs of the closed forms above.

    Parameters
    ----------
    snr : array_like
        The paper's SNR (linear; the beam gain it assumes is N_t N_r).
    elevation_rad : array_like
        φ, rad.
    waveform, n_rx, geometry
        As in :func:`a_constants`.

    Returns
    -------
    dict
        ``elevation`` (rad²), ``delay`` (s²), ``doppler`` (Hz²) and, in the plane,
        ``azimuth`` (rad²), each broadcast to the shape of ``snr`` and ``elevation_rad``.
    """
    a = a_constants(waveform, n_rx, geometry)
    snr = np.asarray(snr, dtype=float)
    phi = np.asarray(elevation_rad, dtype=float)
    out = {"elevation": a["a1"] ** 2 / (snr * np.sin(phi) ** 2),
           "delay": a["a2"] ** 2 / snr * np.ones_like(phi),
           "doppler": a["a3"] ** 2 / snr * np.ones_like(phi)}
    if geometry == "plane":
        out["azimuth"] = a["a4"] ** 2 / (snr * np.cos(phi) ** 2)
    return out


def _array_derivatives(n: int, elevation_rad: float, azimuth_rad):
    """c = b (aᴴ f) and its derivatives w.r.t. φ (and θ); b and a share the layout."""
    if azimuth_rad is None:
        p = ula_positions(n)
        u = math.cos(elevation_rad)
        ph = np.pi * p * u
        dph = [-np.pi * p * math.sin(elevation_rad)]
    else:
        px, py = upa_positions(n)
        c, s = math.cos(azimuth_rad), math.sin(azimuth_rad)
        ph = np.pi * math.cos(elevation_rad) * (px * c + py * s)
        dph = [-np.pi * math.sin(elevation_rad) * (px * c + py * s),
               np.pi * math.cos(elevation_rad) * (-px * s + py * c)]
    return np.exp(1j * ph), [1j * d for d in dph]


def fisher_matrix(waveform: Waveform, n_tx: int, n_rx: int, beam, elevation_rad: float,
                  delay_s: float, doppler_hz: float, amplitude2_over_noise: float,
                  azimuth_rad: float | None = None) -> np.ndarray:
    """Fisher information of (φ, [θ,] τ, μ) for one slot, the amplitude a nuisance.

    Parameters
    ----------
    waveform : Waveform
    n_tx, n_rx : int
        N_t, N_r.
    beam : array_like
        Transmit beam f, shape (N_t,) (any direction: a misaligned beam loses gain and its
        angle derivative adds transmit-side information).
    elevation_rad, delay_s, doppler_hz : float
        The object's φ (rad), τ (s), μ (Hz).
    amplitude2_over_noise : float
        |α|²/σ² (per resource element and antenna, before the array gains).
    azimuth_rad : float, optional
        θ (rad): the plane's UPA; None: the line's ULA.

    Returns
    -------
    numpy.ndarray
        Shape (3, 3) (line: φ, τ, μ) or (4, 4) (plane: φ, θ, τ, μ); units rad, s, Hz.
    """
    beam = np.asarray(beam, dtype=complex)
    brx, dbrx = _array_derivatives(n_rx, elevation_rad, azimuth_rad)
    atx, datx = _array_derivatives(n_tx, elevation_rad, azimuth_rad)
    g = np.vdot(atx, beam)                                   # aᴴ f
    dg = [np.vdot(d * atx, beam) for d in datx]              # ∂(aᴴ f)
    c = brx * g
    dc = [d * brx * g + brx * dgi for d, dgi in zip(dbrx, dg, strict=True)]
    w, dw_tau, dw_mu = waveform.template_derivatives(delay_s, doppler_hz)
    # parameters: array-side (dc_i ⊗ w), waveform-side (c ⊗ dw)
    arr = [(x, w) for x in dc] + [(c, dw_tau), (c, dw_mu)]

    def inner(p, q):
        return np.vdot(p[0], q[0]) * np.vdot(p[1], q[1])

    s = (c, w)
    ss = inner(s, s).real
    q = np.array([inner(s, d) for d in arr])
    gram = np.array([[inner(d1, d2) for d2 in arr] for d1 in arr])
    f = gram - np.outer(np.conj(q), q) / ss
    return 2.0 * amplitude2_over_noise * f.real

