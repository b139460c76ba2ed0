"""Longitudinal profiles in HDF5: 1 rank = 2 ranks (mpio) = 2 ranks (gathered), and
a killed run keeps every record written so far; the wall impulses close the
momentum budget."""
import csv
import math
import os
import signal
import subprocess
import sys
import time
import warnings

import h5py
import numpy as np
import pytest

from conftest import ROOT, mpiexec, mpirun, record_margin

SCENE = ROOT / "tests" / "channel_tiny.toml"
NAMES = ("depth", "velocity", "discharge", "momentum", "density", "surface", "froude", "beta")
IMPULSES = ("impulse/friction_x", "impulse/lennard_jones_x")


def read(folder):
    with h5py.File(folder / "profiles.h5", "r") as h:
        n = int(h.attrs["records"])
        out = {k: h[k][:n] for k in NAMES + IMPULSES}
        out["time"] = h["time"][:n]
        out["x"] = h["x"][:]
        out["u_vertical"] = h["vertical/0/u"][:n]
        assert h["depth"].attrs["units"] == "m" and h.attrs["scene.name"] == "channel_tiny"
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("prof")
    res = {}
    for tag, n, env in (("one", 1, None), ("mpio", 2, None), ("gather", 2, {"MPISPH_PARALLEL_HDF5": "0"}),
                        ("mpio4", 4, None)):
        r = mpirun(n, ["-m", "mpisph", "run", SCENE, "--out", base / tag], env=env)
        assert r.returncode == 0, r.stdout + r.stderr
        res[tag] = read(base / tag)
    res["folder"] = base / "one"
    return res


def test_profiles_same_on_one_two_and_four_ranks(runs):
    one = runs["one"]
    assert len(one["time"]) == 13                    # t = 0, 0.25, ..., 3 s
    for tag in ("mpio", "gather", "mpio4"):
        other = runs[tag]
        assert np.array_equal(one["time"], other["time"])
        for k in NAMES + IMPULSES + ("u_vertical",):
            a, b = one[k], other[k]
            assert np.array_equal(np.isnan(a), np.isnan(b)), (tag, k)
            ok = ~np.isnan(a)
            assert np.allclose(a[ok], b[ok], rtol=1e-10, atol=1e-12), (tag, k)


def test_profiles_describe_the_flow(runs):
    p = runs["one"]
    assert np.all(np.isnan(p["depth"][0]))           # the channel starts empty
    last = p["depth"][-1]
    wet = ~np.isnan(last)
    assert wet.sum() > 10
    # near the inlet the depth is the injected 0.4 m and q is the target 1 m^2/s
    near = (p["x"] > 1.0) & (p["x"] < 3.0)
    assert np.nanmean(p["discharge"][-1][near]) == pytest.approx(1.0, rel=0.1)
    assert np.all(p["froude"][-1][near] > 1.0)       # supercritical, as the case says
    # beta >= 1 at every wet station (Cauchy-Schwarz); the injected plug is only starting to shear near the inlet
    assert np.all(p["beta"][-1][wet] >= 1.0 - 1e-12)
    assert np.all(p["beta"][-1][near] < 1.05)


def test_killed_run_keeps_its_records(tmp_path):
    env = dict(os.environ, NUMBA_NUM_THREADS="1", UCX_TLS="tcp,sm,self", HYDRA_LAUNCHER="fork")
    proc = subprocess.Popen([mpiexec(), "-n", "2", sys.executable, "-m", "mpi4py", "-m", "mpisph", "run", SCENE,
                             "--out", tmp_path / "k"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    path = tmp_path / "k" / "profiles.h5"
    t0 = time.time()
    deadline = t0 + 120
    n = 0
    while time.time() < deadline and n < 3:
        time.sleep(0.5)
        try:
            with h5py.File(path, "r") as h:
                n = int(h.attrs["records"])
        except (OSError, KeyError):
            pass
    record_margin("mpiexec -n 2 mpisph run, until 3 records", time.time() - t0, 120)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert n >= 3, "the run wrote fewer than 3 records in 120 s"
    with h5py.File(path, "r") as h:
        k = int(h.attrs["records"])
        assert k >= n
        assert np.all(np.isfinite(h["time"][:k]))
        last = h["depth"][k - 1]
        assert np.isfinite(last).any()                                          # the last counted row is there
        assert np.array_equal(np.isnan(h["discharge"][k - 1]), np.isnan(last))
        # the kill may land inside the write of row k (written, flushed, not yet counted); none after it
        assert np.all(np.isnan(h["time"][k + 1:]))
    assert '"status": "running"' in (tmp_path / "k" / "run.json").read_text()


def test_station_table_is_the_window_mean_of_the_records(runs, tmp_path):
    """scripts/profiles.py --window --csv: per wet station the time mean of
    profiles.h5 over the window, WSE - bed = h / cos(theta), EGL - WSE =
    V^2 / 2g, the injected q near the inlet; a window without records is
    refused (exit 2, no table written)."""
    p, path = runs["one"], runs["folder"] / "profiles.h5"
    out = tmp_path / "stations.csv"
    r = subprocess.run([sys.executable, ROOT / "scripts" / "profiles.py", path, "--window", "2", "3",
                        "--csv", out, "--png", tmp_path / "p.png"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    col = {k: np.array([float(row[k]) for row in rows]) for k in rows[0]}
    rec = (p["time"] >= 2) & (p["time"] <= 3)
    wet = np.isfinite(p["depth"][rec]).any(0)
    assert np.array_equal(col["x_m"], np.round(p["x"][wet], 6)) and rec.sum() == 5
    sd = {"depth_m": "depth_sd_m", "velocity_m_s": "velocity_sd_m_s", "q_m2_s": "q_sd_m2_s", "froude": "froude_sd"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)          # stations dry for part of the window
        for k, name in (("depth_m", "depth"), ("velocity_m_s", "velocity"), ("q_m2_s", "discharge"),
                        ("froude", "froude")):
            assert np.allclose(col[k], np.nanmean(p[name][rec], 0)[wet], rtol=1e-5, atol=1e-6), k
            assert np.allclose(col[sd[k]], np.nanstd(p[name][rec], 0)[wet], rtol=1e-5, atol=1e-6), k
        assert np.allclose(col["beta"], np.nanmean(p["beta"][rec], 0)[wet], rtol=1e-5, atol=1e-6)
    theta = math.atan(0.01)
    assert np.allclose(col["bed_m"], -col["x_m"] * math.sin(theta), rtol=1e-5, atol=1e-6)
    assert np.allclose(col["wse_m"] - col["bed_m"], col["depth_m"] / math.cos(theta), atol=2e-6)
    assert np.allclose(col["egl_m"] - col["wse_m"], col["velocity_m_s"] ** 2 / (2 * 9.81), atol=2e-6)
    near = (col["x_m"] > 1) & (col["x_m"] < 3)
    assert np.mean(col["q_m2_s"][near]) == pytest.approx(1.0, rel=0.1) and np.all(col["froude"][near] > 1)
    assert (tmp_path / "p.png").stat().st_size > 10_000
    bad = tmp_path / "bad.csv"
    r = subprocess.run([sys.executable, ROOT / "scripts" / "profiles.py", path, "--window", "5", "6", "--csv", bad],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--window 5 6" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not bad.exists()


def recorder_on(tmp_path, fluid_fields):
    """A ProfileRecorder of the tiny channel on this process, fed one record of the given particles."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.particles import Fluid
    from mpisph.profiles import ProfileRecorder
    from mpisph.scene import load
    sc = load(SCENE)
    decomp = SlabDecomposition.factory(world())(sc.domain.x_min_m, 0.5, 30, 0.5, False)
    rec = ProfileRecorder(tmp_path, sc, decomp, parallel=False)
    f = Fluid()
    n = len(fluid_fields["x"])
    f.set_owned(dict(fluid_fields, vy=np.zeros(n), id=np.arange(n)))
    rec.record(0.0, f, {})
    return sc


def test_beta_is_the_momentum_coefficient_of_the_particles(tmp_path):
    """Station 0 (0-0.5 m) holds equal masses at 1 and 3 m/s, station 1 a
    plug at 2 m/s: beta = mean(u^2) / mean(u)^2 = 5 / 4 and 1; the mass
    weights count (3 kg at 1 m/s and 1 kg at 3 m/s: beta = 12 / 9)."""
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.6, 0.7, 0.8, 1.1, 1.2])
    vx = np.array([1.0, 3.0, 1.0, 3.0, 2.0, 2.0, 2.0, 1.0, 3.0])
    mass = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 3.0, 1.0])
    recorder_on(tmp_path, dict(x=x, y=np.full(len(x), 0.05), vx=vx, rho=np.full(len(x), 1000.0), mass=mass))
    with h5py.File(tmp_path / "profiles.h5", "r") as h:
        beta, units = h["beta"][0], h["beta"].attrs["units"]
    assert units == "1"
    assert beta[0] == pytest.approx(1.25, rel=1e-12) and beta[1] == pytest.approx(1.0, rel=1e-12)
    assert beta[2] == pytest.approx(12 / 9, rel=1e-12) and np.all(np.isnan(beta[3:]))


def test_a_restart_adds_beta_to_a_file_written_without_it(tmp_path):
    """A profiles.h5 from before beta existed: the restart's recorder adds the
    dataset, NaN in the rows written before, and records it from then on."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.profiles import ProfileRecorder
    from mpisph.scene import load
    sc = recorder_on(tmp_path, dict(x=np.array([0.1, 0.2]), y=np.full(2, 0.05), vx=np.array([1.0, 3.0]),
                                    rho=np.full(2, 1000.0), mass=np.ones(2)))
    with h5py.File(tmp_path / "profiles.h5", "a") as h:
        del h["beta"]
    decomp = SlabDecomposition.factory(world())(sc.domain.x_min_m, 0.5, 30, 0.5, False)
    rec = ProfileRecorder(tmp_path, sc, decomp, parallel=False, resume=1)
    from mpisph.particles import Fluid
    f = Fluid()
    f.set_owned(dict(x=np.array([0.1, 0.2]), y=np.full(2, 0.05), vx=np.array([1.0, 3.0]), vy=np.zeros(2),
                     rho=np.full(2, 1000.0), mass=np.ones(2), id=np.arange(2)))
    rec.record(0.25, f, {})
    with h5py.File(tmp_path / "profiles.h5", "r") as h:
        assert int(h.attrs["records"]) == 2
        assert np.isnan(h["beta"][0, 0]) and h["beta"][1, 0] == pytest.approx(1.25, rel=1e-12)
        assert h["depth"][0, 0] == pytest.approx(h["depth"][1, 0], rel=1e-12)


def test_wall_impulses_close_the_momentum_budget(tmp_path):
    """The wall impulses in profiles.h5 are the momentum the walls took: on a
    periodic reach (no inflow, pair forces cancel), for every record
    P(t) - P(0) = M g_x t + I_friction(t) + I_lennard_jones(t), with P from the
    stations' momentum, to 1e-9 of the gravity impulse; bed_shear's tau_b
    is -dI/dt per metre of bed and e7 = tau_b / (rho g H S0) follows from it."""
    import tomllib

    from conftest import CASES, run_scene
    from mpisph import analysis
    from mpisph import scene as scn
    d = tomllib.loads((CASES / "uniform_reach_tiny.toml").read_text())
    d["domain"]["x_max_m"] = d["walls"]["segments"][0][2] = d["fluid"][0]["x_max_m"] = 2.0
    d["profiles"].update(x_end_m=2.0, vertical_x_m=[1.0], interval_s=0.1)
    run_scene(scn.from_dict(d), t_end=1.0, folder=tmp_path)
    r = analysis.read(tmp_path / "profiles.h5")
    with h5py.File(tmp_path / "profiles.h5", "r") as h:
        assert h["impulse/friction_x"].attrs["units"] == "N s/m"
    imp = r["impulse"]
    assert sorted(imp) == ["friction_x", "lennard_jones_x"] and r["n"] == 11
    with h5py.File(tmp_path / "profiles.h5", "r") as h:
        p = h["momentum"][:r["n"]].sum(1) * d["profiles"]["dx_m"]
    mass = (r["depth"][0] * r["density"][0]).sum() * d["profiles"]["dx_m"]
    gx, t = d["physics"]["gravity_m_s2"][0], r["time"] - r["time"][0]
    walls = imp["friction_x"] - imp["friction_x"][0] + imp["lennard_jones_x"] - imp["lennard_jones_x"][0]
    assert imp["friction_x"][0] == 0 and imp["friction_x"][-1] < 0      # zero at t = 0, then a drag
    np.testing.assert_allclose(p - p[0], mass * gx * t + walls, rtol=0, atol=1e-9 * mass * gx * t[-1])
    s0, g = analysis.slope_and_g(r["scene"])
    b = analysis.bed_shear(r, r["scene"], slice(0, r["n"]), s0, g)
    assert b["total"] == pytest.approx(-walls[-1] / (2.0 * t[-1]), rel=1e-12)
    assert b["e7"] == pytest.approx(1 - (p[-1] - p[0]) / (mass * gx * t[-1]), rel=1e-9)
    assert 0 < b["friction_share"] < 1
