"""Collectives over mpi4py, and how a rank waits for messages.

:class:`Collectives` holds the reductions, broadcasts and gathers that the
decomposition (decomposition.comm.SlabDecomposition) offers the rest of
mpisph, each one call on every rank.  In ``"yield"`` mode (:func:`wait_mode`)
each is a nonblocking request completed by testing and yielding the core, so
that ranks that outnumber the cores do not spin on the core another needs.
"""
import math
import os
import time

import numpy as np
from mpi4py import MPI

from . import slabs

WAIT_ENV = "MPISPH_MPI_WAIT"
WAIT_MODES = ("auto", "spin", "yield")


def wait_setting():
    """The ``MPISPH_MPI_WAIT`` setting; DecompositionError names a bad value."""
    mode = os.environ.get(WAIT_ENV, "auto").strip().lower() or "auto"
    if mode not in WAIT_MODES:
        raise slabs.DecompositionError(f"environment variable {WAIT_ENV}={os.environ[WAIT_ENV]!r}: "
                                       f"allowed values are {', '.join(WAIT_MODES)}")
    return mode


def wait_mode(comm):
    """How the ranks of ``comm`` wait for messages: ``"spin"`` or ``"yield"``.

    MPICH polls while it waits, and the ch4 device that Debian's MPICH is
    built with has no setting that makes a single-threaded rank give up its
    core (``MPIR_CVAR_POLLS_BEFORE_YIELD`` is read by the ch3 device only;
    docs/log/performance.md has the measurements).  With more ranks on a node
    than cores, a rank that spins takes the core that the rank it waits for
    needs, and every exchange waits for a time slice.  In ``"yield"`` mode
    the decomposition's messages and reductions are nonblocking requests,
    completed by testing and calling ``sched_yield`` between tests.

    ``MPISPH_MPI_WAIT`` = ``auto`` (default: yield when a node runs more
    ranks than the cores this process may use), ``spin`` or ``yield``.
    Collective over ``comm``; every rank gets the same answer.
    """
    mode = wait_setting()
    if mode == "auto":
        ranks, cores = node_crowding(comm, 1)
        mode = "yield" if ranks > cores else "spin"
    return mode


def node_crowding(comm, threads):
    """(workers, cores) of the most crowded node: the ranks of ``comm`` on it
    times ``threads`` each, against the cores its first rank may use
    (``os.sched_getaffinity``).  Collective over ``comm``; every rank gets
    the same answer.  ``workers > cores`` means numba's threads and the ranks
    take turns on the cores (docs/log/testing.md measures what that costs).
    """
    local = comm.Split_type(MPI.COMM_TYPE_SHARED)
    mine = (local.size * threads, len(os.sched_getaffinity(0)))
    local.Free()
    return max(comm.allgather(mine), key=lambda wc: wc[0] - wc[1])


class Collectives:
    """Reductions, broadcasts and gathers over ``comm``; every method is a
    collective call that every rank makes, in the same order."""

    def __init__(self, comm):
        self.comm = comm
        self.rank, self.size = comm.rank, comm.size
        self.yielding = comm.size > 1 and wait_mode(comm) == "yield"
        self.reduce_s = 0.0         # seconds this rank spent in loads() and the reductions (its wait for the others)

    def _wait(self, requests):
        """Complete ``requests``; in yield mode give up the core between tests."""
        if not self.yielding:
            MPI.Request.Waitall(requests)
            return
        while not MPI.Request.Testall(requests):
            os.sched_yield()

    def _settle(self):
        """Before a blocking collective in yield mode: wait, yielding, until
        every rank has arrived, so that the collective finds them all."""
        if self.yielding:
            self._wait([self.comm.Ibarrier()])

    def loads(self, value):
        """Every rank's value of a number (a load: particle count, step time), on every rank."""
        a = np.array([float(value)])
        out = np.empty(self.size)
        t0 = time.perf_counter()
        if self.yielding:
            self._wait([self.comm.Iallgather(a, out)])
        else:
            self.comm.Allgather(a, out)
        self.reduce_s += time.perf_counter() - t0
        return out

    def _reduce(self, values, op):
        """Allreduce of float64 values, elementwise (yielding in yield mode)."""
        a = np.ascontiguousarray(values, np.float64)
        out = np.empty_like(a)
        t0 = time.perf_counter()
        if self.yielding:
            self._wait([self.comm.Iallreduce(a, out, op=op)])
        else:
            self.comm.Allreduce(a, out, op=op)
        self.reduce_s += time.perf_counter() - t0
        return out

    def min(self, value):
        return float(self._reduce([value], MPI.MIN)[0])

    def max(self, value):
        return float(self._reduce([value], MPI.MAX)[0])

    def sum(self, values):
        return self._reduce(values, MPI.SUM)

    def fsum_columns(self, rows):
        """Exactly rounded sums (math.fsum) of each row of ``rows`` (k x ncols,
        per-column values of this rank's columns) over every column of every
        rank: the same bits whatever the decomposition, because each column
        lies in one slab and fsum does not depend on the order."""
        rows = np.asarray(rows, np.float64)
        keep = rows[:, np.any(rows != 0.0, axis=0)]
        self._settle()
        parts = self.comm.allgather(keep)
        return np.array([math.fsum(v for p in parts for v in p[k]) for k in range(rows.shape[0])])

    def max_array(self, values):
        return self._reduce(values, MPI.MAX)

    def bcast(self, value):
        """Rank 0's value on every rank."""
        self._settle()
        return self.comm.bcast(value, root=0)

    def all_true(self, flag):
        return self.min(1.0 if flag else 0.0) > 0.0

    def offsets(self, n_local):
        """(offset of this rank's rows, total rows) for a global array."""
        counts = self.loads(int(n_local)).astype(np.int64)
        return int(counts[:self.rank].sum()), int(counts.sum())

    def gather(self, obj):
        """Python objects from every rank, in rank order, on rank 0 (None elsewhere)."""
        self._settle()
        return self.comm.gather(obj, root=0)

    def gatherv(self, a):
        """Rows of a from every rank, concatenated in rank order, on rank 0 (None elsewhere)."""
        a = np.ascontiguousarray(a)
        self._settle()
        counts = self.comm.gather(a.shape[0], root=0)
        if self.rank == 0:
            out = np.empty((sum(counts),) + a.shape[1:], a.dtype)
            row = int(np.prod(a.shape[1:])) if a.ndim > 1 else 1
            self.comm.Gatherv(a, [out, [c * row for c in counts]], root=0)
            return out
        self.comm.Gatherv(a, None, root=0)
        return None

    def barrier(self):
        if self.yielding:
            self._settle()          # the yielding Ibarrier is the barrier
        else:
            self.comm.Barrier()
