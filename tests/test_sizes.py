"""Issue 17, defect 10: absurd run sizes refused; sweeps get a time and disk estimate, and a
store that cannot fit on the disk is refused.

No engine runs: refusals happen before any work, the store for the disk measurement is
written with made-up data, and the CLI's sweep is stubbed where only its notes matter.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from uavisac import checks
from uavisac.cli.main import main
from uavisac.params import ParameterError
from uavisac.sweep import parse_spec
from uavisac.sweep import runner as sweep_runner
from uavisac.sweep.store import open_writer, stat_names


def _cli(capsys, args):
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.out, cap.err.splitlines()


@pytest.mark.parametrize("trials", [str(2**63), "100000000000000000000", "10000000000001"])
def test_montecarlo_absurd_trials_refused_before_anything(capsys, tmp_path, trials):
    out = tmp_path / "mc"
    code, _, err = _cli(capsys, ["montecarlo", "--trials", trials, "--out", out])
    assert code == 2 and len(err) == 1, err
    assert "trial-steps" in err[0] and f"trials={trials}" in err[0] and "years" not in \
        err[0].split("allowed")[0]
    assert not out.exists()


def test_run_size_limit_is_exact():
    limit = int(checks.MAX_TRIAL_STEPS)
    assert checks.check_run_size(limit // 100, 100, "x") == limit
    with pytest.raises(ParameterError, match="1e\\+15 trial-steps"):
        checks.check_run_size(limit // 100 + 1, 100, "x")
    with pytest.raises(ParameterError, match="× 3 points"):
        checks.check_run_size(limit // 200, 100, "x", points=3)


def test_sweep_absurd_size_refused(capsys, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text("trials = 1000000000000\nslots = 5000\n[grid]\naltitude_m = [30, 40]\n")
    code, _, err = _cli(capsys, ["sweep", spec, "--out", tmp_path / "s.zarr"])
    assert code == 2 and len(err) == 1 and "1e+16 trial-steps" in err[0], err
    assert not (tmp_path / "s.zarr").exists()


def _disk_bytes(path: Path) -> int:
    """Allocated bytes of a directory tree (files and directories), as `du -sB1`."""
    total = os.lstat(path).st_blocks * 512
    for root, dirs, files in os.walk(path):
        for name in dirs + files:
            total += os.lstat(os.path.join(root, name)).st_blocks * 512
    return total


@pytest.mark.parametrize("slots", [3, 600])
def test_store_estimate_matches_a_written_store(tmp_path, slots):
    """The per-point disk estimate against the blocks a store of 40 points really takes."""
    spec = parse_spec({"trials": 1, "slots": slots,
                       "grid": {"altitude_m": [float(h) for h in np.linspace(30, 60, 40)]}})
    store = tmp_path / "s.zarr"
    rng = np.random.default_rng(1)
    with open_writer(store, spec) as w:
        empty = _disk_bytes(store)
        for p in spec.points():
            w.write_point(p.indices, stat_names(), rng.normal(size=(len(stat_names()),
                                                                    slots + 1)), 0)
    measured = (_disk_bytes(store) - empty) / spec.n_points
    block = os.statvfs(tmp_path).f_frsize
    estimate = sweep_runner.point_store_bytes(spec, block)
    if measured < 1000:  # a file system that packs small files: nothing to compare
        pytest.skip(f"the file system takes {measured:.0f} bytes per point")
    assert 0.6 * measured < estimate < 1.6 * measured, (estimate, measured)


def test_sweep_estimate_counts_points_and_their_overhead(tmp_path):
    spec = parse_spec({"trials": 64, "slots": 5,
                       "grid": {"altitude_m": [float(h) for h in np.linspace(30, 60, 500)],
                                "alpha": [float(a) for a in np.linspace(0, 1, 200)]}})
    est = sweep_runner.estimate_sweep(spec, tmp_path / "s.zarr", workers=2)
    steps = 100_000 * 64 * 5
    assert est.points == 100_000 and est.trial_steps == steps
    # 100 000 points of 320 trial-steps: the per-point time dominates (measured ~2.4 h)
    expected = steps / (2 * checks.ENGINE_STEPS_PER_S_PER_CORE) + 100_000 * 0.09
    assert est.seconds == pytest.approx(expected) and 2 * 3600 < est.seconds < 3 * 3600
    assert 10e9 < est.store_bytes < 40e9  # ~20 GB (26 files and directories per point)
    note = est.note(2)
    assert "100000 points" in note and "2.5 hours" in note and "GB of disk" in note


def test_resumed_sweep_estimates_only_the_missing_points(tmp_path):
    spec = parse_spec({"trials": 64, "slots": 3, "grid": {"altitude_m": [30.0, 40.0, 50.0]}})
    store = tmp_path / "s.zarr"
    with open_writer(store, spec) as w:
        w.write_point((0,), stat_names(), np.ones((len(stat_names()), 4)), 0)
    assert sweep_runner.estimate_sweep(spec, store, 1).points == 2
    assert sweep_runner.estimate_sweep(spec, store, 1, overwrite=True).points == 3


def test_sweep_that_cannot_fit_on_the_disk_refused(capsys, tmp_path, monkeypatch):
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 10**5, 10**5))
    spec = tmp_path / "s.toml"
    spec.write_text("trials = 64\nslots = 5\n[grid]\naltitude_m = [30, 40, 50, 60]\n")
    code, _, err = _cli(capsys, ["sweep", spec, "--out", tmp_path / "s.zarr"])
    assert code == 2 and len(err) == 1, err
    assert "needs about" in err[0] and "100 kB free" in err[0] and "s.zarr" in err[0]
    assert not (tmp_path / "s.zarr").exists()


def test_long_sweep_note_printed_before_it_runs(capsys, tmp_path, monkeypatch):
    import uavisac.sweep as sweep_pkg

    calls = []

    def stub(spec, store, **kw):
        calls.append(spec.n_points)
        return sweep_runner.SweepReport(Path(store), spec.n_points, 0, spec.n_points, 0,
                                        0.0, 0.0, 1)

    monkeypatch.setattr(sweep_pkg, "run_sweep", stub)
    monkeypatch.setattr(sweep_runner, "NOTE_S", 0.0)
    spec = tmp_path / "s.toml"
    spec.write_text("trials = 64\nslots = 5\n[grid]\naltitude_m = [30, 40]\n")
    code, _, err = _cli(capsys, ["sweep", spec, "--out", tmp_path / "s.zarr", "--workers",
                                 "1"])
    assert code == 0 and calls == [2]
    assert len(err) == 1 and err[0].startswith("uavisac: note: this sweep has 2 points")
    assert "on 1 worker " in err[0]
    _cli(capsys, ["sweep", spec, "--out", tmp_path / "s.zarr", "--workers", "1", "--quiet"])
    assert capsys.readouterr().err == ""
