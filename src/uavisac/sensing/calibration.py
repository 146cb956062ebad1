"""Monte Carlo calibration of the estimators over SNR: RMSE against √CRB, fitted a_i.

At each SNR of a grid (the paper's total SNR = P_A N_sym N_t N_r G_r / σ², :mod:`.waveforms`)
``trials`` echoes are synthesised (:mod:`.echo`) with an aligned beam, the object at a
random elevation within ±0.05 rad of ``elevation_deg`` (azimuth within ±0.02 rad of 0 in the
plane), a random delay in the middle half of the unambiguous range, a random Doppler within
±``max_doppler_hz``/2 and a random channel phase, and estimated (:mod:`.estimators`). Per
measurement:

* ``rmse`` and ``sqrt_crb`` per SNR (the closed-form CRB of :mod:`.crb` averaged over the
  trials' geometry);
* ``threshold_snr_db``: the highest grid SNR at which RMSE > 2 √CRB (None: none);
* ``a_fitted``: √(mean e² SNR g(φ)) over the trials of the SNRs at least 10 dB above the
  threshold (all SNRs if there is none), g = sin²φ (elevation), cos²φ (azimuth), 1 (delay,
  Doppler), so that an efficient estimator gives the closed-form a_i; ``a_ci``: its 95 %
  interval, n a²_fitted/a² ~ χ²_n for Gaussian errors;
* ``outlier_rate``: the fraction of those trials with |e| > 4 √CRB (6e-5 for Gaussian
  errors).
"""

from __future__ import annotations

import math

import numpy as np

from uavisac.params import ParameterError
from uavisac.sensing.arrays import transmit_beam
from uavisac.sensing.crb import a_constants, crb_closed_form
from uavisac.sensing.echo import DEFAULT_MEMORY_BYTES, EchoBatch, plan_blocks
from uavisac.sensing.estimators import estimate_slot
from uavisac.sensing.waveforms import Ofdm, Waveform, implied_ofdm, implied_rms

#: SNRs above the threshold from which the a_i are fitted, dB.
FIT_MARGIN_DB = 10.0
#: |error| / √CRB beyond which a trial counts as an outlier.
OUTLIER_SIGMAS = 4.0
#: The paper's constants (Sec. IV).
PAPER_A = {"a1": 1.0, "a2": 1.2e-7, "a3": 600.0}
#: Default search range of the single-carrier Doppler (2 f_c v / c at 30 GHz and 30 m/s), Hz.
DEFAULT_MAX_DOPPLER_HZ = 6000.0

A_KEY = {"elevation": "a1", "azimuth": "a4", "delay": "a2", "doppler": "a3"}


def measurements(geometry: str) -> tuple[str, ...]:
    """The measurements of a geometry, in output order."""
    if geometry == "plane":
        return ("elevation", "azimuth", "delay", "doppler")
    return ("elevation", "delay", "doppler")


def _errors(est, truth, waveform: Waveform) -> dict:
    e = {k: est[k] - truth[k] for k in est}
    if "azimuth" in e:
        e["azimuth"] = (e["azimuth"] + np.pi) % (2 * np.pi) - np.pi
    td = waveform.unambiguous_delay_s
    e["delay"] = (e["delay"] + td / 2) % td - td / 2
    if isinstance(waveform, Ofdm):
        fd = 2 * waveform.unambiguous_doppler_hz
        e["doppler"] = (e["doppler"] + fd / 2) % fd - fd / 2
    return e


def check_snr_grid(snr_db) -> np.ndarray:
    """The SNR grid (dB) as a sorted float array; refused if empty or not finite."""
    g = np.asarray(snr_db, dtype=float).ravel()
    if g.size == 0 or not np.all(np.isfinite(g)) or np.any(np.abs(g) > 200):
        raise ParameterError(f"parameter snr_db={list(np.atleast_1d(snr_db))!r} out of range; "
                             "allowed: finite values in [-200, 200] dB, at least one")
    return np.sort(g)


def run_calibration(waveform: Waveform, n_tx: int, n_rx: int, geometry: str = "line",
                    snr_db=tuple(range(-10, 45, 5)), trials: int = 200, seed: int = 0,
                    elevation_deg: float = 60.0, max_doppler_hz: float | None = None,
                    memory_bytes: int = DEFAULT_MEMORY_BYTES) -> dict:
    """Monte Carlo of the estimators over SNR (see the module docstring).

    Parameters
    ----------
    waveform : Waveform
    n_tx, n_rx : int
        N_t, N_r.
    geometry : str
        ``"line"`` (ULA) or ``"plane"`` (UPA).
    snr_db : sequence of float
        The paper's total SNR, dB.
    trials : int
        Trials per SNR (1..1e6).
    seed : int
        Seed of the truths and the noise.
    elevation_deg : float
        Nominal elevation, degrees in [10, 80] (plane: (0, 80]).
    max_doppler_hz : float, optional
        Doppler search range of the single-carrier matched filter and the truths' range
        (default: 6 kHz capped at the unambiguous range; OFDM: a tenth of its unambiguous
        range for the truths).
    memory_bytes : int
        Memory budget of one batch, bytes.

    Returns
    -------
    dict
        ``waveform`` (its description), ``geometry``, ``n_tx``, ``n_rx``, ``snr_db``,
        ``trials``, ``curves`` (per measurement ``rmse``, ``sqrt_crb``, ``outlier_rate``
        per SNR), ``measurements`` (per measurement ``a_closed_form``, ``a_fitted``,
        ``a_ci``, ``threshold_snr_db``, ``outlier_rate``), ``paper`` (the paper's constants
        and the waveform they imply).

    Raises
    ------
    ParameterError
        For a bad count, geometry, SNR grid, Doppler range or an echo that does not fit.
    """
    if geometry not in ("line", "plane"):
        raise ParameterError(f"parameter geometry={geometry!r} unknown; allowed: line, plane")
    if isinstance(trials, bool) or not isinstance(trials, int) or not 1 <= trials <= 10**6:
        raise ParameterError(f"parameter trials={trials!r} out of range; allowed: integer in "
                             "[1, 1000000]")
    if not (isinstance(elevation_deg, int | float) and 10.0 <= elevation_deg <= 80.0):
        raise ParameterError(f"parameter elevation_deg={elevation_deg!r} out of range; "
                             "allowed: [10, 80] deg")
    snrs = check_snr_grid(snr_db)
    lim = waveform.unambiguous_doppler_hz
    if max_doppler_hz is None:
        span = 0.1 * lim if isinstance(waveform, Ofdm) else min(DEFAULT_MAX_DOPPLER_HZ,
                                                                0.5 * lim)
    else:
        span = float(max_doppler_hz)
        if not (math.isfinite(span) and 0.0 < span < lim):
            raise ParameterError(f"parameter max_doppler_hz={max_doppler_hz!r} beyond the "
                                 f"unambiguous range of the {waveform.kind} waveform; "
                                 f"allowed: (0, {lim:g}) Hz")
    plan = plan_blocks(waveform, n_rx, trials, memory_bytes)
    names = measurements(geometry)
    a_cf = a_constants(waveform, n_rx, geometry)
    n = waveform.resource_elements
    curves = {m: {"rmse": [], "sqrt_crb": [], "outlier_rate": []} for m in names}
    norm = {m: [] for m in names}      # e² / (CRB / a²) per SNR: samples of a²
    ratio = {m: [] for m in names}     # |e| / √CRB per SNR
    for i, s_db in enumerate(snrs):
        snr = 10.0 ** (s_db / 10.0)
        rng = np.random.default_rng([seed, i])
        acc = {m: ([], []) for m in names}
        for lo in range(0, trials, plan.trials_per_batch):
            t = min(plan.trials_per_batch, trials - lo)
            phi = np.deg2rad(elevation_deg) + rng.uniform(-0.05, 0.05, t)
            az = rng.uniform(-0.02, 0.02, t) if geometry == "plane" else None
            tau = rng.uniform(0.25, 0.75, t) * waveform.unambiguous_delay_s
            mu = rng.uniform(-0.5, 0.5, t) * span
            amp = math.sqrt(snr / (n_tx * n_rx * n)) * np.exp(2j * np.pi * rng.uniform(size=t))
            batch = EchoBatch(waveform, n_tx, n_rx, amp, transmit_beam(n_tx, phi, az), phi,
                              tau, mu, 1.0, int(rng.integers(2**62)), az)
            est = estimate_slot(batch, span if not isinstance(waveform, Ofdm) else None,
                                memory_bytes)
            truth = {"elevation": phi, "azimuth": az, "delay": tau, "doppler": mu}
            err = _errors(est, truth, waveform)
            crb = crb_closed_form(snr, phi, waveform, n_rx, geometry)
            for m in names:
                acc[m][0].append(err[m])
                acc[m][1].append(crb[m])
        for m in names:
            e = np.concatenate(acc[m][0])
            c = np.concatenate(acc[m][1])
            a2 = a_cf[A_KEY[m]] ** 2
            curves[m]["rmse"].append(float(np.sqrt(np.mean(e * e))))
            curves[m]["sqrt_crb"].append(float(np.sqrt(np.mean(c))))
            r = np.abs(e) / np.sqrt(c)
            curves[m]["outlier_rate"].append(float(np.mean(r > OUTLIER_SIGMAS)))
            norm[m].append(e * e * a2 / c)
            ratio[m].append(r)
    return {"waveform": waveform.describe(), "geometry": geometry, "n_tx": n_tx,
            "n_rx": n_rx, "snr_db": [float(s) for s in snrs], "trials": trials,
            "curves": curves,
            "measurements": {m: _summary(m, snrs, curves[m], norm[m], ratio[m], a_cf)
                             for m in names},
            "paper": paper_comparison(waveform)}


def _summary(m, snrs, curve, norm, ratio, a_cf) -> dict:
    from scipy.stats import chi2

    rmse = np.asarray(curve["rmse"])
    sc = np.asarray(curve["sqrt_crb"])
    above = np.flatnonzero(rmse > 2.0 * sc)
    threshold = float(snrs[above[-1]]) if above.size else None
    use = [i for i in range(len(snrs))
           if threshold is None or snrs[i] >= threshold + FIT_MARGIN_DB]
    out = {"a_closed_form": a_cf[A_KEY[m]], "a_fitted": None, "a_ci": [None, None],
           "threshold_snr_db": threshold, "outlier_rate": None}
    if use:
        x = np.concatenate([norm[i] for i in use])
        k = x.size
        a_fit = math.sqrt(float(np.mean(x)))
        out["a_fitted"] = a_fit
        out["a_ci"] = [a_fit * math.sqrt(k / chi2.ppf(0.975, k)),
                       a_fit * math.sqrt(k / chi2.ppf(0.025, k))]
        out["outlier_rate"] = float(np.mean(np.concatenate([ratio[i] for i in use])
                                            > OUTLIER_SIGMAS))
    return out


def paper_comparison(waveform: Waveform) -> dict:
    """The paper's a_1..a_3 against this waveform's, and the waveform they imply.

    Returns
    -------
    dict
        ``a1``, ``a2``, ``a3`` (the paper's), ``implied_rms_bandwidth_hz``,
        ``implied_rms_duration_s``, ``implied_time_bandwidth`` (β T_rms; a uniform K × M
        grid or a flat single-carrier frame has ≈ N_sym/12), and for OFDM ``implied_ofdm``
        (K, M, N_sym at this waveform's spacing).
    """
    beta, trms = implied_rms(PAPER_A["a2"], PAPER_A["a3"])
    out = dict(PAPER_A, implied_rms_bandwidth_hz=beta, implied_rms_duration_s=trms,
               implied_time_bandwidth=beta * trms,
               waveform_time_bandwidth=waveform.rms_bandwidth_hz * waveform.rms_duration_s)
    if isinstance(waveform, Ofdm):
        out["implied_ofdm"] = implied_ofdm(PAPER_A["a2"], PAPER_A["a3"],
                                           waveform.subcarrier_spacing_hz)
    return out
