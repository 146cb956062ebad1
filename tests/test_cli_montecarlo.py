"""``uavisac montecarlo``: output files and columns, progress bar only on a terminal."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys

import pytest

from uavisac.cli.main import main
from uavisac.params import SystemParams

COLUMNS = ("slot", "rmse_pos_m", "rmse_vel_mps", "mean_pcrb_pos_actual",
           "mean_pcrb_vel_actual", "nees_mean", "qos_violation_rate")


def test_writes_stats_and_summary(tmp_path, capsys):
    out = tmp_path / "mc"
    main(["montecarlo", "--trials", "130", "--slots", "12", "--seed", "4", "--policy",
          "fixed-angle", "--param", "altitude_m=45", "--trace-trial", "3", "--out", str(out)])
    rows = list(csv.DictReader((out / "stats.csv").open()))
    assert len(rows) == 13 and [int(r["slot"]) for r in rows] == list(range(13))
    assert set(COLUMNS) <= set(rows[0])
    summary = json.loads((out / "summary.json").read_text())
    assert set(SystemParams.names()) <= set(summary["params"])
    assert summary["params"]["altitude_m"] == 45.0 and "max_speed_mps" in summary["params"]
    assert summary["trial_steps_per_s"] > 0 and summary["wall_s"] > 0
    assert summary["trials"] == 130 and summary["policy"] == "fixed-angle"
    import xarray as xr

    with xr.open_dataset(out / "stats.nc") as ds:
        assert ds.sizes["slot"] == 13 and "rmse_pos_m" in ds
    with xr.open_dataset(out / "traces.nc") as ds:
        assert list(ds["trial"].values) == [3]
    assert "trial-steps" not in capsys.readouterr().err


def test_progress_bar_only_on_a_terminal(tmp_path, monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    main(["montecarlo", "--trials", "64", "--slots", "5", "--out", str(tmp_path / "a")])
    assert "trial-steps" in err.getvalue()
    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    main(["montecarlo", "--trials", "64", "--slots", "5", "--quiet", "--out",
          str(tmp_path / "b")])
    assert "trial-steps" not in err.getvalue()


def test_no_progress_bar_when_not_a_tty(tmp_path):
    r = subprocess.run([sys.executable, "-m", "uavisac", "montecarlo", "--trials", "64",
                        "--slots", "5", "--out", str(tmp_path)],
                       capture_output=True, text=True, check=True)
    assert r.stderr == ""
    assert (tmp_path / "stats.csv").is_file()


@pytest.mark.parametrize("args, word", [
    (["--trials", "0"], "trials"),
    (["--policy", "nope"], "policy"),
    (["--param", "altitud_m=3"], "altitude_m"),
    (["--alpha", "2"], "alpha"),
    (["--config", "missing.toml"], "missing.toml"),
])
def test_bad_input_exits_2_one_line(tmp_path, capsys, args, word):
    with pytest.raises(SystemExit) as exc:
        main(["montecarlo", *args, "--out", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and word in err


def test_checkpoint_spent_after_success_and_foreign_one_refused(tmp_path):
    from uavisac.cli.montecarlo import CHECKPOINT

    out = tmp_path / "mc"
    base = [sys.executable, "-m", "uavisac", "montecarlo", "--trials", "64", "--slots", "5",
            "--quiet", "--out", str(out)]
    assert subprocess.run(base + ["--seed", "1"], capture_output=True).returncode == 0
    assert not (out / CHECKPOINT).exists()
    # A checkpoint left by an interrupted run with other inputs is not silently mixed in.
    import numpy as np

    from uavisac.engine.montecarlo import _save_checkpoint

    _save_checkpoint(out / CHECKPOINT, "other-run", 64, np.zeros((6, 1)), np.zeros((0, 6, 1)))
    r = subprocess.run(base + ["--seed", "2"], capture_output=True, text=True)
    assert r.returncode == 2 and "different run" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    r = subprocess.run(base + ["--seed", "2", "--overwrite"], capture_output=True, text=True)
    assert r.returncode == 0 and not (out / CHECKPOINT).exists()
