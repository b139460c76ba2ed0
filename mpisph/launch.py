"""The MPI launcher that matches the MPI mpi4py was built against.

``bash .ci/setup`` writes ``.venv/bin/mpiexec``, a two-line script that runs
MPICH's own launcher by its unambiguous name (``mpiexec.mpich`` or
``mpiexec.hydra``): with OpenMPI installed beside MPICH (Debian's ParaView
pulls it in), ``mpiexec`` on PATH becomes OpenMPI's, which cannot start the
MPICH-built mpi4py.  Scripts and tests that start ranks take the launcher
from here: the venv's one when the running Python is the venv's, else
``mpiexec`` from PATH.
"""
import sys
from pathlib import Path


def mpiexec():
    """Path of the MPI launcher to use (see the module docstring)."""
    venv = Path(sys.executable).parent / "mpiexec"
    return str(venv) if venv.exists() else "mpiexec"
