"""HDF5 snapshots: the same file from 1 rank, 2 ranks with mpio and 2 ranks gathered; XDMF; markers."""
import json
import tomllib
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
import tomli_w

from conftest import CASES, cli, mpirun


@pytest.fixture(scope="module")
def short_scene(tmp_path_factory):
    d = tomllib.loads((CASES / "dam_break.toml").read_text())
    d["time"]["end_s"] = 0.02
    d["output"]["snapshot_interval_s"] = 0.01
    d["output"]["fields"] = ["x", "y", "vx", "vy", "rho", "p", "mass", "id"]
    p = tmp_path_factory.mktemp("scene") / "short.toml"
    p.write_text(tomli_w.dumps(d))
    return p


def snapshots(folder):
    out = []
    with h5py.File(folder / "snapshots.h5", "r") as h:
        assert json.loads(h.attrs["scene_json"])["name"] == "dam_break"
        assert h.attrs["scene.particles.dx_m"] == 0.01
        for name in sorted(k for k in h if k.startswith("snap_")):
            g = h[name]
            order = np.argsort(g["id"][:])
            out.append((g.attrs["time_s"], {k: g[k][:][order] for k in g}))
            assert g["x"].attrs["units"] == "m" and g["p"].attrs["units"] == "Pa"
    return out


@pytest.fixture(scope="module")
def runs(short_scene, tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    res = {}
    for tag, n, env in (("one", 1, None), ("mpio", 2, None), ("gather", 2, {"MPISPH_PARALLEL_HDF5": "0"}),
                        ("mpio4", 4, None)):
        r = mpirun(n, ["-m", "mpisph", "run", short_scene, "--out", base / tag], env=env)
        assert r.returncode == 0, r.stdout + r.stderr
        res[tag] = base / tag
    return res


def test_snapshot_files_agree(runs):
    """The same snapshots (by id, bitwise) from 1 rank, 2 ranks through mpio
    and gathered, and 4 ranks through mpio."""
    one, mpio, gather, four = (snapshots(runs[k]) for k in ("one", "mpio", "gather", "mpio4"))
    assert len(one) == len(mpio) == len(gather) == len(four) >= 3
    for (t1, a), (t2, b), (t3, c), (t4, d) in zip(one, mpio, gather, four):
        assert t1 == t2 == t3 == t4
        for k in a:
            assert np.array_equal(a[k], b[k]) and np.array_equal(a[k], c[k]) and np.array_equal(a[k], d[k]), k


def test_xdmf_points_at_datasets(runs):
    folder = runs["mpio"]
    root = ET.parse(folder / "snapshots.xdmf").getroot()
    items = [d.text for d in root.iter("DataItem")]
    with h5py.File(folder / "snapshots.h5", "r") as h:
        for text in items:
            fname, path = text.split(":")
            assert fname == "snapshots.h5" and path in h
    assert len(list(root.iter("Time"))) == len(snapshots(folder))


def test_marker_says_complete_and_progress_is_printed(runs, short_scene, tmp_path):
    info = json.loads((runs["mpio"] / "run.json").read_text())
    assert info["status"] == "complete" and info["ranks"] == 2 and info["particles"] == 1250
    r = cli(["run", short_scene, "--out", tmp_path / "p"])
    assert r.returncode == 0
    assert "[mpisph] done 0.02/0.02 s" in r.stdout and "M particle-steps/s" in r.stdout
