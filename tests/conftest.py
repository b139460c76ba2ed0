"""Shared helpers: run scenes in-process (one rank) or under mpiexec."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
REFERENCE = CASES / "reference"
PY = sys.executable


def run_scene(scene, t_end=None, max_steps=None, folder=None):
    """Run a Scene on this process (a one-rank decomposition); return the Simulation."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = world()
    sim = Simulation(scene, lambda *a: SlabDecomposition(comm, *a), folder, log=None)
    sim.run(t_end=t_end, max_steps=max_steps, write=folder is not None)
    return sim


def mpirun(nranks, args, timeout=240, env=None):
    """``mpiexec -n N python -m mpi4py ARGS`` with a timeout; a hang is a failure."""
    e = dict(os.environ)
    e.update({"NUMBA_NUM_THREADS": "1", "UCX_TLS": e.get("UCX_TLS", "tcp,sm,self"),
              "HYDRA_LAUNCHER": e.get("HYDRA_LAUNCHER", "fork"), "MPIEXEC_TIMEOUT": str(timeout)})
    if env:
        e.update(env)
    cmd = ["mpiexec", "-n", str(nranks), PY, "-m", "mpi4py"] + [str(a) for a in args]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout + 30, env=e, cwd=ROOT)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"mpiexec hung: {' '.join(cmd)}\n{exc.stdout}\n{exc.stderr}")


def cli(args, timeout=120, cwd=None):
    """``python -m mpisph ARGS`` (one rank) as a subprocess."""
    e = dict(os.environ, NUMBA_NUM_THREADS="1")
    return subprocess.run([PY, "-m", "mpisph"] + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout, env=e, cwd=cwd or ROOT)
