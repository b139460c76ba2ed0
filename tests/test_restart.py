"""Checkpoint and restart (mpisph.checkpoint): a run stopped and restarted
equals the run that went through, with inflow, outflow, the density filter
and the re-initialisation active, on 2 ranks and restarted on 1; a signal
leaves a valid checkpoint; a crash while writing one leaves the previous one
usable; a finished run goes on from its end when end_s is raised; a restart
from another scene is refused."""
import json
import random
import shutil
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

from mpisph import checkpoint
from conftest import PY, ROOT, cli, mpiexec, mpirun, record_margin, script

SCENE = ROOT / "tests" / "restart" / "channel_restart.toml"
STOP = 300          # of 1082 steps


def last_snapshot(folder):
    with h5py.File(folder / "snapshots.h5", "r") as h:
        names = sorted(k for k in h if k.startswith("snap_"))
        g = h[names[-1]]
        o = np.argsort(g["id"][:])
        return names, float(g.attrs["time_s"]), {k: g[k][:][o] for k in ("x", "y", "vx", "vy", "rho", "id")}


def assert_same_run(a, b):
    """Same snapshots (particles by id) and profiles to a relative 1e-10."""
    na, ta, pa = last_snapshot(a)
    nb, tb, pb = last_snapshot(b)
    assert na == nb and ta == tb
    assert np.array_equal(pa["id"], pb["id"])
    for k in ("x", "y", "vx", "vy", "rho"):
        assert np.allclose(pa[k], pb[k], rtol=1e-10, atol=1e-10 * np.abs(pa[k]).max()), k
    with h5py.File(a / "profiles.h5", "r") as ha, h5py.File(b / "profiles.h5", "r") as hb:
        assert ha.attrs["records"] == hb.attrs["records"] > 10
        for k in ("time", "depth", "velocity", "discharge", "vertical/0/u", "impulse/friction_x",
                  "impulse/lennard_jones_x"):
            x, y = ha[k][:], hb[k][:]
            assert x.shape == y.shape
            assert np.allclose(x, y, rtol=1e-10, atol=1e-12, equal_nan=True), k
    fa = json.loads((a / "run.json").read_text())["final"]
    fb = json.loads((b / "run.json").read_text())["final"]
    for k in ("injected", "left", "n", "mass"):
        assert fa[k] == pytest.approx(fb[k], rel=1e-12), k
    assert fa["left"] > 0 and fa["injected"] > 0          # both ends were active


def run2(*args, env=None):
    r = mpirun(2, ["-m", "mpisph", "run", SCENE, *args], env=env)
    return r


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("restart")
    whole = base / "whole"
    r = run2("--out", whole)
    assert r.returncode == 0, r.stderr
    part = base / "part"
    r = run2("--out", part, "--stop-after-steps", STOP)
    assert r.returncode == 0, r.stderr
    assert json.loads((part / "run.json").read_text())["status"] == "stopped"
    one = base / "one"
    shutil.copytree(part, one)
    return base, whole, part, one


def test_restart_on_two_ranks_equals_the_run_that_went_through(runs):
    _, whole, part, _ = runs
    assert checkpoint.latest(part).name == f"checkpoint_{STOP:09d}.h5"
    n_at_stop = checkpoint.read(checkpoint.latest(part))[2]["x"].size
    r = run2("--restart", part)
    assert r.returncode == 0, r.stderr
    assert "restarted from" in r.stdout
    assert f": {n_at_stop} fluid + " in r.stdout          # the particles restored, not the scene's start
    assert json.loads((part / "run.json").read_text())["status"] == "complete"
    assert_same_run(whole, part)


def test_two_rank_checkpoint_restarted_on_one_rank(runs):
    _, whole, _, one = runs
    r = cli(["run", SCENE, "--restart", one])
    assert r.returncode == 0, r.stderr
    assert_same_run(whole, one)


def test_four_rank_checkpoint_restarted_on_three_ranks(runs):
    """Interior slabs on both sides: a 4-rank run stopped at the same step and
    continued on 3 ranks equals the (2-rank) run that went through."""
    base, whole, _, _ = runs
    folder = base / "four"
    r = mpirun(4, ["-m", "mpisph", "run", SCENE, "--out", folder, "--stop-after-steps", STOP])
    assert r.returncode == 0, r.stderr
    assert (folder / f"checkpoint_{STOP:09d}.h5").exists()
    with h5py.File(checkpoint.latest(folder), "r") as h:
        assert json.loads(h.attrs["meta_json"])["ranks"] == 4
    r = mpirun(3, ["-m", "mpisph", "run", SCENE, "--restart", folder])
    assert r.returncode == 0, r.stderr
    assert_same_run(whole, folder)


def test_a_finished_run_goes_on_from_its_end_with_a_larger_end_time(runs, tmp_path):
    """A run that reaches time.end_s writes a checkpoint of its end state, so
    raising end_s and restarting continues from there, recomputing nothing."""
    base, whole, _, _ = runs
    info = json.loads((whole / "run.json").read_text())
    assert info["status"] == "complete"
    meta, _, data = checkpoint.read(checkpoint.latest(whole))
    assert meta["step"] == info["steps"] and meta["t"] == pytest.approx(0.6, abs=1e-12)
    assert len(data["id"]) == info["final"]["n"]
    folder = base / "extended"
    shutil.copytree(whole, folder)
    longer = tmp_path / "longer.toml"
    longer.write_text(SCENE.read_text().replace("end_s = 0.6", "end_s = 0.7"))
    r = cli(["run", longer, "--restart", folder])
    assert r.returncode == 0, r.stderr
    done = json.loads((folder / "run.json").read_text())
    assert done["status"] == "complete" and done["t_end"] == pytest.approx(0.7, abs=1e-12)
    assert done["steps"] > info["steps"]
    with h5py.File(folder / "snapshots.h5", "r") as h:
        times = sorted(float(h[k].attrs["time_s"]) for k in h if k.startswith("snap_"))
    assert times[-1] == pytest.approx(0.7, abs=1e-12) and len(set(times)) == len(times)
    with h5py.File(folder / "profiles.h5", "r") as h:
        n = int(h.attrs["records"])
        t = h["time"][:n]
    assert n == 15 and np.allclose(np.diff(t), 0.05, atol=1e-3)          # 0, 0.05, ..., 0.7
    assert t[-1] == pytest.approx(0.7, abs=1e-3)
    f, f0 = done["final"], info["final"]
    assert f["injected"] > f0["injected"] and f["left"] > f0["left"]
    assert f["n"] - f0["n"] == (f["injected"] - f0["injected"]) - (f["left"] - f0["left"])
    # restarting it again with the same end time has nothing to do
    r = cli(["run", longer, "--restart", folder])
    assert r.returncode == 0, r.stderr
    assert json.loads((folder / "run.json").read_text())["steps"] == done["steps"]


def test_crash_during_a_checkpoint_write_leaves_the_previous_one(runs):
    base, whole, _, _ = runs
    folder = base / "crash"
    r = run2("--out", folder, "--checkpoint-steps", 100, env={"MPISPH_TEST_CRASH_IN_CHECKPOINT": "2"})
    assert r.returncode != 0
    assert "simulated crash" in r.stderr
    assert json.loads((folder / "run.json").read_text())["status"] == "failed"
    assert list(folder.glob(".checkpoint_*.tmp"))             # the broken one is there, unused
    assert checkpoint.latest(folder).name == "checkpoint_000000100.h5"
    r = run2("--restart", folder)
    assert r.returncode == 0, r.stderr
    assert_same_run(whole, folder)


def signal_after_first_record(p, out, sig, what, limit):
    """Send ``sig`` to the process ``p`` 2 s after its run folder ``out`` has
    its first profile record (waiting at most ``limit`` s); its (stdout, stderr)."""
    t0 = time.time()
    while not (out / "profiles.h5").exists() and time.time() - t0 < limit:
        time.sleep(0.2)
    record_margin(f"{what}, until its first profile record", time.time() - t0, limit)
    time.sleep(2.0)
    p.send_signal(sig)
    t1 = time.time()
    stdout, stderr = p.communicate(timeout=120)
    record_margin(f"{what}, from {sig.name} to its exit", time.time() - t1, 120)
    return stdout, stderr


def test_sigterm_leaves_a_valid_checkpoint(tmp_path):
    scene = tmp_path / "long.toml"
    scene.write_text(SCENE.read_text().replace("end_s = 0.6", "end_s = 60.0"))
    out = tmp_path / "run"
    p = subprocess.Popen([PY, "-m", "mpisph", "run", scene, "--out", out], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=ROOT, env={**__import__("os").environ,
                                                                          "NUMBA_NUM_THREADS": "1"})
    stdout, stderr = signal_after_first_record(p, out, signal.SIGTERM, "mpisph run", 60)
    assert p.returncode == 143, stderr
    marker = json.loads((out / "run.json").read_text())
    assert marker["status"] == "interrupted"
    ck = checkpoint.latest(out)
    assert ck is not None and checkpoint.valid(ck)
    meta, _, data = checkpoint.read(ck)
    assert 0 < meta["t"] < 60 and meta["step"] > 0 and len(data["id"]) == len(np.unique(data["id"]))
    assert f"--restart {out}" in stdout


def test_restart_from_an_incompatible_scene_is_refused(runs, tmp_path):
    _, whole, _, _ = runs
    other = tmp_path / "other.toml"
    other.write_text(SCENE.read_text().replace("c_rough = 0.004", "c_rough = 0.005"))
    folder = tmp_path / "copy"
    shutil.copytree(runs[2], folder)
    before = {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}
    r = cli(["run", other, "--restart", folder])
    assert r.returncode == 2
    assert "incompatible scene" in r.stderr and "walls.c_rough" in r.stderr
    assert {p.name: p.stat().st_mtime_ns for p in folder.iterdir()} == before      # nothing touched
    # the end time may change: a longer run is a restart, not a new scene
    longer = tmp_path / "longer.toml"
    longer.write_text(SCENE.read_text().replace("end_s = 0.6", "end_s = 0.7"))
    assert checkpoint.find(folder, __import__("mpisph.scene", fromlist=["load"]).load(longer))


def test_restart_folder_without_checkpoint(tmp_path):
    r = cli(["run", SCENE, "--restart", tmp_path])
    assert r.returncode == 2 and "has no valid checkpoint" in r.stderr
    r = cli(["run", SCENE, "--restart", tmp_path / "missing"])
    assert r.returncode == 2 and "does not exist" in r.stderr


def test_restart_may_run_longer_and_the_profiles_grow(runs, tmp_path):
    """A restart with a later time.end_s continues the same files past the
    planned number of profile records."""
    folder = tmp_path / "longer"
    shutil.copytree(runs[2], folder)
    longer = tmp_path / "longer.toml"
    longer.write_text(SCENE.read_text().replace("end_s = 0.6", "end_s = 1.2"))
    r = cli(["run", longer, "--restart", folder])
    assert r.returncode == 0, r.stderr
    with h5py.File(folder / "profiles.h5", "r") as h:
        n = int(h.attrs["records"])
        assert n == 25                                   # 0, 0.05, ..., 1.2
        t = h["time"][:n]
        assert np.allclose(np.diff(t), 0.05, atol=1e-3) and t[-1] == pytest.approx(1.2, abs=1e-3)
        assert np.all(np.isfinite(h["depth"][:n, 2]))
    names, t_last, _ = last_snapshot(folder)
    assert t_last == pytest.approx(1.2) and len(names) == 13


def test_each_rank_reads_only_its_slab_of_a_checkpoint(runs):
    """checkpoint.read_slab on 3 ranks of a 2-rank checkpoint: the slabs'
    rows are disjoint, together every particle, each in its own columns;
    rows are sorted by column within each writer's block."""
    from decomposition import slabs
    _, _, part, _ = runs
    path = checkpoint.latest(part)
    _, _, every = checkpoint.read(path)
    with h5py.File(path, "r") as h:
        col = h["particles"]["column"][:]
        meta = json.loads(h.attrs["meta_json"])
    assert np.sum(np.diff(col) < 0) <= meta["ranks"] - 1              # sorted but at block joins

    class Slabs:                                # what read_slab needs of a decomposition
        def __init__(self, rank, size):
            self.rank, self.size, self.x0, self.cell_size, self.ncols = rank, size, 0.0, 0.0, 0
            self.edges = None

        def balance(self, weights):
            self.edges = slabs.balanced_edges(weights, self.size, 1)
    ids = []
    for rank in range(3):
        d = Slabs(rank, 3)
        d.x0, d.cell_size, d.ncols = float(meta["x0"]), float(meta["cell_m"]), int(meta["ncols"])
        _, mine = checkpoint.read_slab(path, d)
        cols = np.clip(np.floor((mine["x"] - d.x0) / d.cell_size).astype(int), 0, d.ncols - 1)
        assert np.all(slabs.owner_of_columns(cols, d.edges) == rank)
        ids.append(mine["id"])
    ids = np.concatenate(ids)
    assert len(ids) == len(np.unique(ids)) == len(every["id"])


def test_a_key_newer_than_the_checkpoint_stands_for_its_default():
    """A checkpoint written before a scene key existed ([[probes]] here) is
    compatible with a scene that leaves the key at its default, and not with
    one that sets it."""
    import tomllib
    from mpisph.scene import from_dict, load
    sc = load(SCENE)
    old = json.loads(json.dumps(sc.resolved(), default=str))
    del old["probes"], old["gauges"]
    assert checkpoint.incompatible(old, sc) == []
    d = tomllib.loads(SCENE.read_text())
    d["probes"] = [{"name": "p", "x_m": 1.0, "y_m": 0.2}]
    assert [k for k, *_ in checkpoint.incompatible(old, from_dict(d, SCENE))] == ["probes"]


def test_sigkill_at_a_random_moment_loses_nothing(tmp_path):
    """The short CI form of scripts/bench/kill_trials.py (docs/log/testing.md has the
    long one): a 2-rank job SIGKILLed (launcher and ranks) at a random moment
    keeps readable profiles, every record up to its last checkpoint, and a
    restart that completes with the uninterrupted run's records and last
    snapshot (relative 1e-10).  The moment's seed is in the failure message."""
    kt = script("kill_trials")
    seed = time.time_ns() % 100_000
    scene = kt.write_scene(tmp_path, 0.6)
    wall = kt.run(2, scene, "--out", tmp_path / "through", "--force", "--checkpoint-steps", 100, timeout=240)
    record_margin("mpiexec -n 2 mpisph run, uninterrupted", wall, 240)
    through = kt.records(tmp_path / "through")
    kill = random.Random(seed).uniform(0.2, 0.9) * wall
    r = kt.trial(2, scene, tmp_path / "killed", kill, tmp_path / "through", through)
    assert not r["problems"], f"seed {seed}: {r}"


def test_sigint_to_mpiexec_stops_every_rank_with_a_checkpoint(tmp_path):
    """Ctrl-C at the launcher: mpiexec passes SIGINT to the ranks, which stop at
    the same step, write a valid checkpoint and exit; the job exits non-zero
    and says how to go on."""
    scene = tmp_path / "long.toml"
    scene.write_text(SCENE.read_text().replace("end_s = 0.6", "end_s = 60.0"))
    out = tmp_path / "run"
    e = dict(__import__("os").environ, NUMBA_NUM_THREADS="1", UCX_TLS="tcp,sm,self", HYDRA_LAUNCHER="fork")
    p = subprocess.Popen([mpiexec(), "-n", "2", PY, "-m", "mpi4py", "-m", "mpisph", "run", scene, "--out", out],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=e)
    stdout, stderr = signal_after_first_record(p, out, signal.SIGINT, "mpiexec -n 2 mpisph run", 90)
    assert p.returncode != 0, stdout + stderr
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"
    ck = checkpoint.latest(out)
    assert ck is not None and checkpoint.valid(ck)
    meta, _, data = checkpoint.read(ck)
    assert meta["ranks"] == 2 and 0 < meta["t"] < 60 and len(data["id"]) == len(np.unique(data["id"]))
    assert f"--restart {out}" in stdout


def test_a_one_rank_run_goes_on_longer_on_two_ranks(tmp_path):
    """A run written on one rank (its profiles.h5 without mpio), restarted on
    two ranks (mpio) with a later time.end_s: the records go on past the
    planned ones (this failed on close with MPI_File_set_size, 2026-12-19)."""
    folder = tmp_path / "one_then_two"
    r = cli(["run", SCENE, "--out", folder])
    assert r.returncode == 0, r.stderr
    longer = tmp_path / "longer.toml"
    longer.write_text(SCENE.read_text().replace("end_s = 0.6", "end_s = 1.2"))
    r = mpirun(2, ["-m", "mpisph", "run", longer, "--restart", folder])
    assert r.returncode == 0, r.stdout + r.stderr
    with h5py.File(folder / "profiles.h5", "r") as h:
        n = int(h.attrs["records"])
        assert n == 25                                   # 0, 0.05, ..., 1.2
        assert np.all(np.isfinite(h["depth"][:n, 2])) and h["time"][n - 1] == pytest.approx(1.2, abs=1e-3)


@pytest.mark.parametrize("settings", [("time.integrator=\"symplectic\"",),
                                      ("particles.pair_float=\"float32\"", "time.defer_edits=true", "time.cfl=0.3")],
                         ids=["symplectic", "design-settings"])
def test_restart_equals_the_run_that_went_through_for_every_integrator_and_precision(tmp_path, settings):
    """The options beyond the paper keep restart exact: the symplectic
    integrator (its half-step state is not carried between steps), and
    the settings `mpisph design` writes (the float32 pair loop, whose packed
    rows are rebuilt from the float64 state, with the inflow's and outflow's
    edits deferred to the steps that rebuild the lists, at Courant 0.3). A
    run stopped at step 300 and restarted on 2 ranks equals the run that went
    through (to the relative 1e-10 of assert_same_run)."""
    from mpisph.scene import with_settings
    scene = tmp_path / "variant.toml"
    scene.write_text(with_settings(SCENE.read_text(), list(settings)))
    whole, part = tmp_path / "whole", tmp_path / "part"
    r = mpirun(2, ["-m", "mpisph", "run", scene, "--out", whole])
    assert r.returncode == 0, r.stderr
    r = mpirun(2, ["-m", "mpisph", "run", scene, "--out", part, "--stop-after-steps", STOP])
    assert r.returncode == 0, r.stderr
    assert checkpoint.latest(part).name == f"checkpoint_{STOP:09d}.h5"
    r = mpirun(2, ["-m", "mpisph", "run", scene, "--restart", part])
    assert r.returncode == 0, r.stderr
    assert_same_run(whole, part)


def test_a_river_restart_across_the_stage_and_a_hydrograph_is_bitwise(tmp_path):
    """The subcritical reach (tests/rivers/reach_stage.toml: the subcritical
    inlet, the outlet holding a level) fed by a rising hydrograph, on 2 ranks
    with checkpoints every 0.5 s: stopped at step 400 and restarted, it ends
    with the particles of the run that went through, bitwise (array_equal),
    and the same counters.  The restart's checkpoints fall at the same times
    as the through run's (multiples of checkpoint.interval_s), so the lists
    are rebuilt at the same steps; before, they fell at the restart's time
    plus the interval, and the runs parted by 1.3 mm at the inlet."""
    import tomli_w
    import tomllib
    d = tomllib.loads((ROOT / "tests" / "rivers" / "reach_stage.toml").read_text())
    del d["inflow"]["discharge_m2s"]
    d["inflow"]["discharge_series"] = [[0.0, 0.5], [1.5, 0.7]]
    d["time"]["end_s"] = 1.5
    d["checkpoint"]["interval_s"] = 0.5
    d["output"]["snapshot_interval_s"] = 0.5
    d["profiles"]["interval_s"] = 0.1
    scene = tmp_path / "river.toml"
    scene.write_text(tomli_w.dumps(d))
    whole, part = tmp_path / "whole", tmp_path / "part"
    for args in (("--out", whole), ("--out", part, "--stop-after-steps", 400), ("--restart", part)):
        r = mpirun(2, ["-m", "mpisph", "run", scene, *args])
        assert r.returncode == 0, r.stdout + r.stderr
    _, _, a = last_snapshot(whole)
    _, _, b = last_snapshot(part)
    for k in ("id", "x", "y", "vx", "vy", "rho"):
        assert np.array_equal(a[k], b[k]), (k, np.abs(a[k] - b[k]).max())
    fa = json.loads((whole / "run.json").read_text())["final"]
    fb = json.loads((part / "run.json").read_text())["final"]
    for k in ("injected", "left", "n", "inlet_rows", "inlet_q_m2s"):
        assert fa[k] == fb[k], k
    assert fa["left"] > 0 and fa["injected"] > 0
