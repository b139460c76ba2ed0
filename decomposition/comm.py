"""Slab decomposition over mpi4py: migrate, build_halo, update_halo.

Three files, one job each: ``slabs.py`` the pure slab logic (bounds from a
load, owners, halo choice, packing), ``collectives.py`` the reductions and
the wait policy, and this one the slab of a rank and the particle messages
between neighbours.

One slab per rank along the channel axis x.  The neighbours of a slab are
the ranks left and right of it; at a closed end the neighbour is
``MPI.PROC_NULL`` (messages to it vanish, receives from it are empty), so no
code branches on "is there a neighbour".  A periodic channel wraps: rank 0's
left neighbour is the last rank (itself on one rank) and positions sent across
the wrap are shifted by the period.

Messages: counts first, then one contiguous buffer per direction.
"""
import sys
import time
import traceback

import numpy as np
from mpi4py import MPI

from . import slabs
from .collectives import WAIT_ENV, WAIT_MODES, Collectives, node_crowding, wait_mode, wait_setting  # noqa: F401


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


# A message's tag is its direction of travel plus its kind, so that messages
# between the same two ranks (on one or two periodic ranks, both neighbours
# are one rank) never match the wrong receive.
TO_RIGHT, TO_LEFT = 20, 30
COUNT, ROWS, HALO_UPDATE = 0, 1, 2     # kinds: a row count, the rows after it, a halo update's rows


class SlabDecomposition(Collectives):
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

    @classmethod
    def factory(cls, comm):
        """``factory(x0, cell, ncols, width, periodic)``: the decomposition of a
        domain over ``comm``, as mpisph.simulation.Simulation asks for it."""
        return lambda *a: cls(comm, *a)

    def __init__(self, comm, x0, cell_size, ncols, halo_width, periodic=False):
        super().__init__(comm)
        self.x0, self.cell_size, self.ncols = float(x0), float(cell_size), int(ncols)
        self.width = float(halo_width)
        self.periodic = bool(periodic)
        self.period = self.ncols * self.cell_size
        self.halo_cols = int(np.ceil(self.width / self.cell_size))
        if self.periodic and self.period < 2 * self.width:
            raise slabs.DecompositionError(f"periodic length {self.period:.3g} m is shorter than twice the halo width "
                             f"{self.width:.3g} m")
        r, s = self.rank, self.size
        if self.periodic:
            self.left, self.right = (r - 1) % s, (r + 1) % s
        else:
            self.left = r - 1 if r > 0 else MPI.PROC_NULL
            self.right = r + 1 if r < s - 1 else MPI.PROC_NULL
        self.set_edges(slabs.balanced_edges(np.zeros(self.ncols), s, self.min_cols))
        self.bytes_sent = 0             # point-to-point bytes and messages sent (benchmarks)
        self.messages_sent = 0
        self.halo_fields = ("x", "y")
        self._send = ((np.empty(0, np.int64), 0.0), (np.empty(0, np.int64), 0.0))
        self._buffers = slabs.Buffers()     # every message's rows, kept across builds
        self._counts = np.zeros((2, 1), np.int64)
        self._rcounts = np.zeros((2, 1), np.int64)
        self._send_buf = [np.empty((0, 2)), np.empty((0, 2))]
        self._recv_buf = [np.empty((0, 2)), np.empty((0, 2))]
        self._compiled = False          # the halo fields suit slabs.pack's compiled copy (build_halo)
        self._pending = []

    # ------------------------------------------------------------------ bounds
    @property
    def min_cols(self):
        """Fewest columns per slab: a halo never comes from beyond the next slab."""
        return max(1, self.halo_cols) if self.size > 1 else 1

    def set_edges(self, edges):
        self.edges = np.asarray(edges, np.int64)
        c0, c1 = self.edges[self.rank], self.edges[self.rank + 1]
        self.col_lo, self.col_hi = int(c0), int(c1)
        self.x_lo = self.x0 + c0 * self.cell_size
        self.x_hi = self.x0 + c1 * self.cell_size
        # the local grid: own columns plus the halo columns on each side
        self.grid_col_lo = self.col_lo - self.halo_cols - 1
        self.grid_ncols = (self.col_hi - self.col_lo) + 2 * self.halo_cols + 2

    def balance(self, weights):
        """Set the bounds from a global per-column load (same on every rank)."""
        self.set_edges(slabs.balanced_edges(weights, self.size, self.min_cols))

    def column_counts(self, x):
        """Global per-column particle count (allreduce of the local histograms)."""
        cols = np.clip(slabs.columns(x, self.x0, self.cell_size), 0, self.ncols - 1)
        return self._reduce(np.bincount(cols, minlength=self.ncols), MPI.SUM)

    def owns(self, x):
        """Mask of positions inside this slab (ends clamped to the first/last slab)."""
        own = slabs.owner_of_columns(slabs.columns(x, self.x0, self.cell_size), self.edges)
        return own == self.rank

    def wrap(self, x):
        """Periodic wrap of positions into [x0, x0 + period), in place."""
        if self.periodic:
            np.subtract(x, self.period * np.floor((x - self.x0) / self.period), out=x)

    # --------------------------------------------------------------- exchange
    def _exchange(self, sendbuf_left, sendbuf_right, ncol):
        """Send to both neighbours, receive from both: counts, then buffers.

        Nonblocking sends and receives with one tag per direction of travel
        (on one or two periodic ranks both neighbours are the same rank).
        Returns (from_left, from_right) as (k, ncol) views of the kept
        receive buffers, valid until the next exchange.
        """
        comm = self.comm
        sends = [np.ascontiguousarray(b, np.float64) for b in (sendbuf_left, sendbuf_right)]
        counts, rcounts = self._counts, self._rcounts
        counts[0, 0], counts[1, 0] = sends[0].shape[0], sends[1].shape[0]
        # (neighbour, tag of what we send it, tag of what it sends us)
        peers = ((self.left, TO_LEFT, TO_RIGHT), (self.right, TO_RIGHT, TO_LEFT))
        reqs = [comm.Irecv(rcounts[k], source=p, tag=t_in + COUNT) for k, (p, _, t_in) in enumerate(peers)]
        reqs += [comm.Isend(counts[k], dest=p, tag=t_out + COUNT) for k, (p, t_out, _) in enumerate(peers)]
        self._wait(reqs)
        out = [self._buffers.rows(("received", k), int(rcounts[k][0]), ncol) for k in range(2)]
        reqs = [comm.Irecv(out[k], source=p, tag=t_in + ROWS) for k, (p, _, t_in) in enumerate(peers)]
        reqs += [comm.Isend(sends[k], dest=p, tag=t_out + ROWS) for k, (p, t_out, _) in enumerate(peers)]
        self._wait(reqs)
        for k, (p, _, _) in enumerate(peers):
            if p != MPI.PROC_NULL:
                self.bytes_sent += sends[k].nbytes + counts[k].nbytes
                self.messages_sent += 2
        return out[0], out[1]

    def migrate(self, fluid, state_fields):
        """Send owned particles that left the slab to their new owner.

        Called at the start of a step whose lists are rebuilt (the stepper
        keeps its lists while they hold: mpisph.step), before
        ``build_halo``; drops the halo.  Particles travel with every field in
        ``state_fields`` and their global id.  A particle whose new owner is
        not a neighbouring slab would have crossed a whole slab in one step:
        that is an error that stops the run, never a silent loss.
        """
        n = fluid.n_owned
        x = fluid.x[:n]
        self.wrap(x)
        owner = slabs.owner_of_columns(slabs.columns(x, self.x0, self.cell_size), self.edges)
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
        if self.size == 1:
            go_l = go_r = go_l[:0]
        bl, br = (self._send_rows(k, arrays, idx, 0.0, fluid.id) for k, idx in enumerate((go_l, go_r)))
        ncol = len(arrays) + 1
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
        owner = slabs.owner_of_columns(slabs.columns(fluid.x[:n], self.x0, self.cell_size), self.edges)
        arrays = [getattr(fluid, f) for f in state_fields]
        out = []
        for r in range(self.size):
            idx = np.flatnonzero(owner == r)
            out.append((slabs.pack(arrays, idx), fluid.id[idx].copy()))
        self._settle()
        got = self.comm.alltoall(out)     # packed copies: the arrays can be refilled
        fluid.n_owned = fluid.n_total = 0
        for buf, ids in got:
            if len(ids):
                fluid.append_owned([buf[:, c] for c in range(buf.shape[1])], ids)

    def _send_rows(self, k, arrays, idx, shift, ids):
        """Rows idx of the arrays, then their ids as a last column, in the kept
        send buffer of direction k (0 left, 1 right)."""
        buf = self._buffers.rows(("sent", k), len(idx), len(arrays) + 1)
        slabs.pack(arrays, idx, shift, out=buf)
        buf[:, -1] = ids[idx]
        return buf

    def _is_left(self, owner):
        """Whether the new owner lies to the left (the short way round if periodic)."""
        if not self.periodic:
            return owner < self.rank
        d = (owner - self.rank) % self.size
        return d > self.size // 2 if self.size > 2 else owner == self.left

    def build_halo(self, fluid, fields):
        """Choose and send the particles each neighbour needs; keep the lists.

        Called after ``migrate``, at a step whose lists are rebuilt: owned particles within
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
        bl = self._send_rows(0, arrays, to_l, shift_l, fluid.id)
        br = self._send_rows(1, arrays, to_r, shift_r, fluid.id)
        ncol = len(arrays) + 1
        from_left, from_right = self._exchange(bl, br, ncol)
        # buffers of the later stages' update_halo: the same rows, no id column
        nf = len(self.halo_fields)
        rows = self._buffers.rows
        self._send_buf = [rows(("update sent", 0), len(to_l), nf), rows(("update sent", 1), len(to_r), nf)]
        self._recv_buf = [rows(("update received", 0), len(from_left), nf),
                          rows(("update received", 1), len(from_right), nf)]
        fluid.n_total = n
        fluid.reserve(n + len(from_left) + len(from_right))
        arrays = [getattr(fluid, f) for f in self.halo_fields]
        start = n
        for rb in (from_left, from_right):
            slabs.unpack(rb, arrays, start)       # the fields; the last column is the id
            fluid.id[start:start + len(rb)] = rb[:, -1].astype(np.int64)
            start += len(rb)
        fluid.n_total = start
        # the stages' updates copy the same fields, allocated alike until the next build
        self._compiled = slabs.compiled_ok([getattr(fluid, f) for f in self.halo_fields])

    def start_update_halo(self, fluid):
        """Post the resend of the halo fields on the kept lists (Runge-Kutta
        stages after the first); :meth:`finish_update_halo` completes it.

        Nonblocking: the owned particles' pairs that need no halo particle can
        be computed while the messages travel (mpisph.step).  The buffers and
        counts are the ones ``build_halo`` set up this step: nothing is
        allocated and no count is sent.  Assumes no particle was added or
        removed since ``build_halo``.
        """
        arrays = [getattr(fluid, f) for f in self.halo_fields]
        comm = self.comm
        reqs = []
        for k, (p, t_out, t_in) in enumerate(((self.left, TO_LEFT, TO_RIGHT), (self.right, TO_RIGHT, TO_LEFT))):
            idx, shift = self._send[k]
            if len(self._recv_buf[k]):
                reqs.append(comm.Irecv(self._recv_buf[k], source=p, tag=t_in + HALO_UPDATE))
            if len(idx) and p != MPI.PROC_NULL:
                slabs.pack(arrays, idx, shift, out=self._send_buf[k], compiled=self._compiled)
                reqs.append(comm.Isend(self._send_buf[k], dest=p, tag=t_out + HALO_UPDATE))
                self.bytes_sent += self._send_buf[k].nbytes
                self.messages_sent += 1
        self._pending = reqs

    def finish_update_halo(self, fluid):
        """Wait for the halo posted by :meth:`start_update_halo` and write it
        into the slots ``build_halo`` filled (from the left first)."""
        self._wait(self._pending)
        self._pending = []
        arrays = [getattr(fluid, f) for f in self.halo_fields]
        start = slabs.unpack(self._recv_buf[0], arrays, fluid.n_owned, self._compiled)
        slabs.unpack(self._recv_buf[1], arrays, start, self._compiled)

    def update_halo(self, fluid):
        """Resend the halo fields on the kept lists, and wait for them."""
        self.start_update_halo(fluid)
        self.finish_update_halo(fluid)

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
