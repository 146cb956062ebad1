"""``uavisac calibrate`` (JSON keys, table, bad input) and ``uavisac figure calibration``."""

from __future__ import annotations

import csv
import json

import pytest

from uavisac.cli.main import main
from uavisac.experiments import FIGURES

SMALL = ["calibrate", "--subcarriers", "8", "--subcarrier-spacing-hz", "120e3", "--symbols",
         "8", "--trials", "30", "--snr-db", "0,40", "--param", "n_tx=4", "--param", "n_rx=4"]
KEYS = ["a_closed_form", "a_fitted", "a_ci", "threshold_snr_db", "outlier_rate"]


def _run(capsys, argv):
    try:
        main(argv)
        code = 0
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(("extra", "names"), [
    ([], ["elevation", "delay", "doppler"]),
    (["--geometry", "plane"], ["elevation", "azimuth", "delay", "doppler"]),
])
def test_calibrate_json_keys(capsys, extra, names):
    code, out, err = _run(capsys, SMALL + extra + ["--json"])
    assert code == 0 and err == ""
    d = json.loads(out)
    assert list(d)[:len(names)] == names
    for m in names:
        assert list(d[m]) == KEYS
        lo, hi = d[m]["a_ci"]
        assert lo < d[m]["a_fitted"] < hi
        # 0 dB is far below the matched filter's threshold (a 2 × 2 array's angle errors at
        # 0 dB are bounded by the angle range, so they may stay within 2 √CRB)
        assert d[m]["threshold_snr_db"] in ((0.0,) if m in ("delay", "doppler")
                                            else (None, 0.0))
    # N_r = 4: a_1 = √6 / (π √15) (plane: a 2 × 2 array, √6 / (π √3))
    a1 = 6**0.5 / (3.141592653589793 * (3**0.5 if extra else 15**0.5))
    assert d["elevation"]["a_closed_form"] == pytest.approx(a1, rel=1e-12)
    assert d["paper"]["implied_ofdm"]["subcarriers"] == pytest.approx(27.1, abs=0.1)


def test_calibrate_single_carrier_table(capsys):
    code, out, err = _run(capsys, ["calibrate", "--waveform", "single-carrier",
                                   "--bandwidth-hz", "1e6", "--symbols", "64", "--trials",
                                   "10", "--snr-db", "30", "--param", "n_rx=4"])
    assert code == 0 and err == ""
    assert "elevation [rad]" in out and "doppler [Hz]" in out and "paper: a1 = 1 rad" in out


@pytest.mark.parametrize(("argv", "needle"), [
    (SMALL + ["--max-doppler-hz", "70000"], "max_doppler_hz=70000"),
    (["calibrate", "--subcarriers", "0", "--subcarrier-spacing-hz", "1e5", "--symbols", "4"],
     "subcarriers=0"),
    (["calibrate", "--subcarriers", "4", "--subcarrier-spacing-hz", "1e5", "--symbols", "-3"],
     "symbols=-3"),
    (["calibrate", "--subcarriers", "4", "--subcarrier-spacing-hz", "1e5", "--symbols", "4",
      "--trials", "0"], "--trials=0"),
    (["calibrate", "--subcarriers", "1000", "--subcarrier-spacing-hz", "1e5", "--symbols",
      "1000", "--memory-mb", "1"], "too small for the echo"),
    (["calibrate", "--waveform", "radar", "--symbols", "4"], "--waveform='radar'"),
    (["calibrate", "--bandwidth-hz", "1e6", "--symbols", "4"], "--bandwidth-hz"),
    (["calibrate", "--waveform", "single-carrier", "--symbols", "4"], "--bandwidth-hz"),
    (SMALL[:7] + ["--snr-db", "a:b"], "--snr-db"),
    (SMALL[:7] + ["--geometry", "sphere"], "--geometry='sphere'"),
    (SMALL[:7] + ["--param", "n_rx=0"], "n_rx=0"),
])
def test_calibrate_bad_input_one_line_exit_2(capsys, argv, needle):
    code, out, err = _run(capsys, argv)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("uavisac: error: ") and needle in err
    assert "Traceback" not in err


def test_figure_calibration(tmp_path):
    from uavisac.experiments.fig_calibration import make_figure

    assert FIGURES["calibration"] == "uavisac.experiments.fig_calibration:make_figure"
    paths = make_figure(tmp_path, trials=10)
    assert sorted(p.name for p in paths) == ["figcalibration.csv", "figcalibration.pdf",
                                             "figcalibration.png"]
    with open(tmp_path / "figcalibration.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 11
    assert {"snr_db", "rmse_elevation", "sqrt_crb_delay", "outlier_rate_doppler"} <= set(rows[0])
