"""Domain decomposition of a long channel into slabs along x, over mpi4py.

All of mpi4py lives in this package.  :mod:`decomposition.slabs` holds the
pure logic (slab bounds, halo choice, packing), testable without MPI;
:mod:`decomposition.comm` does the communication: ``migrate``,
``build_halo``, ``update_halo`` (the LAMMPS vocabulary), reductions, and
stopping every rank when one fails.
"""
