"""Hostile outputs: every command that writes, and the inputs it reads, as a user would.

Issue 17, defects 1, 3, 7, 9, 11 and 12. The matrix runs every file-writing command
(``simulate``, ``montecarlo``, ``sweep``, ``plot``, ``figure``, ``reproduce`` and the Stone Soup
example) against every bad ``--out`` in-process (fast: no engine runs, every case is refused
before any work); a few cases run as subprocesses, where the real process boundary matters
(warnings on stderr, two processes on one directory, a device that must stay a device).

Read-only places: as root ``chmod`` does not stop writes, so the directory is made immutable
with ``chattr +i`` (ext4 and most local file systems); as another user ``chmod 0555``; if
neither works the read-only cases are skipped.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from test_hostile import UAVISAC, assert_one_line, run_cli
from uavisac import io as output
from uavisac.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
#: The environment of a new user: Python warnings not silenced.
USER_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
SPEC = "trials = 64\nslots = 3\nseed = 1\n[grid]\naltitude_m = [30, 50]\n"


def _example():
    path = ROOT / "examples" / "stonesoup_tracking.py"
    spec = importlib.util.spec_from_file_location("stonesoup_tracking_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run_main(argv, capsys) -> tuple[int, str]:
    """Run ``uavisac ARGV`` in this process: (exit status, stderr)."""
    try:
        main([str(a) for a in argv])
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def _run_example(argv, capsys) -> tuple[int, str]:
    code = _example().cli([str(a) for a in argv])
    return code, capsys.readouterr().err


def _one_line(code, err, needles, prefix="uavisac: error: "):
    assert code == 2, (code, err)
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(prefix), lines[0]
    assert ".tmp" not in lines[0], lines[0]  # never a temporary file
    for n in needles:
        assert n in lines[0], (n, lines[0])


def _hashes(d: Path) -> dict:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file() and not p.is_symlink()}


@contextlib.contextmanager
def read_only(d: Path):
    """``d`` made read-only for this process (chattr +i as root, chmod 0555 otherwise)."""
    d.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0:
        if not shutil.which("chattr") or subprocess.run(
                ["chattr", "+i", str(d)], capture_output=True).returncode:
            pytest.skip("root and no chattr +i here: cannot make a read-only directory")
        try:
            yield d
        finally:
            subprocess.run(["chattr", "-i", str(d)], check=True)
    else:
        d.chmod(0o555)
        try:
            yield d
        finally:
            d.chmod(0o755)


def make_store(path: Path, spec_file: Path) -> Path:
    """A small complete sweep store written through the store API (no engine run)."""
    from uavisac.sweep import load_spec
    from uavisac.sweep.store import open_writer, stat_names

    spec = load_spec(spec_file)
    rng = np.random.default_rng(0)
    with open_writer(path, spec) as w:
        for i in range(spec.n_points):
            data = rng.uniform(0.01, 1.0, (len(stat_names()), spec.slots + 1))
            w.write_point(spec.point(i).indices, stat_names(), data)
    return path


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    d = tmp_path_factory.mktemp("outputs")
    (d / "file.txt").write_text("a file\n")
    spec = d / "spec.toml"
    spec.write_text(SPEC)
    store = make_store(d / "store.zarr", spec)
    os.mkfifo(d / "fifo")
    elsewhere = d / "elsewhere.txt"
    elsewhere.write_text("not uavisac's\n")
    os.symlink(elsewhere, d / "link")
    return {"d": d, "spec": spec, "store": store, "elsewhere": elsewhere}


# --------------------------------------------------------------- the writing commands
def _command(name, e, out, overwrite=False):
    """argv of writing command ``name`` with ``--out out`` (tiny sizes)."""
    tail = ["--out", out] + (["--overwrite"] if overwrite else [])
    return {
        "simulate": ["simulate", "--slots", "3", *tail],
        "montecarlo": ["montecarlo", "--trials", "64", "--slots", "3", "--quiet", *tail],
        "sweep": ["sweep", e["spec"], "--quiet", "--workers", "1", *tail],
        "plot": ["plot", e["store"], "--x", "altitude_m", "--y", "rmse_pos_m", *tail],
        "figure": ["figure", "2a", *tail],
        "reproduce": ["reproduce", *tail],
        "example": tail,
    }[name]


WRITERS = ["simulate", "montecarlo", "sweep", "plot", "figure", "reproduce", "example"]
#: (case, --out relative to the test directory or literal, needles in the message)
BAD_OUTS = [
    ("empty", "", ["--out", "is empty"]),
    ("devnull", "/dev/null", ["'/dev/null'", "device"]),
    ("fifo", "{d}/fifo", ["fifo'", "FIFO"]),
    ("symlink", "{d}/link", ["link'"]),
    ("through-a-file", "{d}/file.txt/x", ["file.txt/x'", "leads through"]),
    ("not-utf8", "{d}/\udcffname", ["\\xffname'", "not a valid UTF-8 name"]),
    ("too-long", "{d}/" + "n" * 300, ["n" * 300, "longer than the file system allows"]),
    ("wrong-kind", None, []),  # a file where a directory is expected, or the reverse
]


def _bad_out(case, e, writer):
    d = e["d"]
    _, text, needles = next(c for c in BAD_OUTS if c[0] == case)
    if case == "wrong-kind":
        if writer == "plot":
            return str(d), [f"'{d}'", "is a directory"]
        return str(d / "file.txt"), ["file.txt'", "not a directory"]
    if case == "symlink":  # a link to a file: never replaced, never written through
        needles = needles + (["symbolic link"] if writer == "plot" else ["not a directory"])
    return text.format(d=d), needles


@pytest.mark.parametrize("case", [c[0] for c in BAD_OUTS])
@pytest.mark.parametrize("writer", WRITERS)
def test_every_writer_refuses_every_bad_out(env, capsys, writer, case):
    """Every writing command: one line naming the user's path, exit 2, nothing changed
    (the device stays a device, the FIFO a FIFO, the link's target untouched)."""
    out, needles = _bad_out(case, env, writer)
    before = _hashes(env["d"])
    for overwrite in (False, True):  # --overwrite never replaces what is not a regular file
        argv = _command(writer, env, out, overwrite)
        run = _run_example if writer == "example" else _run_main
        code, err = run(argv, capsys)
        prefix = "stonesoup_tracking: error: " if writer == "example" else "uavisac: error: "
        _one_line(code, err, needles, prefix)
    assert _hashes(env["d"]) == before
    assert Path("/dev/null").is_char_device()
    assert (env["d"] / "fifo").is_fifo() and (env["d"] / "link").is_symlink()
    assert env["elsewhere"].read_text() == "not uavisac's\n"


@pytest.mark.parametrize("writer", WRITERS)
def test_every_writer_refuses_a_read_only_place(env, tmp_path, capsys, writer):
    with read_only(tmp_path / "ro") as ro:
        out = ro / ("p.png" if writer == "plot" else "sub")
        code, err = (_run_example if writer == "example" else _run_main)(
            _command(writer, env, out), capsys)
        prefix = "stonesoup_tracking: error: " if writer == "example" else "uavisac: error: "
        _one_line(code, err, [f"'{out}'"],
                  prefix)
        assert "not permitted" in err or "not writable" in err or "denied" in err
        assert list(ro.iterdir()) == []


def test_read_only_by_monkeypatch_names_the_directory(tmp_path, monkeypatch, capsys):
    """The same without chattr: creating the probe file fails with EROFS."""
    def refuse(*a, **k):
        raise PermissionError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(output.tempfile, "mkstemp", refuse)
    code, err = _run_main(["simulate", "--slots", "3", "--out", tmp_path / "ro"], capsys)
    _one_line(code, err, [f"'{tmp_path / 'ro'}'", "not writable", "Read-only"])


def test_devnull_stays_a_device_in_a_subprocess(env):
    """Issue 17 defect 1: as root, plot --out /dev/null replaced the device by a file."""
    for args in (["plot", env["store"], "--x", "altitude_m", "--y", "rmse_pos_m"],
                 ["figure", "2a"]):
        for extra in ([], ["--overwrite"]):
            r = run_cli([*args, "--out", "/dev/null", *extra], env=USER_ENV)
            assert_one_line(r, 2, "'/dev/null'")
            assert Path("/dev/null").is_char_device()


# ----------------------------------------------------------- existing files, ownership
def test_plot_refuses_existing_png_or_csv_without_overwrite(env, tmp_path, capsys):
    """Neither p.png nor the p.csv beside it is replaced without --overwrite."""
    plot = ["plot", env["store"], "--x", "altitude_m", "--y", "rmse_pos_m"]
    for existing in ("p.png", "p.csv"):
        d = tmp_path / existing
        d.mkdir()
        (d / existing).write_text("the user's\n")
        code, err = _run_main([*plot, "--out", d / "p.png"], capsys)
        _one_line(code, err, [f"'{d / existing}'", "exists", "--overwrite"])
        assert [p.name for p in d.iterdir()] == [existing]
        assert (d / existing).read_text() == "the user's\n"
        code, err = _run_main([*plot, "--out", d / "p.png", "--overwrite"], capsys)
        assert code == 0, err
        assert (d / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (d / "p.csv").read_text().startswith("altitude_m,")


def test_figure_rewrites_its_own_files_but_not_others(tmp_path, capsys):
    out = tmp_path / "figs"
    code, err = _run_main(["figure", "2a", "--out", out], capsys)
    assert code == 0, err
    first = _hashes(out)
    code, err = _run_main(["figure", "2a", "--out", out], capsys)  # its own files: fine
    assert code == 0, err
    assert set(_hashes(out)) == set(first)
    other = tmp_path / "other"
    other.mkdir()
    (other / "fig2a.csv").write_text("the user's\n")
    code, err = _run_main(["figure", "2a", "--out", other], capsys)
    _one_line(code, err, [f"'{other / 'fig2a.csv'}'", "--overwrite"])
    assert (other / "fig2a.csv").read_text() == "the user's\n"
    code, err = _run_main(["figure", "2a", "--out", other, "--overwrite"], capsys)
    assert code == 0, err
    assert (other / "fig2a.csv").read_text().startswith("x_m") or \
        (other / "fig2a.csv").read_text() != "the user's\n"


def test_a_fifo_among_the_results_is_refused_even_with_overwrite(tmp_path, capsys):
    out = tmp_path / "sim"
    out.mkdir()
    os.mkfifo(out / "trace.csv")
    for extra in ([], ["--overwrite"]):
        code, err = _run_main(["simulate", "--slots", "3", "--out", out, *extra], capsys)
        _one_line(code, err, [f"'{out / 'trace.csv'}'"])
        assert (out / "trace.csv").is_fifo()


def test_atomic_writer_never_replaces_a_device_or_a_link(tmp_path):
    target = tmp_path / "target"
    target.write_text("kept\n")
    link = tmp_path / "link"
    os.symlink(target, link)
    for p in (Path("/dev/null"), link, tmp_path):
        with pytest.raises(output.OutputError, match="uavisac replaces only regular files"):
            output.atomic_write_bytes(p, b"x")
    assert target.read_text() == "kept\n" and link.is_symlink()
    assert Path("/dev/null").is_char_device()


# ------------------------------------------------------------------------ disk full
def test_full_disk_while_writing_netcdf_names_the_file(tmp_path, monkeypatch, capsys):
    """HDF5 says only "HDF error" when the disk is full: the message says what it is."""
    import xarray as xr

    def hdf_error(self, path, *a, **k):
        Path(path).write_bytes(b"partial")
        raise RuntimeError(f"NetCDF: HDF error: {path!r}")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", hdf_error)
    monkeypatch.setattr(output, "_free_bytes", lambda d: 0)
    out = tmp_path / "full"
    code, err = _run_main(["simulate", "--slots", "3", "--out", out], capsys)
    _one_line(code, err, [f"'{out / 'trace.nc'}'", "No space left on device"])
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


# -------------------------------------------------------------- defect 3: exit 2 not 1
def test_threads_zero_is_bad_input(tmp_path, capsys):
    code, err = _run_main(["montecarlo", "--trials", "64", "--slots", "3", "--threads", "0",
                           "--out", tmp_path / "m"], capsys)
    _one_line(code, err, ["threads=0", "allowed: 1.."])
    assert not (tmp_path / "m").exists()


def test_trajectory_csv_not_a_name_is_bad_input(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    for value in ("5", "true", '""'):
        cfg.write_text(f"trajectory_csv = {value}\n")
        code, err = _run_main(["simulate", "--slots", "3", "--config", cfg, "--out",
                               tmp_path / "s"], capsys)
        _one_line(code, err, ["trajectory_csv=", "allowed: the name of a CSV file"])


def test_sweep_out_current_directory_is_bad_input(env, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    for out in (".", "..", str(empty)):
        r = run_cli(["sweep", env["spec"], "--out", out], cwd=empty, env=USER_ENV)
        assert_one_line(r, 2, ("current directory", "--out sweep.zarr"))
    assert list(empty.iterdir()) == []


@pytest.mark.parametrize("spec_attr", ["not json", "[1, 2]", '{"grid": 3}'])
def test_store_whose_spec_is_not_json(env, tmp_path, capsys, spec_attr):
    import zarr

    store = tmp_path / "s.zarr"
    shutil.copytree(env["store"], store)
    group = zarr.open_group(str(store), mode="r+")
    group.attrs["uavisac_sweep_spec"] = spec_attr
    code, err = _run_main(["plot", store, "--x", "altitude_m", "--y", "rmse_pos_m", "--out",
                           tmp_path / "p.png"], capsys)
    _one_line(code, err, [f"'{store}'", "damaged", "uavisac_sweep_spec"])
    code, err = _run_main(["sweep", env["spec"], "--out", store], capsys)
    _one_line(code, err, [f"'{store}'", "damaged"])


def test_not_utf8_out_leaves_no_running_manifest(tmp_path, capsys):
    out = str(tmp_path) + "/\udcffrun"
    for cmd in (["simulate", "--slots", "3"], ["montecarlo", "--trials", "64", "--slots", "3"]):
        code, err = _run_main([*cmd, "--out", out], capsys)
        _one_line(code, err, ["\\xffrun'", "not a valid UTF-8 name"])
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------- defect 7: stderr, numbers
def test_huge_trajectory_values_one_line_no_runtime_warning(tmp_path):
    (tmp_path / "big.csv").write_text("time_s,position_m\n0,1e308\n1,-1e308\n2,1e308\n")
    (tmp_path / "big.toml").write_text('trajectory_csv = "big.csv"\n')
    r = run_cli(["simulate", "--slots", "3", "--config", tmp_path / "big.toml", "--out",
                 tmp_path / "o"], env=USER_ENV)
    assert_one_line(r, 2, ("big.csv", "too large"))
    assert "RuntimeWarning" not in r.stderr
    assert not (tmp_path / "o").exists()


def test_library_warning_does_not_reach_the_user(env, tmp_path):
    """A warning emitted inside a command (here: injected into zarr's open_group) is not
    printed before the command's own lines; ``-W`` still shows it."""
    code = (
        "import sys, warnings, zarr\n"
        "real = zarr.open_group\n"
        "def noisy(*a, **k):\n"
        "    warnings.warn('injected zarr warning', UserWarning)\n"
        "    return real(*a, **k)\n"
        "zarr.open_group = noisy\n"
        "from uavisac.cli.main import main\n"
        "main(sys.argv[1:])\n")
    args = ["plot", str(env["store"]), "--x", "altitude_m", "--y", "rmse_pos_m", "--out",
            str(tmp_path / "p.png")]
    r = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                       env=USER_ENV, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stderr == "", r.stderr
    r = subprocess.run([sys.executable, "-W", "default", "-c", code, *args, "--overwrite"],
                       capture_output=True, text=True, env=USER_ENV, timeout=120)
    assert "injected zarr warning" in r.stderr  # the test can fail: the warning is real


def test_no_resuming_note_before_a_refusal(tmp_path, monkeypatch, capsys):
    """A resumable directory and a bad --threads: the refusal alone, no "resuming" line."""
    from uavisac.engine import montecarlo as mc

    out = tmp_path / "m"
    args = ["montecarlo", "--trials", "128", "--slots", "3", "--out", out]
    code, err = _run_main([*args, "--quiet"], capsys)
    assert code == 0, err
    monkeypatch.setattr(mc, "checkpoint_next_trial", lambda *a, **k: 64)
    code, err = _run_main([*args, "--threads", "999"], capsys)
    _one_line(code, err, ["threads=999"])
    assert "resuming" not in err


def test_nonfinite_message_shows_plain_numbers():
    from uavisac.checks import assess

    nan = np.array([np.nan, 1.0])
    ok = np.ones(2)
    health = assess(nan, ok, ok, ok, ok, trials=10)
    assert health.nonfinite and "rmse_pos_m is nan at slot 1" in health.nonfinite[0]
    assert "np.float64" not in " ".join(health.nonfinite)
    assert output.plain(np.float64(0.5)) == 0.5 and type(output.plain(np.int64(3))) is int


# ------------------------------------------------------------ defect 9: one writer
def test_locked_directory_refused_with_and_without_overwrite(env, tmp_path):
    """A directory held by another writer (the lock taken here, in another process than
    the commands') is refused by every directory command, also with --overwrite, and left
    as it was."""
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("x\n")
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        for writer in ("simulate", "montecarlo", "figure"):
            for overwrite in (False, True):
                r = run_cli(_command(writer, env, out, overwrite), env=USER_ENV)
                assert_one_line(r, 2, (f"'{out}'", "in use by another uavisac run"))
        store = tmp_path / "store.zarr"
        shutil.copytree(env["store"], store)
        sfd = os.open(store, os.O_RDONLY)
        fcntl.flock(sfd, fcntl.LOCK_EX)
        try:
            for overwrite in (False, True):
                t0 = time.perf_counter()
                r = run_cli(_command("sweep", env, store, overwrite), env=USER_ENV)
                assert_one_line(r, 2, (f"'{store}'", "in use by another uavisac sweep"))
                assert time.perf_counter() - t0 < 30  # refused before a cluster starts
        finally:
            os.close(sfd)
    finally:
        os.close(fd)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_second_montecarlo_on_one_out_is_refused_while_the_first_runs(tmp_path):
    out = tmp_path / "mc"
    args = ["montecarlo", "--trials", "10000000", "--slots", "50", "--quiet", "--out", out]
    first = subprocess.Popen([*UAVISAC, *map(str, args)], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, env=USER_ENV)
    try:
        deadline = time.time() + 120
        while not (out / output.MANIFEST).exists():
            assert first.poll() is None and time.time() < deadline, first.stderr.read()
            time.sleep(0.2)
        manifest = (out / output.MANIFEST).read_bytes()
        for extra in ([], ["--overwrite"]):
            r = run_cli([*args, *extra], env=USER_ENV)
            assert_one_line(r, 2, (f"'{out}'", "in use by another uavisac run"))
        r = run_cli(["simulate", "--slots", "3", "--out", out, "--overwrite"], env=USER_ENV)
        assert_one_line(r, 2, "in use by another uavisac run")
        assert (out / output.MANIFEST).read_bytes() == manifest
        assert json.loads(manifest)["command"] == "montecarlo"
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=60)
    assert first.returncode == 130


def test_lock_is_released_at_exit(tmp_path, capsys):
    out = tmp_path / "s"
    for _ in range(2):
        code, err = _run_main(["simulate", "--slots", "3", "--out", out], capsys)
        assert code == 0, err
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # free again
    finally:
        os.close(fd)


# ------------------------------------------------------------ defect 11: the words
@pytest.mark.parametrize("what, path, needle", [
    ("directory", "{d}", "is a directory, not a file"),
    ("device", "/dev/null", "is a device, not a file"),
])
def test_input_that_is_not_a_file_is_named(env, tmp_path, capsys, what, path, needle):
    p = path.format(d=env["d"])
    code, err = _run_main(["simulate", "--config", p, "--out", tmp_path / "o"], capsys)
    _one_line(code, err, [f"scenario file '{p}'", needle])
    assert "not found" not in err
    cfg = tmp_path / "t.toml"
    cfg.write_text(f'trajectory_csv = "{p}"\n')
    code, err = _run_main(["simulate", "--config", cfg, "--out", tmp_path / "o"], capsys)
    _one_line(code, err, [f"trajectory file '{p}'", needle])
    code, err = _run_main(["sweep", p, "--out", tmp_path / "x.zarr"], capsys)
    _one_line(code, err, [f"sweep spec '{p}'", needle])


def test_utf8_bom_accepted_in_toml_and_csv(tmp_path, capsys):
    """A byte-order mark (as Windows editors write it) changes nothing: the same results."""
    csv = "time_s,position_m\n0,0\n10,80\n"
    for bom, tag in ((b"", "plain"), (b"\xef\xbb\xbf", "bom")):
        (tmp_path / f"{tag}.csv").write_bytes(bom + csv.encode())
        (tmp_path / f"{tag}.toml").write_bytes(
            bom + f'slots = 5\ntrajectory_csv = "{tag}.csv"\n'.encode())
        code, err = _run_main(["simulate", "--config", tmp_path / f"{tag}.toml", "--out",
                               tmp_path / tag], capsys)
        assert code == 0, err
    plain = json.loads((tmp_path / "plain" / "summary.json").read_text())
    bom = json.loads((tmp_path / "bom" / "summary.json").read_text())
    assert plain["metrics"] == bom["metrics"]
    assert (tmp_path / "plain" / "trace.csv").read_bytes() == \
        (tmp_path / "bom" / "trace.csv").read_bytes()


def test_plot_on_a_non_store_says_so(env, tmp_path, capsys):
    for p in (env["d"], env["spec"]):
        code, err = _run_main(["plot", p, "--x", "altitude_m", "--y", "rmse_pos_m",
                               "--out", tmp_path / "p.png"], capsys)
        _one_line(code, err, [f"'{p}'", "is not a uavisac sweep store"])
        assert "choose another --out" not in err


def test_nees_below_the_band_is_conservative_above_is_divergent():
    from uavisac.checks import assess

    ok = np.full(50, 0.01)
    low = assess(ok, ok, np.ones(50), np.ones(50), np.full(50, 0.19), trials=1000)
    assert any(w.startswith("filter conservative") and "below" in w for w in low.warnings)
    assert not any("diverg" in w for w in low.warnings)
    high = assess(ok, ok, np.ones(50), np.ones(50), np.full(50, 1e3), trials=1000)
    assert any(w.startswith("filter overconfident/divergent") and "above" in w
               for w in high.warnings)
    fine = assess(ok, ok, np.ones(50), np.ones(50), np.full(50, 2.0), trials=1000)
    assert not fine.warnings


def test_outrun_warning_worded_by_the_truth_model():
    from uavisac.checks import assess
    from uavisac.simulation.scenario import Scenario

    ok = np.full(5, 0.01)
    two = np.full(5, 2.0)

    def warn(scenario):
        h = assess(ok, ok, np.ones(5), np.ones(5), two, trials=1000,
                   outrun=(0.5, "the slots", 30.0, scenario))
        (w,) = h.warnings
        return w

    given = warn(Scenario(trajectory_csv="road.csv"))
    assert "given trajectory (road.csv)" in given and "random walk" not in given
    bounded = warn(Scenario(object_speed_tau_s=5.0))
    assert "object_speed_tau_s=5" in bounded and "random walk" not in bounded
    assert "CV random walk" in warn(Scenario()) and "CV random walk" in warn(None)


# ------------------------------------------------------ defect 12: the Stone Soup example
@pytest.mark.parametrize("args, needle", [
    (["--seed", "-1"], "--seed -1 is not allowed"),
    (["--seed", str(2**64)], f"--seed {2**64} is not allowed"),
    (["--steps", "0"], "--steps 0 is not allowed"),
    (["--steps", "x"], "--steps"),
])
def test_example_bad_arguments_one_line(tmp_path, args, needle):
    pytest.importorskip("stonesoup")
    r = subprocess.run([sys.executable, ROOT / "examples" / "stonesoup_tracking.py",
                        "--out", tmp_path / "o", *args], capture_output=True, text=True,
                       env=USER_ENV, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("stonesoup_tracking: error: "), r.stderr
    assert needle in lines[0]
    assert not (tmp_path / "o").exists()


def test_example_library_call_refuses_zero_steps(tmp_path):
    from uavisac.params import ParameterError

    with pytest.raises(ParameterError, match="steps"):
        _example().main(tmp_path, steps=0)
    assert not list(tmp_path.iterdir())
