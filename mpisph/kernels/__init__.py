"""Pure numba kernels: arrays and scalars in, arrays out.

Nothing in this package imports mpi4py, does I/O or holds objects; a test
checks that importing it leaves ``mpi4py`` out of ``sys.modules``.
"""
