"""Slab decomposition over mpi4py: migrate, build_halo, update_halo.

One slab per rank along the channel axis x.  The neighbours of a slab are
the ranks left and right of it; at a closed end the neighbour is
``MPI.PROC_NULL`` (messages to it vanish, receives from it are empty), so no
code branches on "is there a neighbour".  A periodic channel wraps: rank 0's
left neighbour is the last rank (itself on one rank) and positions sent across
the wrap are shifted by the period.

Messages: counts first, then one contiguous buffer per direction.
"""
import math
import sys
import time
import traceback

import numpy as np
from mpi4py import MPI

from . import slabs


def world():
    return MPI.COMM_WORLD


# seconds between writing the error and MPI_Abort: the launcher's proxies
# forward each rank's stderr asynchronously, and an abort from the rank that
# failed first tore down the others' (and its own) unforwarded message once
# in CI (test_restart: the crash message missing from stderr)
ABORT_GRACE_S = 0.5


def abort_on_error(func, *args, comm=None, **kw):
    """Run func; if it raises on any rank, print the message and stop all ranks.

    On one rank the exception propagates (so the CLI can map it to an exit
    code).  On several ranks, ``MPI.Abort`` ends every rank at once instead of
    leaving the others waiting in a collective call.
    """
    comm = comm or MPI.COMM_WORLD
    try:
        return func(*args, **kw)
    except SystemExit as exc:
        if comm.size == 1 or exc.code in (0, None):
            raise
        sys.stderr.write(f"[rank {comm.rank}] exiting with code {exc.code}\n")
        sys.stderr.flush()
        time.sleep(ABORT_GRACE_S)
        comm.Abort(exc.code if isinstance(exc.code, int) else 1)
    except BaseException:
        if comm.size == 1:
            raise
        sys.stderr.write(f"[rank {comm.rank}] error, stopping all ranks:\n{traceback.format_exc()}")
        sys.stderr.flush()
        time.sleep(ABORT_GRACE_S)
        comm.Abort(1)


class SlabDecomposition:
    """Slabs of whole cell columns of the global grid.

    Parameters
    ----------
    comm : MPI communicator
    x0, cell_size, ncols : the global grid along x (column c spans
        [x0 + c cs, x0 + (c+1) cs))
    halo_width : how far from a face the neighbour needs particles (m);
        the largest interaction radius of the active effects plus a skin
    periodic : wrap x with period ncols * cell_size
    """

    def __init__(self, comm, x0, cell_size, ncols, halo_width, periodic=False):
        self.comm = comm
        self.rank, self.size = comm.rank, comm.size
        self.x0, self.cs, self.ncols = float(x0), float(cell_size), int(ncols)
        self.width = float(halo_width)
        self.periodic = bool(periodic)
        self.period = self.ncols * self.cs
        self.halo_cols = int(np.ceil(self.width / self.cs))
        if self.periodic and self.period < 2 * self.width:
            raise ValueError(f"periodic length {self.period:.3g} m is shorter than twice the halo width "
                             f"{self.width:.3g} m")
        r, s = self.rank, self.size
        if self.periodic:
            self.left, self.right = (r - 1) % s, (r + 1) % s
        else:
            self.left = r - 1 if r > 0 else MPI.PROC_NULL
            self.right = r + 1 if r < s - 1 else MPI.PROC_NULL
        self.set_edges(slabs.balanced_edges(np.zeros(self.ncols), s, self.min_cols))
        self.bytes_sent = 0
        self.halo_fields = ("x", "y")
        self._send = ((np.empty(0, np.int64), 0.0), (np.empty(0, np.int64), 0.0))

    # ------------------------------------------------------------------ bounds
    @property
    def min_cols(self):
        """Fewest columns per slab: a halo never comes from beyond the next slab."""
        return max(1, self.halo_cols) if self.size > 1 else 1

    def set_edges(self, edges):
        self.edges = np.asarray(edges, np.int64)
        c0, c1 = self.edges[self.rank], self.edges[self.rank + 1]
        self.col_lo, self.col_hi = int(c0), int(c1)
        self.x_lo = self.x0 + c0 * self.cs
        self.x_hi = self.x0 + c1 * self.cs
        # the local grid: own columns plus the halo columns on each side
        self.grid_col_lo = self.col_lo - self.halo_cols - 1
        self.grid_ncols = (self.col_hi - self.col_lo) + 2 * self.halo_cols + 2

    def balance(self, weights):
        """Set the bounds from a global per-column load (same on every rank)."""
        self.set_edges(slabs.balanced_edges(weights, self.size, self.min_cols))

    def column_counts(self, x):
        """Global per-column particle count (allreduce of the local histograms)."""
        cols = np.clip(slabs.columns(x, self.x0, self.cs), 0, self.ncols - 1)
        local = np.bincount(cols, minlength=self.ncols).astype(np.float64)
        out = np.empty_like(local)
        self.comm.Allreduce(local, out, op=MPI.SUM)
        return out

    def owns(self, x):
        """Mask of positions inside this slab (ends clamped to the first/last slab)."""
        own = slabs.owner_of_columns(slabs.columns(x, self.x0, self.cs), self.edges)
        return own == self.rank

    def wrap(self, x):
        """Periodic wrap of positions into [x0, x0 + period), in place."""
        if self.periodic:
            np.subtract(x, self.period * np.floor((x - self.x0) / self.period), out=x)

    # --------------------------------------------------------------- exchange
    def _exchange(self, sendbuf_left, sendbuf_right, ncol, dtype=np.float64):
        """Send to both neighbours, receive from both: counts, then buffers.

        Returns (from_left, from_right) as (k, ncol) arrays.
        """
        comm = self.comm
        out = []
        for buf, dest, src in ((sendbuf_right, self.right, self.left),
                               (sendbuf_left, self.left, self.right)):
            buf = np.ascontiguousarray(buf, dtype)
            cnt = np.array([buf.shape[0]], np.int64)
            rcnt = np.zeros(1, np.int64)
            comm.Sendrecv(cnt, dest=dest, sendtag=11, recvbuf=rcnt, source=src, recvtag=11)
            rbuf = np.empty((int(rcnt[0]), ncol), dtype)
            comm.Sendrecv(buf, dest=dest, sendtag=12, recvbuf=rbuf, source=src, recvtag=12)
            if dest != MPI.PROC_NULL:
                self.bytes_sent += buf.nbytes + cnt.nbytes
            out.append(rbuf)
        from_left, from_right = out[0], out[1]
        return from_left, from_right

    def migrate(self, fluid, state_fields):
        """Send owned particles that left the slab to their new owner.

        Called once per step, after the last Runge-Kutta stage and before
        ``build_halo``; drops the halo.  Particles travel with every field in
        ``state_fields`` and their global id.  A particle whose new owner is
        not a neighbouring slab would have crossed a whole slab in one step:
        that is an error that stops the run, never a silent loss.
        """
        n = fluid.n_owned
        x = fluid.x[:n]
        self.wrap(x)
        owner = slabs.owner_of_columns(slabs.columns(x, self.x0, self.cs), self.edges)
        stay = owner == self.rank
        go_l = np.flatnonzero((owner != self.rank) & self._is_left(owner))
        go_r = np.flatnonzero((owner != self.rank) & ~self._is_left(owner))
        if self.size > 1:
            for idx in (go_l, go_r):
                far = owner[idx][(owner[idx] != self.left) & (owner[idx] != self.right)]
                if len(far):
                    k = idx[np.flatnonzero((owner[idx] != self.left) & (owner[idx] != self.right))[0]]
                    raise RuntimeError(
                        f"particle id {fluid.id[k]} at x = {fluid.x[k]:.6g} m moved from slab {self.rank} "
                        f"to slab {owner[k]}, past a whole slab in one step (dt too large for the slab width)")
        else:
            stay[:] = True
        arrays = [getattr(fluid, f) for f in state_fields]
        ncol = len(arrays) + 1
        def buf(idx):
            b = slabs.pack(arrays, idx)
            return np.concatenate([b, fluid.id[idx].astype(np.float64)[:, None]], axis=1)
        bl, br = (buf(go_l), buf(go_r)) if self.size > 1 else (np.empty((0, ncol)), np.empty((0, ncol)))
        from_left, from_right = self._exchange(bl, br, ncol)
        fluid.keep_owned(stay)
        for rb in (from_left, from_right):
            if len(rb):
                fluid.append_owned([rb[:, c] for c in range(ncol - 1)], rb[:, -1].astype(np.int64))

    def redistribute(self, fluid, state_fields):
        """Send every owned particle to the owner of its column, wherever it is.

        Called after the bounds move (``rebalance``), when a particle may
        belong to any slab; an all-to-all, so it is kept out of the step.
        Drops the halo.
        """
        n = fluid.n_owned
        self.wrap(fluid.x[:n])
        owner = slabs.owner_of_columns(slabs.columns(fluid.x[:n], self.x0, self.cs), self.edges)
        arrays = [getattr(fluid, f) for f in state_fields]
        out = []
        for r in range(self.size):
            idx = np.flatnonzero(owner == r)
            out.append((slabs.pack(arrays, idx), fluid.id[idx].copy()))
        got = self.comm.alltoall(out)     # packed copies: the arrays can be refilled
        fluid.n_owned = fluid.n_total = 0
        for buf, ids in got:
            if len(ids):
                fluid.append_owned([buf[:, c] for c in range(buf.shape[1])], ids)

    def loads(self, value):
        """Every rank's load (particle count or step time), on every rank."""
        return np.array(self.comm.allgather(float(value)))

    def _is_left(self, owner):
        """Whether the new owner lies to the left (the short way round if periodic)."""
        if not self.periodic:
            return owner < self.rank
        d = (owner - self.rank) % self.size
        return d > self.size // 2 if self.size > 2 else owner == self.left

    def build_halo(self, fluid, fields):
        """Choose and send the particles each neighbour needs; keep the lists.

        Called once per step after ``migrate``: owned particles within
        ``halo_width`` of a face are copied to the neighbour across it (with
        the periodic shift where the face is the wrap) and appended after the
        owned ones, from the left first.  ``fields`` are the fields the active
        effects read from neighbours; ids always travel here so that cells can
        order halo particles by id.
        """
        self.halo_fields = tuple(dict.fromkeys(("x", "y") + tuple(fields)))
        n = fluid.n_owned
        to_l, to_r = slabs.halo_indices(fluid.x[:n], self.x_lo, self.x_hi, self.width)
        shift_l = self.period if (self.periodic and self.rank == 0) else 0.0
        shift_r = -self.period if (self.periodic and self.rank == self.size - 1) else 0.0
        self._send = ((to_l, shift_l), (to_r, shift_r))
        arrays = [getattr(fluid, f) for f in self.halo_fields]
        bl = np.concatenate([slabs.pack(arrays, to_l, shift_l), fluid.id[to_l].astype(np.float64)[:, None]], 1)
        br = np.concatenate([slabs.pack(arrays, to_r, shift_r), fluid.id[to_r].astype(np.float64)[:, None]], 1)
        ncol = len(arrays) + 1
        from_left, from_right = self._exchange(bl, br, ncol)
        self._recv = (len(from_left), len(from_right))
        fluid.n_total = n
        fluid.reserve(n + len(from_left) + len(from_right))
        arrays = [getattr(fluid, f) for f in self.halo_fields]
        start = n
        for rb in (from_left, from_right):
            slabs.unpack(rb[:, :-1], arrays, start)
            fluid.id[start:start + len(rb)] = rb[:, -1].astype(np.int64)
            start += len(rb)
        fluid.n_total = start

    def update_halo(self, fluid):
        """Resend the halo fields on the kept lists (every Runge-Kutta stage).

        Assumes ``build_halo`` ran this step and no particle was added or
        removed since: the receiving slots are those ``build_halo`` filled.
        """
        arrays = [getattr(fluid, f) for f in self.halo_fields]
        (to_l, shift_l), (to_r, shift_r) = self._send
        from_left, from_right = self._exchange(slabs.pack(arrays, to_l, shift_l),
                                               slabs.pack(arrays, to_r, shift_r), len(arrays))
        if (len(from_left), len(from_right)) != self._recv:
            raise RuntimeError("halo sizes changed between build_halo and update_halo")
        start = slabs.unpack(from_left, arrays, fluid.n_owned)
        slabs.unpack(from_right, arrays, start)

    def select_walls(self, walls):
        """The wall particles this slab needs: its own and those within the
        halo width of its faces, with periodic images.  Walls never move and
        every rank builds all of them, so no message is needed."""
        lo, hi = self.x_lo - self.width, self.x_hi + self.width
        parts = [walls.subset((walls.x >= lo) & (walls.x < hi))]
        if self.periodic:
            for shift in (self.period, -self.period):
                m = (walls.x + shift >= lo) & (walls.x + shift < hi)
                if m.any():
                    s = walls.subset(m)
                    s.x = s.x + shift
                    parts.append(s)
        if len(parts) == 1:
            return parts[0]
        from_parts = type(walls)
        cat = lambda name: np.concatenate([getattr(p, name) for p in parts])
        return from_parts(cat("x"), cat("y"), cat("nx"), cat("ny"), cat("id"))

    # ------------------------------------------------------------- reductions
    def min(self, value):
        return self.comm.allreduce(float(value), op=MPI.MIN)

    def max(self, value):
        return self.comm.allreduce(float(value), op=MPI.MAX)

    def sum(self, values):
        a = np.asarray(values, np.float64)
        out = np.empty_like(a)
        self.comm.Allreduce(a, out, op=MPI.SUM)
        return out

    def fsum_columns(self, rows):
        """Exactly rounded sums (math.fsum) of each row of ``rows`` (k x ncols,
        per-column values of this rank's columns) over every column of every
        rank: the same bits whatever the decomposition, because each column
        lies in one slab and fsum does not depend on the order."""
        rows = np.asarray(rows, np.float64)
        keep = rows[:, np.any(rows != 0.0, axis=0)]
        parts = self.comm.allgather(keep)
        return np.array([math.fsum(v for p in parts for v in p[k]) for k in range(rows.shape[0])])

    def max_array(self, values):
        a = np.ascontiguousarray(values, np.float64)
        out = np.empty_like(a)
        self.comm.Allreduce(a, out, op=MPI.MAX)
        return out

    def bcast(self, value):
        """Rank 0's value on every rank."""
        return self.comm.bcast(value, root=0)

    def all_true(self, flag):
        return self.comm.allreduce(bool(flag), op=MPI.LAND)

    def offsets(self, n_local):
        """(offset of this rank's rows, total rows) for a global array."""
        n = int(n_local)
        off = self.comm.exscan(n) or 0
        return (0 if self.rank == 0 else off), self.comm.allreduce(n)

    def gather(self, obj):
        """Python objects from every rank, in rank order, on rank 0 (None elsewhere)."""
        return self.comm.gather(obj, root=0)

    def gatherv(self, a):
        """Rows of a from every rank, concatenated in rank order, on rank 0 (None elsewhere)."""
        a = np.ascontiguousarray(a)
        counts = self.comm.gather(a.shape[0], root=0)
        if self.rank == 0:
            out = np.empty((sum(counts),) + a.shape[1:], a.dtype)
            row = int(np.prod(a.shape[1:])) if a.ndim > 1 else 1
            self.comm.Gatherv(a, [out, [c * row for c in counts]], root=0)
            return out
        self.comm.Gatherv(a, None, root=0)
        return None

    def barrier(self):
        self.comm.Barrier()
