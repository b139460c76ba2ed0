"""``mpisph run --ranks N``: one command starts MPICH's launcher with the right
thread count, says what it started, and the run is the same as the long form's."""
import json

import numpy as np
import pytest

from conftest import ROOT, cli, mpirun
from mpisph.launch import launch_command, without_ranks

SCENE = ROOT / "tests" / "channel_tiny.toml"


def test_launch_command_splits_the_cores_and_keeps_the_arguments():
    cmd, env = launch_command(2, ["run", "s.toml", "--out", "o"], cores=2)
    assert cmd[1:3] == ["-n", "2"] and cmd[-5:] == ["mpisph", "run", "s.toml", "--out", "o"]
    assert cmd[cmd.index("-m") + 1] == "mpi4py"
    assert launch_command(1, [], cores=4)[1]["NUMBA_NUM_THREADS"] in ("4", env.get("NUMBA_NUM_THREADS"))
    assert without_ranks(["run", "--ranks", "2", "s.toml", "--ranks=3", "--force"]) == ["run", "s.toml", "--force"]


def test_run_ranks_starts_two_ranks_and_equals_the_long_form(tmp_path):
    """The same 200 steps through ``--ranks 2`` and through ``mpiexec -n 2``:
    the launcher's line names what it started, the run says 2 ranks, and the
    final checkpoints are bitwise the same."""
    import h5py
    short = cli(["run", "--ranks", "2", SCENE, "--out", tmp_path / "a", "--stop-after-steps", 200], timeout=300)
    assert short.returncode == 0, short.stdout + short.stderr
    assert "[mpisph] starting: NUMBA_NUM_THREADS=" in short.stderr and " -n 2 " in short.stderr
    long = mpirun(2, ["-m", "mpisph", "run", SCENE, "--out", tmp_path / "b", "--stop-after-steps", 200])
    assert long.returncode == 0, long.stdout + long.stderr
    assert "2 rank(s) x 1 thread(s)" in short.stdout + short.stderr
    assert json.loads((tmp_path / "a" / "run.json").read_text())["status"] == "stopped"
    parts = []
    for run in ("a", "b"):
        with h5py.File(tmp_path / run / "checkpoint_000000200.h5", "r") as h:
            o = np.argsort(h["particles/id"][:])
            parts.append({k: h[f"particles/{k}"][:][o] for k in ("x", "y", "vx", "vy", "rho")})
    for k in parts[0]:
        assert np.array_equal(parts[0][k], parts[1][k]), k


@pytest.mark.parametrize("ranks,msg", [(0, "--ranks must be >= 1"),
                                       (2, "--ranks starts its own MPI job")])
def test_ranks_refused_where_it_cannot_work(tmp_path, ranks, msg):
    """--ranks 0, and --ranks under mpiexec: exit 2 with the reason, nothing written."""
    args = ["-m", "mpisph", "run", SCENE, "--out", tmp_path / "run", "--ranks", ranks]
    r = mpirun(1, args) if ranks else cli(args[2:])
    assert r.returncode == 2 and msg in r.stderr, r.stdout + r.stderr
    assert not (tmp_path / "run").exists()
