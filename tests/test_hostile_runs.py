"""Hostile conditions during and around runs: signals, corrupted files, overwrites, failures.

* SIGINT and SIGKILL in the middle of ``montecarlo`` (exit 130 with the resume hint, then an
  identical resume), SIGINT in the middle of ``sweep``;
* damaged montecarlo checkpoints (truncated, flipped byte, altered sums, a pickle) are
  refused with one line naming ``--overwrite``;
* damaged sweep stores (deleted or flipped chunk, truncated metadata, removed variable,
  lost marker or checksum) are refused by ``plot`` naming the point and repaired (or
  refused) by a resumed sweep;
* another run's results are never overwritten without ``--overwrite`` (hashes before and
  after); files follow the umask;
* runtime failures (non-finite statistics, a full disk, a memory error, an internal error)
  exit 1 with one line; divergence is reported as warnings.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from test_hostile import UAVISAC, assert_one_line, run_cli
from uavisac.cli.main import main

ENV = dict(os.environ, PYTHONWARNINGS="ignore")
#: 3 chunks of 2e6 trial-steps (the engine's CHUNK_STEPS): 3 checkpoints, ~1.5 s on 2 cores.
MC_ARGS = ["montecarlo", "--trials", "300000", "--slots", "20", "--seed", "9", "--quiet"]


def _hashes(d: Path) -> dict:
    return {p.relative_to(d).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(d).rglob("*")) if p.is_file()}


def _interrupt(args, out: Path, sig, wait_for: Path, timeout=60):
    """Start ``uavisac ARGS``, send ``sig`` once ``wait_for`` exists; return (rc, stderr)."""
    proc = subprocess.Popen([*UAVISAC, *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and proc.poll() is None:
            if wait_for.exists():
                break
            time.sleep(0.01)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        os.killpg(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, err


# ----------------------------------------------------------------- montecarlo signals
@pytest.fixture(scope="module")
def mc_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcref") / "ref"
    r = run_cli([*MC_ARGS, "--out", out], env=ENV)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A montecarlo directory left by SIGINT after its first checkpoint (and the stderr)."""
    from uavisac.cli.montecarlo import CHECKPOINT

    out = tmp_path_factory.mktemp("mcint") / "run"
    rc, err = _interrupt([*MC_ARGS, "--out", out], out, signal.SIGINT, out / CHECKPOINT)
    return out, rc, err


def test_sigint_exits_130_and_resumes_identically(interrupted, mc_reference, tmp_path):
    from uavisac.cli.montecarlo import CHECKPOINT

    out0, rc, err = interrupted
    assert rc == 130
    assert err.strip() == "uavisac: interrupted; run the same command again to resume"
    assert (out0 / CHECKPOINT).exists() and not (out0 / "stats.csv").exists()
    out = tmp_path / "run"
    shutil.copytree(out0, out)
    r = run_cli([*MC_ARGS, "--out", out], env=ENV)
    assert r.returncode == 0, r.stderr
    assert "resuming at trial" in r.stderr and "of 300000" in r.stderr
    assert (out / "stats.csv").read_bytes() == (mc_reference / "stats.csv").read_bytes()
    assert not (out / CHECKPOINT).exists()


def test_sigkill_then_resume_identically(mc_reference, tmp_path):
    from uavisac.cli.montecarlo import CHECKPOINT

    out = tmp_path / "run"
    rc, _ = _interrupt([*MC_ARGS, "--out", out], out, signal.SIGKILL, out / CHECKPOINT)
    assert rc == -signal.SIGKILL
    r = run_cli([*MC_ARGS, "--out", out], env=ENV)
    assert r.returncode == 0, r.stderr
    assert (out / "stats.csv").read_bytes() == (mc_reference / "stats.csv").read_bytes()


def _corrupt_checkpoint(path: Path, how: str) -> None:
    data = bytearray(path.read_bytes())
    if how == "truncated":
        path.write_bytes(bytes(data[: len(data) // 2]))
    elif how == "flipped":
        data[len(data) // 2] ^= 0x40
        path.write_bytes(bytes(data))
    elif how == "altered":  # a valid file whose sums were changed (old checksum kept)
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["totals"] = arrays["totals"] * 1.5
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
    elif how == "pickle":
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["totals"] = np.array([object()], dtype=object)
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
    elif how == "empty":
        path.write_bytes(b"")


@pytest.mark.parametrize("how", ["truncated", "flipped", "altered", "pickle", "empty"])
def test_damaged_checkpoint_refused_naming_overwrite(interrupted, tmp_path, how):
    from uavisac.cli.montecarlo import CHECKPOINT

    out = tmp_path / "run"
    shutil.copytree(interrupted[0], out)
    _corrupt_checkpoint(out / CHECKPOINT, how)
    before = _hashes(out)
    with pytest.raises(SystemExit) as exc:
        main([*MC_ARGS, "--out", str(out)])
    assert exc.value.code == 2
    assert _hashes(out) == before


def test_damaged_checkpoint_one_line_in_a_subprocess(interrupted, tmp_path):
    from uavisac.cli.montecarlo import CHECKPOINT

    out = tmp_path / "run"
    shutil.copytree(interrupted[0], out)
    _corrupt_checkpoint(out / CHECKPOINT, "flipped")
    r = run_cli([*MC_ARGS, "--out", out], env=ENV)
    assert_one_line(r, 2, ("damaged", "--overwrite"))
    r = run_cli([*MC_ARGS[:2], "640", *MC_ARGS[3:], "--out", out, "--overwrite"], env=ENV)
    assert r.returncode == 0, r.stderr
    assert not (out / CHECKPOINT).exists()


def test_checkpoint_loaded_without_pickle(tmp_path):
    from uavisac.engine.montecarlo import CheckpointError, _read_checkpoint

    p = tmp_path / "c.npz"
    np.savez(p, run_id=np.array("x"), next_trial=np.int64(64), totals=np.array([object()]),
             traces=np.zeros((0, 2, 2)), sha256=np.array("0"))
    with pytest.raises(CheckpointError, match="--overwrite"):
        _read_checkpoint(p, "x")


# ------------------------------------------------------------- overwrite and outputs
@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished montecarlo directory (with a trace) and a finished simulate directory."""
    d = tmp_path_factory.mktemp("done")
    mc = d / "mc"
    main(["montecarlo", "--trials", "64", "--slots", "5", "--seed", "1", "--trace-trial", "2",
          "--quiet", "--out", str(mc)])
    sim = d / "sim"
    main(["simulate", "--slots", "5", "--seed", "1", "--out", str(sim)])
    return mc, sim


@pytest.mark.parametrize("which, args, needle", [
    ("mc", ["montecarlo", "--trials", "64", "--slots", "5", "--seed", "2"], "different run"),
    ("mc", ["simulate", "--slots", "5"], "different run (montecarlo"),
    ("sim", ["montecarlo", "--trials", "64", "--slots", "5"], "different run (simulate"),
    ("mc", ["sweep", "SPEC"], "not a uavisac sweep store"),
    ("other", ["simulate", "--slots", "5"], "other files (notes.txt)"),
    ("other", ["montecarlo", "--trials", "64", "--slots", "5"], "other files"),
])
def test_other_results_refused_unchanged(finished, tmp_path, which, args, needle):
    if which == "other":
        out = tmp_path / "other"
        out.mkdir()
        (out / "notes.txt").write_text("mine\n")
    else:
        out = tmp_path / which
        shutil.copytree(finished[0] if which == "mc" else finished[1], out)
    spec = tmp_path / "s.toml"
    spec.write_text("trials = 64\nslots = 5\n[grid]\naltitude_m = [40]\n")
    args = [str(spec) if a == "SPEC" else a for a in args]
    before = _hashes(out)
    r = run_cli([*args, "--out", out], env=ENV)
    assert_one_line(r, 2, needle)
    assert _hashes(out) == before


def test_overwrite_replaces_and_leaves_no_old_file(finished, tmp_path):
    out = tmp_path / "mc"
    shutil.copytree(finished[0], out)
    assert (out / "traces.nc").exists()
    old = (out / "stats.csv").read_bytes()
    main(["montecarlo", "--trials", "64", "--slots", "5", "--seed", "2", "--quiet",
          "--overwrite", "--out", str(out)])
    assert (out / "stats.csv").read_bytes() != old
    assert not (out / "traces.nc").exists()  # the previous run's trace is not left behind
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 2 and summary["warnings"] == [] and summary["status"] == "ok"
    # the same command again is the same run: allowed, identical statistics
    new = (out / "stats.csv").read_bytes()
    main(["montecarlo", "--trials", "64", "--slots", "5", "--seed", "2", "--quiet",
          "--out", str(out)])
    assert (out / "stats.csv").read_bytes() == new


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_files_follow_the_umask(tmp_path, mask, mode):
    out = tmp_path / "sim"
    old = os.umask(mask)
    try:
        main(["simulate", "--slots", "3", "--out", str(out)])
    finally:
        os.umask(old)
    for name in ("trace.csv", "trace.nc", "summary.json", ".uavisac-run.json"):
        assert (out / name).stat().st_mode & 0o777 == mode, name


def test_out_not_writable(tmp_path, monkeypatch, capsys):
    from uavisac import io as output

    def refuse(*a, **k):
        raise PermissionError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(output.tempfile, "mkstemp", refuse)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--slots", "3", "--out", str(tmp_path / "ro")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not writable" in err and "Read-only" in err


def test_full_disk_is_one_line_exit_2_naming_the_path(tmp_path, monkeypatch, capsys):
    from uavisac import io as output

    real = output.os.fsync

    def full(fd):
        real(fd)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(output.os, "fsync", full)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--slots", "3", "--out", str(tmp_path / "full")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err
    assert str(tmp_path / "full") in err and ".tmp" not in err
    assert not [p for p in (tmp_path / "full").iterdir() if p.suffix == ".tmp"]


# ----------------------------------------------------------- failures and divergence
def test_nonfinite_montecarlo_statistics_fail(tmp_path, monkeypatch, capsys):
    from uavisac.engine import montecarlo as mc

    real = mc.stats_from_sums

    def with_nan(sums, trials, slot_s, **kw):
        ds = real(sums, trials, slot_s)
        ds["rmse_pos_m"].values[3] = np.nan
        return ds

    monkeypatch.setattr(mc, "stats_from_sums", with_nan)
    out = tmp_path / "mc"
    with pytest.raises(SystemExit) as exc:
        main(["montecarlo", "--trials", "64", "--slots", "5", "--quiet", "--out", str(out)])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not finite" in err and "slot 3" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"].startswith("failed") and summary["nonfinite"]
    assert json.loads((out / ".uavisac-run.json").read_text())["state"] == "failed"


def test_nonfinite_simulation_fails(tmp_path, monkeypatch, capsys):
    from uavisac.simulation import simulator
    from uavisac.simulation.closed_loop import F_NEES

    real = simulator.simulate

    def with_inf(*a, **k):
        res = real(*a, **k)
        res.trace[2, F_NEES] = np.inf
        return res

    monkeypatch.setattr(simulator, "simulate", with_inf)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--slots", "5", "--out", str(tmp_path / "s")])
    assert exc.value.code == 1
    assert "not finite" in capsys.readouterr().err


@pytest.mark.parametrize("error, code, needle", [
    (MemoryError(), 1, "out of memory"),
    (RuntimeError("boom"), 1, "internal error: RuntimeError: boom"),
    (OSError(errno.EIO, "Input/output error"), 1, "Input/output error"),
])
def test_unexpected_errors_one_line(tmp_path, monkeypatch, capsys, error, code, needle):
    from uavisac.simulation import simulator

    def fail(*a, **k):
        raise error

    monkeypatch.setattr(simulator, "simulate", fail)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--slots", "5", "--out", str(tmp_path / "s")])
    assert exc.value.code == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_sweep_run_error_exits_1(tmp_path, monkeypatch, capsys):
    from uavisac.sweep import SweepRunError, runner

    def fail(*a, **k):
        raise SweepRunError("grid point altitude_m=30 failed: ValueError: x")

    monkeypatch.setattr(runner, "run_sweep", fail)
    import uavisac.sweep as pkg

    monkeypatch.setattr(pkg, "run_sweep", fail)
    spec = tmp_path / "s.toml"
    spec.write_text("trials = 64\nslots = 5\n[grid]\naltitude_m = [30]\n")
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(spec), "--out", str(tmp_path / "s.zarr"), "--quiet"])
    assert exc.value.code == 1
    assert "grid point altitude_m=30 failed" in capsys.readouterr().err


def test_divergence_reported_by_simulate(tmp_path, capsys):
    out = tmp_path / "s"
    main(["simulate", "--slots", "20", "--param", "slot_s=10", "--out", str(out)])
    lines = capsys.readouterr().err.splitlines()
    assert lines and all(ln.startswith("uavisac: warning: ") for ln in lines)
    assert any(ln.startswith("uavisac: warning: filter divergence") for ln in lines)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["warnings"] and summary["status"] == "ok"
    assert summary["params"]["slot_s"] == 10.0


def test_divergence_reported_by_montecarlo(tmp_path, capsys):
    out = tmp_path / "mc"
    main(["montecarlo", "--trials", "64", "--slots", "20", "--policy", "right-above",
          "--param", "a1=1000", "--out", str(out)])
    err = capsys.readouterr().err
    assert "warning: filter divergence" in err
    assert json.loads((out / "summary.json").read_text())["warnings"]


def test_no_divergence_warning_in_the_reference_scenario(tmp_path, capsys):
    for policy in ("proposed", "right-above"):
        main(["montecarlo", "--trials", "256", "--slots", "100", "--policy", policy,
              "--quiet", "--out", str(tmp_path / policy)])
        assert json.loads((tmp_path / policy / "summary.json").read_text())["warnings"] == []
    assert "filter divergence" not in capsys.readouterr().err


def test_long_job_announced_then_interruptible(tmp_path):
    out = tmp_path / "long"
    proc = subprocess.Popen([*UAVISAC, "montecarlo", "--trials", str(10**12), "--slots",
                             "100", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV,
                            start_new_session=True)
    try:
        first = proc.stderr.readline()
        assert "note: this run has 1e+14 trial-steps" in first and "days" in first
        os.killpg(proc.pid, signal.SIGINT)
        rest = proc.communicate(timeout=60)[1]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130
    assert "interrupted; run the same command again to resume" in rest


# ----------------------------------------------------------------------- precedence
def test_param_overrides_the_scenario_file(tmp_path):
    from uavisac.cli.common import resolve_run_inputs

    root = Path(__file__).resolve().parent.parent
    cfg = root / "examples" / "scenario.toml"
    assert resolve_run_inputs(cfg, None, None, None, None, None).alpha == 0.5
    assert resolve_run_inputs(cfg, ["alpha=0.9"], None, None, None, None).alpha == 0.9
    assert resolve_run_inputs(cfg, None, None, 0.7, None, None).alpha == 0.7
    got = resolve_run_inputs(cfg, ["altitude_m=70"], None, None, None, None)
    assert got.params.altitude_m == 70.0
    assert resolve_run_inputs(cfg, None, None, None, None, None, altitude=60).params \
        .altitude_m == 60.0
    out = tmp_path / "s"
    main(["simulate", "--config", str(cfg), "--param", "alpha=0.9", "--slots", "5",
          "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["alpha"] == 0.9 and summary["params"]["alpha"] == 0.9


def test_outrun_warning_and_flag(tmp_path, capsys):
    """A long CV run in which the object's random-walk speed outgrows the UAV's is warned
    about (and flagged); the same with a bounded speed is not."""
    out = tmp_path / "mc"
    main(["montecarlo", "--trials", "128", "--slots", "400", "--policy", "fixed-angle",
          "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    assert "warning: the object is faster than the UAV" in err
    summary = json.loads((out / "summary.json").read_text())
    assert any("faster than the UAV" in w for w in summary["warnings"])
    cfg = tmp_path / "bounded.toml"
    cfg.write_text("object_speed_tau_s = 5.0\n")
    main(["montecarlo", "--trials", "128", "--slots", "400", "--policy", "fixed-angle",
          "--quiet", "--config", str(cfg), "--out", str(tmp_path / "b")])
    assert "faster than the UAV" not in capsys.readouterr().err
