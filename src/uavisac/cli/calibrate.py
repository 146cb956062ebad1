"""``uavisac calibrate``: Monte Carlo of the signal-level estimators over SNR (issue 20).

For a waveform (OFDM: ``--subcarriers``, ``--subcarrier-spacing-hz``, ``--symbols``;
single-carrier: ``--bandwidth-hz``, ``--symbols``) and the arrays of the parameters
(``n_tx``, ``n_rx``; ULA in the line, UPA in the plane): each measurement's RMSE against
√CRB, the fitted a_i with a 95 % interval, the threshold SNR (RMSE > 2 √CRB), the outlier
rate, and the waveform the paper's a_2, a_3 would imply (:mod:`uavisac.sensing.calibration`).
"""

from __future__ import annotations

import json
import math

import typer

from uavisac.cli.core import PARAM_OPTION
from uavisac.cli.main import InputError, app

#: Keys of each measurement in ``calibrate --json``, in this order.
MEASUREMENT_KEYS = ("a_closed_form", "a_fitted", "a_ci", "threshold_snr_db", "outlier_rate")
#: Units of the a_i, by measurement.
UNITS = {"elevation": "rad", "azimuth": "rad", "delay": "s", "doppler": "Hz"}


def parse_snr_grid(text: str) -> list[float]:
    """``LO:HI:STEP`` (dB, HI included) or a comma-separated list of SNRs in dB.

    Raises
    ------
    InputError
        Naming ``--snr-db``, its value and the allowed forms.
    """
    bad = InputError(f"option --snr-db={text!r} not understood; allowed: LO:HI:STEP with "
                     "STEP > 0 (dB, e.g. -10:40:5) or a list (e.g. 0,10,20), at most 200 "
                     "values in [-200, 200] dB")
    try:
        if ":" in text:
            lo, hi, step = (float(x) for x in text.split(":"))
            if not (step > 0 and hi >= lo and (hi - lo) / step <= 199):
                raise bad
            n = int(math.floor((hi - lo) / step + 1e-9)) + 1
            values = [lo + i * step for i in range(n)]
        else:
            values = [float(x) for x in text.split(",")]
    except ValueError:
        raise bad from None
    if not values or len(values) > 200 or not all(math.isfinite(v) and abs(v) <= 200
                                                  for v in values):
        raise bad
    return values


def _waveform(kind, subcarriers, spacing, symbols, bandwidth):
    from uavisac.sensing.waveforms import Ofdm, SingleCarrier

    if symbols is None:
        raise InputError("option --symbols missing; required for every waveform")
    if kind == "ofdm":
        if bandwidth is not None:
            raise InputError(f"option --bandwidth-hz={bandwidth:g} is for --waveform "
                             "single-carrier; an OFDM waveform takes --subcarriers and "
                             "--subcarrier-spacing-hz")
        if subcarriers is None or spacing is None:
            raise InputError("options --subcarriers and --subcarrier-spacing-hz are required "
                             "with --waveform ofdm")
        return Ofdm(subcarriers, spacing, symbols)
    if kind == "single-carrier":
        if subcarriers is not None or spacing is not None:
            raise InputError("options --subcarriers and --subcarrier-spacing-hz are for "
                             "--waveform ofdm; a single-carrier waveform takes --bandwidth-hz")
        if bandwidth is None:
            raise InputError("option --bandwidth-hz is required with --waveform "
                             "single-carrier")
        return SingleCarrier(bandwidth, symbols)
    raise InputError(f"option --waveform={kind!r} unknown; allowed: ofdm, single-carrier")


def _clean(v):
    """Strict-JSON value: non-finite floats -> None, recursively."""
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def calibration_json(res: dict) -> dict:
    """The JSON object of ``calibrate --json``: each measurement's keys first."""
    out = {m: {k: s[k] for k in MEASUREMENT_KEYS} for m, s in res["measurements"].items()}
    for k in ("waveform", "geometry", "n_tx", "n_rx", "trials", "snr_db", "curves", "paper"):
        out[k] = res[k]
    return _clean(out)


def _fmt(v, spec=".4g"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else \
        format(v, spec)


def print_table(res: dict) -> None:
    """The calibration as a rich table, then the paper's constants against the waveform's."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    wf = res["waveform"]
    desc = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in wf.items() if k in ("kind", "subcarriers",
                                                      "subcarrier_spacing_hz", "symbols",
                                                      "bandwidth_hz"))
    table = Table(title=f"calibration ({res['geometry']}, N_t={res['n_tx']}, "
                        f"N_r={res['n_rx']}, {desc}, {res['trials']} trials per SNR)")
    for col in ("measurement", "a closed form", "a fitted", "95 % CI", "threshold SNR [dB]",
                "outlier rate"):
        table.add_column(col, justify="right")
    for m, s in res["measurements"].items():
        ci = s["a_ci"]
        table.add_row(escape(f"{m} [{UNITS[m]}]"), _fmt(s["a_closed_form"]),
                      _fmt(s["a_fitted"]), escape(f"[{_fmt(ci[0])}, {_fmt(ci[1])}]"),
                      "below grid" if s["threshold_snr_db"] is None
                      else _fmt(s["threshold_snr_db"], "g"), _fmt(s["outlier_rate"], ".3g"))
    console = Console(width=120)
    console.print(table)
    p = res["paper"]
    typer.echo(f"paper: a1 = {p['a1']:g} rad, a2 = {p['a2']:g} s, a3 = {p['a3']:g} Hz imply "
               f"an RMS bandwidth {p['implied_rms_bandwidth_hz']:.4g} Hz and RMS duration "
               f"{p['implied_rms_duration_s']:.4g} s (time-bandwidth "
               f"{p['implied_time_bandwidth']:.4g}; this waveform's "
               f"{p['waveform_time_bandwidth']:.4g})")
    if "implied_ofdm" in p:
        g = p["implied_ofdm"]
        typer.echo(f"paper's a2, a3 at this subcarrier spacing: K = {g['subcarriers']:.1f} "
                   f"subcarriers x M = {g['symbols']:.1f} symbols = "
                   f"{g['resource_elements']:.0f} resource elements")


@app.command("calibrate")
def calibrate_command(
    waveform: str = typer.Option("ofdm", "--waveform", help="ofdm or single-carrier."),
    subcarriers: int | None = typer.Option(None, "--subcarriers", help="OFDM: subcarriers K."),
    subcarrier_spacing_hz: float | None = typer.Option(
        None, "--subcarrier-spacing-hz", help="OFDM: subcarrier spacing Δf, Hz."),
    symbols: int | None = typer.Option(None, "--symbols",
                                       help="OFDM symbols M, or single-carrier symbols N."),
    bandwidth_hz: float | None = typer.Option(None, "--bandwidth-hz",
                                              help="Single-carrier: bandwidth B, Hz."),
    geometry: str = typer.Option("line", "--geometry", help="line (ULA) or plane (UPA)."),
    trials: int = typer.Option(200, "--trials", help="Trials per SNR."),
    seed: int = typer.Option(0, "--seed", help="Seed of the truths and the noise."),
    snr_db: str = typer.Option("-10:40:5", "--snr-db",
                               help="SNR grid (the paper's total SNR), dB: LO:HI:STEP or a "
                                    "list."),
    max_doppler_hz: float | None = typer.Option(
        None, "--max-doppler-hz", help="Doppler range of the truths (and the single-carrier "
        "search), Hz; default 6 kHz (single-carrier) or a tenth of the OFDM unambiguous "
        "range."),
    elevation_deg: float = typer.Option(60.0, "--elevation-deg",
                                        help="Nominal elevation of the object, deg."),
    memory_mb: float = typer.Option(512.0, "--memory-mb",
                                    help="Memory budget of one batch of echoes, MiB."),
    param: list[str] | None = PARAM_OPTION,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Monte Carlo of the signal-level estimators over SNR: fitted a_i against the closed
    forms, the threshold SNR, the outlier rate, the waveform the paper's a_i imply.

    N_t, N_r come from --param n_tx=..., n_rx=... (default 32); rate_threshold_bps_hz
    defaults to 0 here (the communication link plays no part).
    """
    from uavisac.cli.common import command_line_params
    from uavisac.params import SystemParams
    from uavisac.sensing.calibration import run_calibration

    if geometry not in ("line", "plane"):
        raise InputError(f"option --geometry={geometry!r} unknown; allowed: line, plane")
    if not (math.isfinite(memory_mb) and 0 < memory_mb <= 2**20):
        raise InputError(f"option --memory-mb={memory_mb:g} out of range; allowed: "
                         "(0, 1048576] MiB")
    if trials < 1 or trials > 10**6:
        raise InputError(f"option --trials={trials} out of range; allowed: integer in "
                         "[1, 1000000]")
    if seed < 0:
        raise InputError(f"option --seed={seed} out of range; allowed: integer >= 0")
    wf = _waveform(waveform, subcarriers, subcarrier_spacing_hz, symbols, bandwidth_hz)
    values = command_line_params(param)
    values.setdefault("rate_threshold_bps_hz", 0.0)   # communication plays no part here
    params = SystemParams.from_mapping(values)
    grid = parse_snr_grid(snr_db)
    res = run_calibration(wf, params.n_tx, params.n_rx, geometry, grid, trials, seed,
                          elevation_deg, max_doppler_hz, int(memory_mb * 2**20))
    if as_json:
        typer.echo(json.dumps(calibration_json(res), allow_nan=False))
        return
    print_table(res)
