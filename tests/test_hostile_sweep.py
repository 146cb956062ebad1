"""Hostile conditions for sweep stores: damaged chunks, metadata, markers; SIGINT mid-sweep.

Stores are computed in this process on a one-worker in-process (threads) Dask cluster; the
CLI's ``plot`` and ``sweep`` then meet the damaged copies as a user would (subprocesses).
"""

from __future__ import annotations

import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

from test_hostile import assert_one_line, run_cli
from test_hostile_runs import ENV, _interrupt
from uavisac.sweep import SweepStoreError, open_sweep, parse_spec, run_sweep
from uavisac.sweep.store import damaged_points, done_mask, stat_names

SPEC = {"trials": 64, "slots": 20, "seed": 3,
        "grid": {"altitude_m": [30.0, 50.0], "policy": ["proposed", "right-above"]}}
SPEC_TOML = ('trials = 64\nslots = 20\nseed = 3\n[grid]\naltitude_m = [30.0, 50.0]\n'
             'policy = ["proposed", "right-above"]\n')


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None, silence_logs=50) as c, Client(c) as cl:
        yield cl


@pytest.fixture(scope="module")
def store(client, tmp_path_factory):
    path = tmp_path_factory.mktemp("sw") / "s.zarr"
    run_sweep(parse_spec(SPEC), path, client=client)
    return path


def _arrays(path):
    import zarr

    g = zarr.open_group(str(path), mode="r")
    return {n: np.asarray(g[n][...]) for n in stat_names() + ["done", "checksum", "warnings"]}


def _chunk(path, var, ix=(0, 1)):
    return Path(path, var, "c", *map(str, ix), "0") if var in stat_names() else \
        Path(path, var, "c", *map(str, ix))


def _damage(path: Path, how: str) -> None:
    if how == "deleted-chunk":
        _chunk(path, "rmse_pos_m").unlink()
    elif how == "flipped-chunk":
        p = _chunk(path, "nees_mean")
        b = bytearray(p.read_bytes())
        b[len(b) // 2] ^= 0x08
        p.write_bytes(bytes(b))
    elif how == "deleted-checksum":
        _chunk(path, "checksum").unlink()
    elif how == "truncated-metadata":
        p = path / "rmse_vel_mps" / "zarr.json"
        p.write_bytes(p.read_bytes()[:30])
    elif how == "removed-variable":
        shutil.rmtree(path / "mean_elev_rad")
    elif how == "deleted-marker":
        _chunk(path, "done").unlink()


@pytest.mark.parametrize("how", ["deleted-chunk", "flipped-chunk", "deleted-checksum"])
def test_damaged_point_refused_by_plot_and_recomputed(client, store, tmp_path, how):
    s = tmp_path / "s.zarr"
    shutil.copytree(store, s)
    _damage(s, how)
    assert damaged_points(s) == [(0, 1)]
    with pytest.raises(SweepStoreError, match="altitude_m=30, policy=right-above"):
        open_sweep(s)
    r = run_cli(["plot", s, "--x", "altitude_m", "--y", "rmse_pos_m", "--hue", "policy",
                 "--out", tmp_path / "p.png"], env=ENV)
    assert_one_line(r, 2, ("altitude_m=30, policy=right-above", "damaged"))
    told = []
    report = run_sweep(parse_spec(SPEC), s, client=client, notify=told.append)
    assert report.computed == 1 and report.already_done == 3
    assert told == ["grid point altitude_m=30, policy=right-above: stored data damaged "
                    "(checksum mismatch); recomputing it"]
    a, b = _arrays(s), _arrays(store)
    assert all(a[n].tobytes() == b[n].tobytes() for n in a)


@pytest.mark.parametrize("how", ["truncated-metadata", "removed-variable"])
def test_damaged_layout_refused(store, tmp_path, how):
    s = tmp_path / "s.zarr"
    shutil.copytree(store, s)
    _damage(s, how)
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC_TOML)
    r = run_cli(["sweep", spec, "--out", s, "--quiet"], env=ENV)
    assert_one_line(r, 2, ("is damaged", "--overwrite"))
    r = run_cli(["plot", s, "--x", "altitude_m", "--y", "rmse_pos_m", "--hue", "policy",
                 "--out", tmp_path / "p.png"], env=ENV)
    assert_one_line(r, 2, "is damaged")


def test_lost_marker_point_is_recomputed(client, store, tmp_path):
    s = tmp_path / "s.zarr"
    shutil.copytree(store, s)
    _damage(s, "deleted-marker")
    assert not done_mask(s)[0, 1] and damaged_points(s) == []
    report = run_sweep(parse_spec(SPEC), s, client=client)
    assert report.computed == 1
    a, b = _arrays(s), _arrays(store)
    assert all(a[n].tobytes() == b[n].tobytes() for n in a)


def test_nonfinite_point_not_marked_done(client, tmp_path, monkeypatch):
    from uavisac.sweep import SweepRunError, worker

    real = worker.point_task

    def nan_point(point):
        res = real(point)
        if point["index"] == 2:
            res["data"] = res["data"].copy()
            res["data"][1, 5] = np.nan
        return res

    monkeypatch.setattr(worker, "point_task", nan_point)
    s = tmp_path / "s.zarr"
    with pytest.raises(SweepRunError, match="altitude_m=50, policy=proposed: the statistics "
                                            "are not finite"):
        run_sweep(parse_spec(SPEC), s, client=client)
    assert not done_mask(s)[1, 0]


def test_divergence_flags_stored_and_told(client, tmp_path):
    from uavisac.checks import FLAG_ERROR, FLAG_NEES

    spec = parse_spec({"trials": 64, "slots": 20, "seed": 3,
                       "grid": {"slot_s": [0.2, 10.0]}})
    told = []
    run_sweep(spec, tmp_path / "s.zarr", client=client, notify=told.append)
    ds = open_sweep(tmp_path / "s.zarr")
    flags = ds["warnings"].values.astype(int)
    assert flags[0] == 0 and flags[1] == FLAG_NEES | FLAG_ERROR
    assert told and all(t.startswith("warning: grid point slot_s=10: filter divergence")
                        for t in told)


def test_sigint_mid_sweep_exits_130_and_resumes(store, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC_TOML.replace("trials = 64", "trials = 3200"))
    s = tmp_path / "s.zarr"
    rc, err = _interrupt(["sweep", spec, "--out", s, "--workers", "1"], s, signal.SIGINT,
                         s / "done" / "zarr.json", timeout=90)
    assert rc == 130, err
    assert err.strip() == "uavisac: interrupted; run the same command again to resume"
    r = run_cli(["sweep", spec, "--out", s, "--workers", "1", "--quiet"], env=ENV)
    assert r.returncode == 0, r.stderr
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.params import SystemParams

    ds = open_sweep(s)
    ref = run_montecarlo(SystemParams(altitude_m=50.0), None, "right-above", None, trials=3200,
                         slots=20, seed=3)
    got = ds["rmse_pos_m"].sel(altitude_m=50.0, policy="right-above").values
    assert got.tobytes() == ref.stats["rmse_pos_m"].values.tobytes()
    assert os.path.isdir(s)
