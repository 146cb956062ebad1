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


def test_plain_progress_lines_at_most_every_interval():
    """Issue 17, defect 8: off a terminal, one plain line per interval with rate and ETA."""
    from uavisac.cli.progress import PlainProgress

    t = [0.0]
    out = io.StringIO()
    bar = PlainProgress("trial-steps", 10_000, every_s=10.0, clock=lambda: t[0], stream=out)
    for k in range(1, 10):  # 1000 steps every 3 s from t = 3 s (the first report: base)
        t[0] = 3.0 * k
        bar.update(1000 * k)
    lines = out.getvalue().splitlines()
    # the first report (t = 3 s) starts the clock (a compile before it prints nothing);
    # printed at t = 15, 27 (>= 10 s after the last line), none at completion
    assert len(lines) == 2, lines
    assert lines[0].startswith("uavisac: progress: 5000 of 1e+04 trial-steps (50 %)")
    # rate from the first report (1000 at 3 s): 4000 steps in 12 s = 333 steps/s
    assert "333 trial-steps/s" in lines[0] and "ETA 15 s" in lines[0]  # 5000 / 333.3
    assert "9000 of" in lines[1] and "ETA 3 s" in lines[1]
    bar.update(10_000)
    assert len(out.getvalue().splitlines()) == 2


def test_plain_progress_when_stderr_is_not_a_terminal(tmp_path, capsys, monkeypatch):
    from uavisac.cli import progress

    monkeypatch.setattr(progress, "PLAIN_EVERY_S", 0.0)
    main(["montecarlo", "--trials", str(64 * 20), "--slots", "3", "--threads", "1",
          "--out", str(tmp_path / "a")])
    err = capsys.readouterr().err.splitlines()
    # adaptive chunks of 64, 512, 704 trials: the first sets the rate's base (no rate yet),
    # the second has a rate, the third is the end (the command's own output)
    assert len(err) == 2, err
    assert err[0] == "uavisac: progress: 192 of 3840 trial-steps (5 %)"
    assert err[1].startswith("uavisac: progress: 1728 of 3840 trial-steps (45 %), ")
    assert "trial-steps/s, ETA" in err[1]
    main(["montecarlo", "--trials", str(64 * 20), "--slots", "3", "--threads", "1",
          "--quiet", "--out", str(tmp_path / "b")])
    assert capsys.readouterr().err == ""


def test_finished_run_is_not_recomputed(tmp_path, capsys, monkeypatch):
    """Issue 17, defect 8: the same command on a complete --out says so and exits 0."""
    from uavisac.engine import montecarlo as mc

    csv_path = tmp_path / "road.csv"
    csv_path.write_text("time_s,position_m\n0,0\n10,100\n")
    cfg = tmp_path / "s.toml"
    cfg.write_text('trajectory_csv = "road.csv"\n')
    out = tmp_path / "mc"
    args = ["montecarlo", "--trials", "64", "--slots", "4", "--config", str(cfg),
            "--trace-trial", "1", "--out", str(out)]
    main(args)
    first = capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}

    def no_run(**kw):
        raise AssertionError("recomputed")

    monkeypatch.setattr(mc, "run_montecarlo", no_run)
    main(args)  # exit 0 (no SystemExit), nothing recomputed or rewritten
    again = capsys.readouterr()
    assert "already holds the complete results of this run" in again.err
    assert len(again.err.splitlines()) == 1
    assert again.out.splitlines() == [ln for ln in first.out.splitlines()
                                      if ln.startswith(str(out))]
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    # a changed trajectory file is another run: recomputed, not "already complete"
    csv_path.write_text("time_s,position_m\n0,0\n10,120\n")
    with pytest.raises(SystemExit):
        main(args)
    assert "AssertionError: recomputed" in capsys.readouterr().err
    # so is a missing result file
    csv_path.write_text("time_s,position_m\n0,0\n10,100\n")
    (out / "traces.nc").unlink()
    with pytest.raises(SystemExit):
        main(args)
    assert "AssertionError: recomputed" in capsys.readouterr().err
