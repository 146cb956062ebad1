"""Issue 17, defect 2: a sweep store's grid coordinates and spec are checked on every open.

The stores are made by the writer with made-up point data (no engine, no cluster), then
altered with zarr as a user or a tool might: a coordinate removed or edited, the spec
attribute edited. ``plot`` (``open_sweep``) and a resumed ``sweep`` must refuse them with
one line naming what differs.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr

from uavisac.cli.main import main
from uavisac.sweep import SweepStoreError, load_spec, open_sweep
from uavisac.sweep.store import ATTR_SPEC, check_store, open_writer, stat_names

SPEC = ('trials = 1\nslots = 3\nseed = 2\n[grid]\naltitude_m = [30, 50]\n'
        'policy = ["proposed", "right-above"]\nn_tx = [32, 64]\n')


@pytest.fixture
def made(tmp_path):
    """(spec file, store) with every point done (data: the point's flat index)."""
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC)
    spec = load_spec(spec_file)
    store = tmp_path / "s.zarr"
    with open_writer(store, spec) as w:
        for p in spec.points():
            w.write_point(p.indices, stat_names(), np.full((len(stat_names()), 4),
                                                           float(p.index)), 0)
    return spec_file, store


def _cli(capsys, args):
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err.splitlines()


def _refused_by_plot_and_sweep(capsys, spec_file, store, *needles):
    for args in (["plot", store, "--x", "altitude_m", "--y", "rmse_pos_m", "--sel",
                  "policy=proposed", "--sel", "n_tx=32", "--out", store.parent / "p.png"],
                 ["sweep", spec_file, "--out", store, "--quiet"]):
        code, err = _cli(capsys, args)
        assert code == 2, (args[0], err)
        assert len(err) == 1 and err[0].startswith("uavisac: error: "), err
        for n in needles:
            assert n in err[0], (args[0], n, err[0])
    assert not (store.parent / "p.png").exists()


def test_intact_store_opens_with_the_spec_values(made):
    spec_file, store = made
    ds = open_sweep(store)
    assert ds["altitude_m"].values.tolist() == [30.0, 50.0]
    assert ds["policy"].values.tolist() == ["proposed", "right-above"]
    # point (1, 0, 1) = flat index 1*4 + 0*2 + 1 = 5
    assert float(ds["rmse_pos_m"].sel(altitude_m=50.0, policy="proposed", n_tx=64,
                                      slot=1)) == 5.0
    assert check_store(store, load_spec(spec_file)) == "resume"


@pytest.mark.parametrize("name", ["altitude_m", "policy", "n_tx", "slot"])
def test_removed_coordinate_refused(capsys, made, name):
    spec_file, store = made
    shutil.rmtree(store / name)
    _refused_by_plot_and_sweep(capsys, spec_file, store, f"coordinate {name!r}", "missing")


@pytest.mark.parametrize("name,index,value", [("altitude_m", 1, 60.0), ("n_tx", 0, 16),
                                              ("policy", 0, "right-above"),
                                              ("slot", 3, 7)])
def test_edited_coordinate_refused(capsys, made, name, index, value):
    spec_file, store = made
    arr = zarr.open_array(str(store / name), mode="r+")
    arr[index] = value
    _refused_by_plot_and_sweep(capsys, spec_file, store, f"coordinate {name!r}", "differs",
                               repr(value))
    with pytest.raises(SweepStoreError, match="differs from the spec"):
        open_sweep(store, verify=False)


def test_coordinate_rewritten_by_xarray_refused(made):
    """A coordinate replaced through xarray (as ``assign_coords(...).to_zarr`` does)."""
    import xarray as xr

    _, store = made
    ds = xr.open_zarr(str(store), consolidated=False)
    xr.Dataset(coords={"altitude_m": ds["altitude_m"].values + 5.0},
               attrs=ds.attrs).to_zarr(str(store), mode="a", consolidated=False)
    with pytest.raises(SweepStoreError, match="'altitude_m' differs"):
        open_sweep(store)


def test_edited_spec_attribute_refused(capsys, made):
    spec_file, store = made
    group = zarr.open_group(str(store), mode="r+")
    spec = json.loads(group.attrs[ATTR_SPEC])
    spec["grid"][0][1] = [30.0, 60.0]  # the attribute no longer matches its checksum
    group.attrs[ATTR_SPEC] = json.dumps(spec, sort_keys=True, separators=(",", ":"))
    code, err = _cli(capsys, ["plot", store, "--x", "altitude_m", "--y", "rmse_pos_m",
                              "--sel", "policy=proposed", "--sel", "n_tx=32", "--out",
                              Path(store).parent / "p.png"])
    assert code == 2 and len(err) == 1 and "grid checksum" in err[0], err
