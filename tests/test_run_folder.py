"""The paths that delete or keep a user's data: ``--force`` on a run folder,
the ``checkpoint.keep`` rotation, and each checkpoint trigger (simulated
time, steps, wall clock), checked by the exact files they leave."""
import json
from pathlib import Path

import h5py
import pytest

from conftest import ROOT
from mpisph import output
from mpisph.scene import load

SCENE = ROOT / "tests" / "mpi" / "one_particle.toml"


def listing(folder):
    return sorted(p.name for p in Path(folder).iterdir())


def test_force_clears_only_an_mpisph_run_folder(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("a user's file")
    with pytest.raises(output.OutputError, match="exists and is not empty; use --force"):
        output.prepare_folder(run, False)
    with pytest.raises(output.OutputError, match="refusing to --force .* no run.json"):
        output.prepare_folder(run, True)
    assert listing(run) == ["notes.txt"]                 # refused: nothing deleted
    output.write_marker(run, "complete")
    (run / "checkpoint_000000010.h5").write_text("x")
    output.prepare_folder(run, True)
    assert listing(run) == []                           # an mpisph run folder: emptied, kept
    output.prepare_folder(tmp_path / "new" / "deeper", False)
    assert (tmp_path / "new" / "deeper").is_dir()


def run_one_particle(folder, steps, **triggers):
    """The one-particle scene for ``steps`` steps with the given checkpoint
    triggers (Simulation attributes); returns the Simulation."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sc = load(SCENE)
    sc.checkpoint.keep = triggers.pop("keep", 2)
    sc.checkpoint.wall_interval_s = 0.0
    comm = world()
    output.prepare_folder(folder, False)
    sim = Simulation(sc, SlabDecomposition.factory(comm), folder, log=None)
    for k, v in triggers.items():
        setattr(sim, k, v)
    sim.run(t_end=10.0, max_steps=steps)
    return sim


def checkpoint_steps(folder):
    out = []
    for p in sorted(Path(folder).glob("checkpoint_*.h5")):
        with h5py.File(p, "r") as h:
            out.append(json.loads(h.attrs["meta_json"])["step"])
    return out


def test_checkpoints_every_n_steps_keep_the_newest(tmp_path):
    run_one_particle(tmp_path / "r", 95, checkpoint_every_steps=20, keep=2)
    assert checkpoint_steps(tmp_path / "r") == [60, 80]
    assert not [p for p in listing(tmp_path / "r") if p.startswith(".") or p.endswith(".tmp")]
    run_one_particle(tmp_path / "k3", 95, checkpoint_every_steps=20, keep=3)
    assert checkpoint_steps(tmp_path / "k3") == [40, 60, 80]


def test_checkpoints_by_simulated_time(tmp_path):
    sim = run_one_particle(tmp_path / "r", 400, checkpoint_every_s=0.05, keep=50)
    dt = sim.stepper.dt
    times = []
    for p in sorted((tmp_path / "r").glob("checkpoint_*.h5")):
        with h5py.File(p, "r") as h:
            times.append(json.loads(h.attrs["meta_json"])["t"])
    assert len(times) >= 3
    # each at the first step on or after a multiple of 0.05 s
    for k, t in enumerate(times, start=1):
        assert k * 0.05 * (1 - 1e-12) <= t < k * 0.05 + 2 * dt


def test_checkpoints_by_wall_clock(tmp_path):
    """A wall interval shorter than a step: a checkpoint at every tick (every
    10 steps, when rank 0's clock is read)."""
    run_one_particle(tmp_path / "r", 45, checkpoint_every_wall_s=1e-9, keep=10)
    assert checkpoint_steps(tmp_path / "r") == [10, 20, 30, 40]


def test_cli_checkpoint_options_reach_the_run(tmp_path):
    """--checkpoint-steps and --stop-after-steps through ``mpisph run``: the
    stopped run keeps the newest two, and its marker names the last."""
    from conftest import cli
    r = cli(["run", SCENE, "--out", tmp_path / "r", "--checkpoint-steps", "25", "--stop-after-steps", "110"])
    assert r.returncode == 0, r.stderr
    assert checkpoint_steps(tmp_path / "r") == [100, 110]
    marker = json.loads((tmp_path / "r" / "run.json").read_text())
    assert marker["status"] == "stopped" and marker["checkpoint"].endswith("checkpoint_000000110.h5")
    # the stopped segment's cost: its phases are inside its wall time
    assert marker["particle_steps_per_second"] > 0 and marker["timers"]
    assert 0 < sum(marker["timers"].values()) <= marker["wall_seconds"]
