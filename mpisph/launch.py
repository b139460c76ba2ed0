"""The MPI launcher that matches the MPI mpi4py was built against.

``bash .ci/setup`` writes ``.venv/bin/mpiexec``, a two-line script that runs
MPICH's own launcher by its unambiguous name (``mpiexec.mpich`` or
``mpiexec.hydra``): with OpenMPI installed beside MPICH (Debian's ParaView
pulls it in), ``mpiexec`` on PATH becomes OpenMPI's, which cannot start the
MPICH-built mpi4py.  Scripts and tests that start ranks take the launcher
from here: the venv's one when the running Python is the venv's, else
``mpiexec`` from PATH.
"""
import os
import sys
from pathlib import Path


def mpiexec():
    """Path of the MPI launcher to use (see the module docstring)."""
    venv = Path(sys.executable).parent / "mpiexec"
    return str(venv) if venv.exists() else "mpiexec"


def warn_crowding(comm):
    """Warn on rank 0 (stderr) when a node of ``comm`` runs more threads
    (ranks on it x numba's threads) than the cores it may use.  Collective.
    It sees this job only: another job beside it goes uncounted."""
    import numba
    from decomposition.comm import node_crowding
    threads = numba.get_num_threads()
    workers, cores = node_crowding(comm, threads)
    if workers > cores and comm.rank == 0:
        sys.stderr.write(f"mpisph: warning: {workers // threads} rank(s) x {threads} numba thread(s) on a node "
                         f"with {cores} core(s): they take turns on the cores and the run slows down; "
                         f"set NUMBA_NUM_THREADS so that ranks x threads <= {cores}\n")
        sys.stderr.flush()


def in_mpi_job():
    """Whether this process was started by an MPI launcher (MPICH's or OpenMPI's)."""
    return any(k in os.environ for k in ("PMI_RANK", "PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_RANK"))


def launch_command(ranks, argv, cores=None):
    """(command, environment) that runs ``mpisph`` with ``argv`` on ``ranks``
    MPI ranks of this machine: MPICH's launcher (:func:`mpiexec`), this Python,
    ``-m mpi4py`` (an exception on one rank stops all) and, unless set,
    NUMBA_NUM_THREADS = cores // ranks (at least 1), UCX_TLS and HYDRA_LAUNCHER
    as the tests use them (docs/platform.md)."""
    cores = cores or len(os.sched_getaffinity(0))
    env = dict(os.environ)
    env.setdefault("NUMBA_NUM_THREADS", str(max(1, cores // ranks)))
    env.setdefault("UCX_TLS", "tcp,sm,self")
    env.setdefault("HYDRA_LAUNCHER", "fork")
    return [mpiexec(), "-n", str(ranks), sys.executable, "-m", "mpi4py", "-m", "mpisph", *argv], env


def without_ranks(argv):
    """``argv`` with its ``--ranks N`` (or ``--ranks=N``) taken out."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--ranks":
            skip = True
        elif not a.startswith("--ranks="):
            out.append(a)
    return out
