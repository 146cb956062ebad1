"""Signal-level estimators against their CRB over SNR (issue 20): ``uavisac figure
calibration``.

A small OFDM waveform (32 subcarriers at 120 kHz, 16 symbols: N_sym = 512), 16-element
transmit and receive ULAs (line geometry), 100 trials per SNR from −10 to 40 dB (the paper's
total SNR P_A N_sym N_t N_r G_r / σ²): one panel per measurement (elevation, delay, Doppler)
with the estimators' RMSE beside √CRB and 2 √CRB, the threshold SNR marked
(:func:`uavisac.sensing.calibration.run_calibration`).

Files written to ``out_dir``: ``figcalibration.png``, ``.pdf`` and ``.csv`` (columns
``snr_db`` and, per measurement, ``rmse_<m>``, ``sqrt_crb_<m>``, ``outlier_rate_<m>``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SNR_DB = tuple(range(-10, 45, 5))
UNITS = {"elevation": "rad", "azimuth": "rad", "delay": "s", "doppler": "Hz"}


def compute(trials: int = 100, seed: int = 0) -> dict:
    """The calibration behind the figure (see the module docstring)."""
    from uavisac.sensing.calibration import run_calibration
    from uavisac.sensing.waveforms import Ofdm

    return run_calibration(Ofdm(32, 120e3, 16), 16, 16, "line", SNR_DB, trials, seed)


def make_figure(out_dir: Path, *, trials: int = 100, seed: int = 0, **_ignored) -> list[Path]:
    """Plot RMSE against SNR beside √CRB, one panel per measurement (PNG, PDF, CSV)."""
    from uavisac.experiments.output import new_figure, save_figure, write_csv

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    res = compute(trials, seed)
    snr = np.asarray(res["snr_db"])
    names = list(res["curves"])
    fig, axes = new_figure(1, len(names), figsize=(4.0 * len(names), 3.8))
    cols: dict[str, np.ndarray] = {"snr_db": snr}
    for ax, m in zip(np.atleast_1d(axes), names, strict=True):
        c = res["curves"][m]
        rmse, sc = np.asarray(c["rmse"]), np.asarray(c["sqrt_crb"])
        cols[f"rmse_{m}"] = rmse
        cols[f"sqrt_crb_{m}"] = sc
        cols[f"outlier_rate_{m}"] = np.asarray(c["outlier_rate"])
        ax.semilogy(snr, rmse, "o-", label="estimator RMSE")
        ax.semilogy(snr, sc, "k-", label="√CRB")
        ax.semilogy(snr, 2 * sc, "k:", label="2 √CRB")
        s = res["measurements"][m]
        if s["threshold_snr_db"] is not None:
            ax.axvline(s["threshold_snr_db"], color="C3", lw=0.8,
                       label=f"threshold {s['threshold_snr_db']:g} dB")
        fit = s["a_fitted"]
        ax.set_title(f"{m}: a closed form {s['a_closed_form']:.3g}, fitted "
                     f"{fit:.3g}" if fit is not None else m, fontsize=8)
        ax.set_xlabel("SNR = P_A N_sym N_t N_r G_r / σ² [dB]")
        ax.set_ylabel(f"RMSE [{UNITS[m]}]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    stem = "figcalibration"
    paths = save_figure(fig, out_dir, stem)
    import matplotlib.pyplot as plt

    plt.close(fig)
    paths.append(write_csv(out_dir / f"{stem}.csv", cols))
    return paths
