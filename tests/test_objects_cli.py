"""The objects geometry on the command line (issue 18): bad input is one line, exit 2, nothing
written; ``simulate --objects N`` writes the long trace; a scenario file's ``[[objects]]``
tables. In-process and small (simulate in Python, a few slots of a closed-form policy)."""

from __future__ import annotations

import csv
import json

import pytest

from uavisac.cli.main import main


def _run(capsys, args):
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.out, cap.err.splitlines()


OBJ = '[[objects]]\nx_m = 0.0\ny_m = 0.0\nvx_mps = 10.0\nvy_mps = 0.0\n'


@pytest.mark.parametrize("command", ["simulate", "montecarlo"])
@pytest.mark.parametrize("args, files, needle", [
    (["--objects", 17], None, "--objects 17"),
    (["--objects", 0], None, "--objects 0"),
    (["--objects", 2, "--geometry", "line"], None, "objects geometry only"),
    (["--objects", 2, "--geometry", "plane"], None, "objects geometry only"),
    ([], 'geometry = "objects"\nserved_object = 1\n' + OBJ, "served_object=1"),
    ([], 'geometry = "objects"\n' + OBJ + "weight = -2\n", "weight=-2.0"),
    ([], 'geometry = "objects"\n' + OBJ + "weight = 0\n", "all weights are 0"),
    ([], 'geometry = "objects"\n' + OBJ + "colour = 3\n", "key 'colour'"),
    ([], 'geometry = "line"\n' + OBJ, "objects geometry only"),
    ([], 'geometry = "objects"\nobjective = "min"\n', "objective='min'"),
])
def test_bad_objects_input(capsys, tmp_path, command, args, files, needle):
    argv = [command, "--out", tmp_path / "out", "--slots", 2, *args]
    if files is not None:
        (tmp_path / "s.toml").write_text(files)
        argv += ["--config", tmp_path / "s.toml"]
    code, _, err = _run(capsys, argv)
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("uavisac: error: ") and needle in err[0], err
    assert not (tmp_path / "out").exists()


def test_simulate_objects_long_trace(capsys, tmp_path):
    code, _, err = _run(capsys, ["simulate", "--out", tmp_path / "o", "--objects", 3,
                                 "--slots", 3, "--policy", "right-above", "--quiet"])
    assert code == 0, err
    with open(tmp_path / "o" / "trace.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 * 3
    assert [float(r["object"]) for r in rows[:3]] == [0, 1, 2]
    assert {"object", "power_share", "uav_x_m", "pcrb_weighted_actual"} <= set(rows[0])
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert [o["object"] for o in s["metrics"]["objects"]] == [0, 1, 2]
    assert s["geometry"] == "objects"


def test_scenario_file_objects(capsys, tmp_path):
    text = ('geometry = "objects"\nserved_object = 1\nobjective = "max"\n' + OBJ
            + '[[objects]]\nx_m = 30.0\ny_m = 10.0\nvx_mps = 0.0\nvy_mps = 5.0\n'
            'weight = 2.0\nprior_std_pos_m = 2.0\n')
    (tmp_path / "s.toml").write_text(text)
    code, _, err = _run(capsys, ["simulate", "--out", tmp_path / "o", "--config",
                                 tmp_path / "s.toml", "--slots", 2, "--policy", "fixed-angle",
                                 "--quiet"])
    assert code == 0, err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    objs = s["scenario"]["objects"]
    assert len(objs) == 2 and objs[1][7] == 2.0 and objs[1][5] == 2.0
    assert s["scenario"]["served_object"] == 1 and s["scenario"]["objective"] == "max"
