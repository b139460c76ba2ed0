"""HDF5 snapshots: the same file from 1 rank, 2 ranks with mpio and 2 ranks gathered; XDMF; markers."""
import json
import tomllib
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
import tomli_w

from conftest import CASES, ROOT, cli, mpirun, mpirun_scene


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
    items = [d.text for d in root.iter("DataItem") if d.get("Format") == "HDF"]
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


@pytest.fixture(scope="module")
def filling_run(tmp_path_factory):
    """tests/channel_tiny.toml for 0.5 s on 2 ranks: empty at t = 0, filling from its inlet."""
    d = tomllib.loads((ROOT / "tests" / "channel_tiny.toml").read_text())
    d["time"]["end_s"] = 0.5
    d["output"]["snapshot_interval_s"] = 0.25
    return mpirun_scene(d, tmp_path_factory.mktemp("filling"), 2, timeout=120)


def read_xdmf(path, t):
    """The blocks {name: (points, {array: values})} of the XDMF at time t, read by
    vtkXdmfReader (ParaView's XDMF reader), with its error output captured."""
    import vtk                                          # installed by .ci/setup test
    from vtk.util.numpy_support import vtk_to_numpy
    errors = vtk.vtkStringOutputWindow()
    vtk.vtkOutputWindow.SetInstance(errors)
    r = vtk.vtkXdmfReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    info = r.GetOutputInformation(0)
    key = vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    times = [info.Get(key, i) for i in range(info.Length(key))]
    ok = r.UpdateTimeStep(times[t])
    out, blocks = {}, r.GetOutputDataObject(0)
    assert ok == 1 and blocks.IsA("vtkMultiBlockDataSet"), f"{path} at t = {times[t]}: {errors.GetOutput()}"
    for b in range(blocks.GetNumberOfBlocks()):
        g = blocks.GetBlock(b)
        name = blocks.GetMetaData(b).Get(vtk.vtkCompositeDataSet.NAME()).split("[")[0]
        pd = g.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
        out[name] = (vtk_to_numpy(g.GetPoints().GetData()) if g.GetNumberOfPoints() else np.zeros((0, 3)), arrays)
    return ok, times, out, errors.GetOutput()


def test_paraview_reader_opens_the_first_and_last_snapshot(filling_run):
    """vtkXdmfReader loads t = 0 of a channel that starts empty (the walls
    alone: no zero-size grid) and the last time (walls and fluid), with the
    velocity as a vector (vx, vy, 0) and the wall normals, equal to the HDF5
    datasets."""
    path = filling_run / "snapshots.xdmf"
    with h5py.File(filling_run / "snapshots.h5", "r") as h:
        walls = {k: h["walls"][k][:] for k in ("x", "y", "nx", "ny")}
        names = sorted(k for k in h if k.startswith("snap_"))
        first, last = ({k: h[n][k][:] for k in h[n]} for n in (names[0], names[-1]))
    assert len(first["x"]) == 0 < len(last["x"]) and len(walls["x"]) > 0
    for t, snap, blocks in ((0, first, {"walls"}), (-1, last, {"walls", "fluid"})):
        ok, times, out, errors = read_xdmf(path, t)
        assert "Failed" not in errors and "ERR" not in errors, errors
        assert len(times) == len(names) and set(out) == blocks
        pts, arr = out["walls"]
        assert np.array_equal(pts[:, 0], walls["x"]) and np.array_equal(pts[:, 1], walls["y"])
        assert np.array_equal(arr["normal"], np.stack([walls["nx"], walls["ny"], 0 * walls["nx"]], 1))
        if "fluid" in blocks:
            pts, arr = out["fluid"]
            assert np.array_equal(pts[:, :2], np.stack([snap["x"], snap["y"]], 1))
            assert np.array_equal(arr["velocity"], np.stack([snap["vx"], snap["vy"], np.zeros_like(snap["vx"])], 1))
            for k in ("vx", "vy", "rho", "p", "id"):
                assert np.array_equal(arr[k], snap[k]), k
