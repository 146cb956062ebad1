"""Hostile inputs to every command, run as a user would (subprocesses).

Each case asserts the exit status (2 bad input, 1 runtime failure), exactly one line on
stderr naming the problem, no ``Traceback``, and, where it matters, that nothing was written.
The cases are independent (own directories) and run in parallel threads, each in its own
subprocess, so the whole table costs a few seconds of wall time.
"""

from __future__ import annotations

import concurrent.futures
import os
import subprocess
import sys
from pathlib import Path

import pytest

_SCRIPT = Path(sys.executable).with_name("uavisac")
UAVISAC = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "uavisac"]
ROOT = Path(__file__).resolve().parent.parent


def run_cli(args, timeout=120, env=None, cwd=None, **kw):
    """Run ``uavisac ARGS``; returns the CompletedProcess (text)."""
    return subprocess.run([*UAVISAC, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=cwd, **kw)


def assert_one_line(r, code, needle):
    """Exit status ``code``, one stderr line containing ``needle``, no traceback."""
    assert r.returncode == code, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("uavisac: error: "), lines[0]
    for n in needle if isinstance(needle, tuple) else (needle,):
        assert n in lines[0], (n, lines[0])


def _spec(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


SMALL_SPEC = "trials = 64\nslots = 10\nseed = 1\n[grid]\naltitude_m = [30, 50]\n"


def _cases(d: Path):
    """(id, args, exit status, needle(s), path that must stay absent or None)."""
    (d / "file.txt").write_text("not a directory\n")
    (d / "latin1.toml").write_bytes("slots = 10\n# caf\xe9\n".encode("latin-1"))
    (d / "badtoml.toml").write_text("slots = = 10\n")
    (d / "empty.csv").write_text("")
    (d / "header.csv").write_text("time_s,position_m\n")
    (d / "traj_empty.toml").write_text('trajectory_csv = "empty.csv"\n')
    (d / "traj_header.toml").write_text('trajectory_csv = "header.csv"\n')
    (d / "dup.toml").write_text("alpha = 0.3\n[params]\nalpha = 0.4\n")
    small = _spec(d / "small.toml", SMALL_SPEC)
    latin_spec = d / "latin_spec.toml"
    latin_spec.write_bytes(SMALL_SPEC.encode() + "# \xe9t\xe9\n".encode("latin-1"))
    values = ", ".join(str(30 + i / 1000) for i in range(1000))
    huge = _spec(d / "huge.toml", f"trials = 64\nslots = 10\n[grid]\naltitude_m = [{values}]\n"
                 f"alpha = [{', '.join(str(i / 1000) for i in range(1000))}]\n")
    overflow = _spec(d / "overflow.toml",
                     "trials = 64\nslots = 10\n[grid]\nprocess_noise = [5, 1e300]\n")
    big_seed = str(2**64)
    out = d / "o"
    sim = ["simulate", "--slots", "5"]
    mc = ["montecarlo", "--trials", "64", "--slots", "5"]
    cases = [
        # --out
        ("sim-out-empty", [*sim, "--out", ""], 2, "--out is empty", None),
        ("sim-out-devnull", [*sim, "--out", "/dev/null"], 2, "not a directory", None),
        ("sim-out-file", [*sim, "--out", d / "file.txt"], 2, "not a directory", None),
        ("sim-out-under-file", [*sim, "--out", d / "file.txt" / "x"], 2, "leads through",
         None),
        ("mc-out-devnull", [*mc, "--out", "/dev/null"], 2, "not a directory", None),
        ("mc-out-empty", [*mc, "--out", ""], 2, "--out is empty", None),
        ("sweep-out-devnull", ["sweep", small, "--out", "/dev/null"], 2, "not a directory",
         None),
        ("sweep-out-file", ["sweep", small, "--out", d / "file.txt"], 2, "not a directory",
         None),
        ("sweep-out-empty", ["sweep", small, "--out", ""], 2, "--out is empty", None),
        ("fig-out-devnull", ["figure", "2b", "--out", "/dev/null"], 2, "not a directory", None),
        # extreme finite parameter values
        *[(f"sim-{n}-{v}", [*sim, "--param", f"{n}={v}", "--out", out / f"p-{n}-{v}"], 2,
           (f"{n}=", "allowed"), out / f"p-{n}-{v}" / "summary.json")
          for n, v in [("process_noise", "1e300"), ("slot_s", "1e-300"),
                       ("altitude_m", "1e300"), ("a1", "1e-300"), ("a3", "1e300"),
                       ("tx_power_dbm", "1e300"), ("n_tx", "1e300"), ("carrier_hz", "1e-300"),
                       ("rcs_m2", "1e300"), ("radar_noise_dbm", "-1e300"),
                       ("max_speed_mps", "1e-300"), ("n_symbols", "1e20")]],
        ("mc-process-noise", [*mc, "--param", "process_noise=1e300", "--out", out / "m1"], 2,
         "process_noise=", out / "m1" / "stats.csv"),
        ("os-altitude", ["optimal-state", "--altitude", "1e300"], 2, "altitude_m=", None),
        ("os-a2", ["optimal-state", "--param", "a2=1e-300"], 2, "a2=", None),
        ("sim-altitude-flag", [*sim, "--altitude", "0.5", "--out", out / "alt"], 2,
         "altitude_m=0.5", None),
        ("sweep-grid-overflow", ["sweep", overflow, "--out", d / "ov.zarr"], 2,
         "process_noise=1e+300", d / "ov.zarr"),
        # files
        ("sim-latin1-toml", [*sim, "--config", d / "latin1.toml", "--out", out / "l"], 2,
         "not UTF-8", None),
        ("sim-bad-toml", [*sim, "--config", d / "badtoml.toml", "--out", out / "b"], 2,
         "not valid TOML", None),
        ("sweep-latin1-spec", ["sweep", latin_spec, "--out", d / "l.zarr"], 2, "not UTF-8",
         d / "l.zarr"),
        ("sim-empty-csv", ["simulate", "--config", d / "traj_empty.toml", "--out", out / "e"],
         2, "empty.csv", out / "e" / "summary.json"),
        ("sim-header-csv", ["simulate", "--config", d / "traj_header.toml", "--out",
                            out / "h"], 2, "header.csv", out / "h" / "summary.json"),
        ("sim-missing-config", [*sim, "--config", d / "nope.toml", "--out", out / "n"], 2,
         "nope.toml", None),
        ("plot-missing", ["plot", d / "nope.zarr", "--x", "altitude_m", "--y", "rmse_pos_m"],
         2, "not found", None),
        ("plot-not-a-store", ["plot", d, "--x", "altitude_m", "--y", "rmse_pos_m"], 2,
         "not a uavisac sweep store", None),
        # precedence and duplicates
        ("sim-dup-file", [*sim, "--config", d / "dup.toml", "--out", out / "d"], 2,
         "given twice", None),
        ("sim-dup-flag", [*sim, "--alpha", "0.2", "--param", "alpha=0.3", "--out", out / "d2"],
         2, "given twice", None),
        ("sim-dup-param", [*sim, "--param", "alpha=0.2", "--param", "alpha=0.3", "--out",
                           out / "d3"], 2, "given twice", None),
        ("mc-dup-altitude", [*mc, "--altitude", "40", "--param", "altitude_m=60", "--out",
                             out / "d4"], 2, "given twice", None),
        # seeds, sizes, workers
        ("sim-seed-2**64", [*sim, "--seed", big_seed, "--out", out / "s1"], 2,
         "2**64 - 1", out / "s1" / "summary.json"),
        ("mc-seed-2**64", [*mc, "--seed", big_seed, "--out", out / "s2"], 2, "2**64 - 1",
         out / "s2" / "stats.csv"),
        ("mc-seed-negative", [*mc, "--seed", "-1", "--out", out / "s3"], 2, "seed=-1", None),
        ("mc-trials-0", ["montecarlo", "--trials", "0", "--out", out / "t0"], 2, "trials=0",
         None),
        ("mc-threads-64", [*mc, "--threads", "64", "--out", out / "th"], 2, "threads=64",
         out / "th" / "stats.csv"),
        ("mc-trace-out-of-range", [*mc, "--trace-trial", "64", "--out", out / "tr"], 2,
         "--trace-trial 64", None),
        ("mc-memory", ["montecarlo", "--trials", "64", "--slots", "10000000000",
                       "--trace-trial", "0", "--out", out / "mem"], 2, "GiB of memory",
         out / "mem" / "stats.csv"),
        ("sim-memory", ["simulate", "--slots", "100000000000", "--out", out / "mem2"], 2,
         "GiB of memory", out / "mem2" / "summary.json"),
        ("sweep-huge-grid", ["sweep", huge, "--out", d / "huge.zarr"], 2,
         ("1,000,000 points", "at most 100,000"), d / "huge.zarr"),
        ("sweep-workers-64", ["sweep", small, "--out", d / "w.zarr", "--workers", "64"], 2,
         "workers=64", d / "w.zarr"),
        ("sweep-workers-0", ["sweep", small, "--out", d / "w0.zarr", "--workers", "0"], 2,
         "workers=0", d / "w0.zarr"),
        ("sweep-scheduler-garbage", ["sweep", small, "--out", d / "g.zarr", "--scheduler",
                                     "notanaddress"], 2, "not a scheduler address",
         d / "g.zarr"),
        ("sweep-scheduler-unreachable", ["sweep", small, "--out", d / "u.zarr", "--scheduler",
                                         "tcp://127.0.0.1:9"], 1, "could not connect",
         d / "u.zarr"),
        ("figure-unknown", ["figure", "nope", "--out", out / "f"], 2, "unknown figure", None),
        ("unknown-option", ["simulate", "--bogus"], 2, "--bogus", None),
    ]
    return cases


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile")
    cases = _cases(d)
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    with concurrent.futures.ThreadPoolExecutor(max_workers=6) as pool:
        futs = {c[0]: pool.submit(run_cli, c[1], env=env) for c in cases}
        return {c[0]: (c, futs[c[0]].result()) for c in cases}


def _ids():
    import tempfile

    with tempfile.TemporaryDirectory() as t:
        return [c[0] for c in _cases(Path(t))]


CASE_IDS = _ids()


@pytest.mark.parametrize("case_id", CASE_IDS)
def test_hostile_cli_case(results, case_id):
    (_, _, code, needle, absent), r = results[case_id]
    assert_one_line(r, code, needle)
    if absent is not None:
        assert not Path(absent).exists(), f"{absent} was written"


def test_number_of_cases():
    assert len(CASE_IDS) >= 50
