"""Waveforms of one slot: OFDM and single-carrier, normalised to the paper's SNR.

Normalisation (paper eqs. ``measuresigma`` and the echo r_n(t)): each of the N_sym resource
elements of a slot carries a unit-modulus symbol (|s|² = 1) sent with power P_A, and the
receiver noise has variance σ² per element and antenna. An object at distance d with an
aligned beam then returns the energy P_A N_sym N_t N_r G_r (G_r = β_r/d⁴) over the slot,
and the paper's SNR is

    SNR = P_A N_sym N_t N_r G_r / σ²                                      (total, per slot)

with N_sym the number of resource elements (:attr:`Waveform.resource_elements`).

After the known symbols are removed, each waveform is a *template* w(τ, μ) of N_sym complex
samples with Σ|w|² = N_sym (:meth:`Waveform.template`):

* :class:`Ofdm` (K subcarriers, spacing Δf, M symbols of duration T_s = 1/Δf, no cyclic
  prefix counted; elements in time order, symbol by symbol: index m K + k):
  w[k, m] = e^{−j2π f_k τ} e^{j2π t_m μ} with centred f_k = (k − (K−1)/2) Δf and
  t_m = (m − (M−1)/2) T_s (the standard OFDM-radar model after element-wise division by
  the symbols, Braun et al. 2010; the Doppler inside one symbol — inter-carrier
  interference — is neglected, valid for |μ| ≪ Δf). RMS bandwidth Δf √((K²−1)/12), RMS
  duration T_s √((M²−1)/12); unambiguous delay 1/Δf, Doppler |μ| < Δf/2.
* :class:`SingleCarrier` (bandwidth B = symbol rate, N symbols): seeded QPSK symbols s[n],
  the delay a band-limited cyclic shift (ideal Nyquist pulses: s_τ = IDFT(S_k e^{−j2π f_k τ})),
  the Doppler e^{j2π t_n μ} at each sample t_n = (n − (N−1)/2)/B (the envelope's Doppler
  compression neglected). Nominal RMS bandwidth B √((N²−1)/12)/N (a flat spectrum), RMS
  duration √((N²−1)/12)/B; unambiguous delay N/B, Doppler |μ| < B/2.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from uavisac.params import ParameterError

#: Largest number of resource elements of one slot (the range of ``n_symbols``).
MAX_RESOURCE_ELEMENTS = 100_000_000


def _check_int(name: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise ParameterError(f"parameter {name}={value!r} out of range; allowed: integer in "
                             f"[{lo}, {hi}]")
    return int(value)


def _check_pos(name: str, value, hi: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(f"parameter {name}={value!r} is not a number; allowed: "
                             f"(0, {hi:g}] {unit}")
    v = float(value)
    if not (math.isfinite(v) and 0.0 < v <= hi):
        raise ParameterError(f"parameter {name}={value!r} out of range; allowed: (0, {hi:g}] "
                             f"{unit}")
    return v


class Waveform:
    """Common interface of the waveforms (see the module docstring)."""

    kind: str = ""

    @property
    def resource_elements(self) -> int:
        """N_sym, the resource elements of one slot (the paper's N_sym)."""
        raise NotImplementedError

    @property
    def rms_bandwidth_hz(self) -> float:
        """Nominal RMS bandwidth β, Hz (the delay CRB is 1/(8π² β² SNR))."""
        raise NotImplementedError

    @property
    def rms_duration_s(self) -> float:
        """Nominal RMS duration T_rms, s (the Doppler CRB is 1/(8π² T_rms² SNR))."""
        raise NotImplementedError

    @property
    def unambiguous_delay_s(self) -> float:
        """Largest delay the matched filter tells apart from 0, s (delays are in [0, this))."""
        raise NotImplementedError

    @property
    def unambiguous_doppler_hz(self) -> float:
        """Dopplers are unambiguous in (−this, this), Hz."""
        raise NotImplementedError

    def template(self, delay_s, doppler_hz) -> np.ndarray:
        """w(τ, μ): shape S + (N_sym,) for τ (s), μ (Hz) of a broadcast shape S."""
        raise NotImplementedError

    def template_derivatives(self, delay_s, doppler_hz):
        """(w, ∂w/∂τ (1/s), ∂w/∂μ (1/Hz)), each of shape S + (N_sym,) (analytic)."""
        raise NotImplementedError

    def check_target(self, delay_s, doppler_hz) -> None:
        """Refuse a delay or Doppler the waveform cannot measure unambiguously.

        Raises
        ------
        ParameterError
            Naming ``doppler_hz`` (or ``delay_s``), its value and the allowed range.
        """
        mu = np.abs(np.asarray(doppler_hz, dtype=float))
        lim = self.unambiguous_doppler_hz
        if not np.all(np.isfinite(mu)) or np.any(mu >= lim):
            bad = float(np.max(mu)) if np.all(np.isfinite(mu)) else float("nan")
            raise ParameterError(f"parameter doppler_hz={bad:g} beyond the unambiguous range "
                                 f"of the {self.kind} waveform; allowed: |doppler| < {lim:g} "
                                 "Hz")
        tau = np.asarray(delay_s, dtype=float)
        lim = self.unambiguous_delay_s
        if not np.all(np.isfinite(tau)) or np.any(tau < 0) or np.any(tau >= lim):
            raise ParameterError(f"parameter delay_s={float(np.max(tau)):g} beyond the "
                                 f"unambiguous range of the {self.kind} waveform; allowed: "
                                 f"[0, {lim:g}) s")

    def describe(self) -> dict:
        """The waveform's parameters and derived quantities (JSON-ready)."""
        d = {"kind": self.kind}
        d.update({f.name: getattr(self, f.name) for f in dataclasses.fields(self)})
        d.update(resource_elements=self.resource_elements,
                 rms_bandwidth_hz=self.rms_bandwidth_hz, rms_duration_s=self.rms_duration_s,
                 unambiguous_delay_s=self.unambiguous_delay_s,
                 unambiguous_doppler_hz=self.unambiguous_doppler_hz)
        return d


@dataclasses.dataclass(frozen=True)
class Ofdm(Waveform):
    """OFDM frame: ``subcarriers`` K, ``subcarrier_spacing_hz`` Δf (Hz), ``symbols`` M.

    Raises
    ------
    ParameterError
        For a count outside [1, 1e8], a spacing outside (0, 1e9] Hz, or K M > 1e8.
    """

    subcarriers: int
    subcarrier_spacing_hz: float
    symbols: int
    kind = "ofdm"

    def __post_init__(self):
        object.__setattr__(self, "subcarriers",
                           _check_int("subcarriers", self.subcarriers, 1, MAX_RESOURCE_ELEMENTS))
        object.__setattr__(self, "symbols",
                           _check_int("symbols", self.symbols, 1, MAX_RESOURCE_ELEMENTS))
        object.__setattr__(self, "subcarrier_spacing_hz",
                           _check_pos("subcarrier_spacing_hz", self.subcarrier_spacing_hz,
                                      1e9, "Hz"))
        n = self.subcarriers * self.symbols
        if n > MAX_RESOURCE_ELEMENTS:
            raise ParameterError(f"parameter subcarriers*symbols={n} out of range; allowed: "
                                 f"at most {MAX_RESOURCE_ELEMENTS} resource elements")

    @property
    def symbol_s(self) -> float:
        """OFDM symbol duration T_s = 1/Δf, s."""
        return 1.0 / self.subcarrier_spacing_hz

    @property
    def resource_elements(self) -> int:
        return self.subcarriers * self.symbols

    def frequencies_hz(self) -> np.ndarray:
        """Centred subcarrier frequencies f_k, Hz, shape (K,)."""
        k = self.subcarriers
        return (np.arange(k) - (k - 1) / 2.0) * self.subcarrier_spacing_hz

    def times_s(self) -> np.ndarray:
        """Centred symbol times t_m, s, shape (M,)."""
        m = self.symbols
        return (np.arange(m) - (m - 1) / 2.0) * self.symbol_s

    @property
    def rms_bandwidth_hz(self) -> float:
        return self.subcarrier_spacing_hz * math.sqrt((self.subcarriers**2 - 1) / 12.0)

    @property
    def rms_duration_s(self) -> float:
        return self.symbol_s * math.sqrt((self.symbols**2 - 1) / 12.0)

    @property
    def unambiguous_delay_s(self) -> float:
        return self.symbol_s

    @property
    def unambiguous_doppler_hz(self) -> float:
        return 0.5 * self.subcarrier_spacing_hz

    def _factors(self, delay_s, doppler_hz):
        tau = np.asarray(delay_s, dtype=float)[..., None]
        mu = np.asarray(doppler_hz, dtype=float)[..., None]
        ef = np.exp(-2j * np.pi * self.frequencies_hz() * tau)   # S + (K,)
        et = np.exp(2j * np.pi * self.times_s() * mu)             # S + (M,)
        return ef, et

    def template(self, delay_s, doppler_hz) -> np.ndarray:
        ef, et = self._factors(delay_s, doppler_hz)
        w = et[..., :, None] * ef[..., None, :]
        return w.reshape(w.shape[:-2] + (self.resource_elements,))

    def template_derivatives(self, delay_s, doppler_hz):
        ef, et = self._factors(delay_s, doppler_hz)
        f = self.frequencies_hz()
        t = self.times_s()
        shape = np.broadcast_shapes(ef.shape[:-1], et.shape[:-1]) + (self.resource_elements,)

        def flat(a, b):  # symbol-major: element m K + k is subcarrier k of symbol m
            return (b[..., :, None] * a[..., None, :]).reshape(shape)

        return (flat(ef, et), flat(-2j * np.pi * f * ef, et), flat(ef, 2j * np.pi * t * et))


@dataclasses.dataclass(frozen=True)
class SingleCarrier(Waveform):
    """Single-carrier frame: ``bandwidth_hz`` B (= symbol rate, Hz), ``symbols`` N, seeded
    QPSK symbols (``seed``).

    Raises
    ------
    ParameterError
        For N outside [1, 1e8] or B outside (0, 1e10] Hz.
    """

    bandwidth_hz: float
    symbols: int
    seed: int = 0
    kind = "single-carrier"

    def __post_init__(self):
        object.__setattr__(self, "symbols",
                           _check_int("symbols", self.symbols, 1, MAX_RESOURCE_ELEMENTS))
        object.__setattr__(self, "bandwidth_hz",
                           _check_pos("bandwidth_hz", self.bandwidth_hz, 1e10, "Hz"))
        _check_int("seed", self.seed, 0, 2**63 - 1)

    @property
    def resource_elements(self) -> int:
        return self.symbols

    def symbols_array(self) -> np.ndarray:
        """The slot's QPSK symbols s[n] (unit modulus), shape (N,)."""
        rng = np.random.default_rng(self.seed)
        q = rng.integers(0, 4, self.symbols)
        return np.exp(1j * (np.pi / 4 + np.pi / 2 * q))

    def spectrum(self) -> np.ndarray:
        """S_k = DFT(s), shape (N,) (NumPy's FFT order)."""
        return np.fft.fft(self.symbols_array())

    def frequencies_hz(self) -> np.ndarray:
        """Frequencies of the DFT bins, Hz, NumPy's FFT order, shape (N,)."""
        return np.fft.fftfreq(self.symbols, 1.0 / self.bandwidth_hz)

    def times_s(self) -> np.ndarray:
        """Centred sample times t_n, s, shape (N,)."""
        n = self.symbols
        return (np.arange(n) - (n - 1) / 2.0) / self.bandwidth_hz

    @property
    def rms_bandwidth_hz(self) -> float:
        n = self.symbols
        return self.bandwidth_hz * math.sqrt((n * n - 1) / 12.0) / n

    @property
    def rms_duration_s(self) -> float:
        n = self.symbols
        return math.sqrt((n * n - 1) / 12.0) / self.bandwidth_hz

    @property
    def unambiguous_delay_s(self) -> float:
        return self.symbols / self.bandwidth_hz

    @property
    def unambiguous_doppler_hz(self) -> float:
        return 0.5 * self.bandwidth_hz

    def template_derivatives(self, delay_s, doppler_hz):
        tau = np.asarray(delay_s, dtype=float)[..., None]
        mu = np.asarray(doppler_hz, dtype=float)[..., None]
        f = self.frequencies_hz()
        t = self.times_s()
        spec = self.spectrum() * np.exp(-2j * np.pi * f * tau)
        s_tau = np.fft.ifft(spec, axis=-1)
        ds_tau = np.fft.ifft(-2j * np.pi * f * spec, axis=-1)
        dop = np.exp(2j * np.pi * t * mu)
        w = s_tau * dop
        return w, ds_tau * dop, 2j * np.pi * t * w

    def template(self, delay_s, doppler_hz) -> np.ndarray:
        tau = np.asarray(delay_s, dtype=float)[..., None]
        mu = np.asarray(doppler_hz, dtype=float)[..., None]
        spec = self.spectrum() * np.exp(-2j * np.pi * self.frequencies_hz() * tau)
        return np.fft.ifft(spec, axis=-1) * np.exp(2j * np.pi * self.times_s() * mu)


#: ``kind`` of a ``[waveform]`` table -> its keys (besides ``kind``).
WAVEFORM_KEYS = {"ofdm": ("subcarriers", "subcarrier_spacing_hz", "symbols"),
                 "single-carrier": ("bandwidth_hz", "symbols")}


def waveform_from_mapping(table: Mapping) -> Waveform:
    """A waveform from a ``[waveform]`` table (``kind`` and the keys of :data:`WAVEFORM_KEYS`).

    Raises
    ------
    ParameterError
        For an unknown kind, a missing or unknown key, or a value out of range.
    """
    kind = table.get("kind")
    if kind not in WAVEFORM_KEYS:
        raise ParameterError(f"parameter waveform.kind={kind!r} unknown; allowed: "
                             f"{', '.join(WAVEFORM_KEYS)}")
    keys = WAVEFORM_KEYS[kind]
    for k in table:
        if k != "kind" and k not in keys:
            raise ParameterError(f"parameter waveform.{k} unknown for kind {kind!r}; allowed: "
                                 f"{', '.join(keys)}")
    missing = [k for k in keys if k not in table]
    if missing:
        raise ParameterError(f"parameter waveform.{missing[0]} missing for kind {kind!r}; "
                             f"required: {', '.join(keys)}")
    if kind == "ofdm":
        return Ofdm(table["subcarriers"], table["subcarrier_spacing_hz"], table["symbols"])
    return SingleCarrier(table["bandwidth_hz"], table["symbols"])


def paper_snr(tx_power_w, n_resource_elements, n_tx, n_rx, channel_gain, noise_w):
    """The paper's SNR P_A N_sym N_t N_r G_r / σ² (dimensionless, linear).

    Parameters
    ----------
    tx_power_w : float
        P_A, W.
    n_resource_elements : int
        N_sym.
    n_tx, n_rx : int
        N_t, N_r.
    channel_gain : array_like
        G_r = β_r / d⁴ (dimensionless).
    noise_w : float
        σ², W.
    """
    return tx_power_w * n_resource_elements * n_tx * n_rx * np.asarray(channel_gain) / noise_w


def implied_rms(a2_s: float, a3_hz: float) -> tuple[float, float]:
    """RMS bandwidth (Hz) and duration (s) that the constants a_2, a_3 stand for.

    From CRB_τ = 1/(8π² β² SNR) = a_2²/SNR and CRB_μ = 1/(8π² T_rms² SNR) = a_3²/SNR:
    β = 1/(2√2 π a_2), T_rms = 1/(2√2 π a_3).
    """
    k = 2.0 * math.sqrt(2.0) * math.pi
    return 1.0 / (k * a2_s), 1.0 / (k * a3_hz)


def implied_ofdm(a2_s: float, a3_hz: float, subcarrier_spacing_hz: float) -> dict:
    """The (real-valued) OFDM grid with spacing Δf whose a_2, a_3 are the given ones.

    K = √(12 (β/Δf)² + 1), M = √(12 (T_rms Δf)² + 1); their product is the grid's N_sym
    (≈ 12 β T_rms for large K, M whatever Δf).

    Returns
    -------
    dict
        ``rms_bandwidth_hz``, ``rms_duration_s``, ``subcarriers``, ``symbols``,
        ``resource_elements`` (floats).
    """
    beta, trms = implied_rms(a2_s, a3_hz)
    k = math.sqrt(12.0 * (beta / subcarrier_spacing_hz) ** 2 + 1.0)
    m = math.sqrt(12.0 * (trms * subcarrier_spacing_hz) ** 2 + 1.0)
    return {"rms_bandwidth_hz": beta, "rms_duration_s": trms, "subcarriers": k,
            "symbols": m, "resource_elements": k * m}
