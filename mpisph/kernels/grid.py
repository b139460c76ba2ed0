"""Cartesian cell grid: cell codes, a stable counting sort, neighbour cells.

The grid is global (origin and cell size shared by all ranks); a rank works on
the columns ``[ix_lo, ix_lo + nx)`` of it, so a cell belongs to exactly one
slab.  Cells are numbered column-major along the channel axis,
``c = ix * ny + iy``, which makes a slab a contiguous range of cell codes.

Cell indices are clamped to the grid.  Clamping is monotone, so two particles
closer than one cell size always land in the same or in adjacent cells; a
splash above the top row or a particle past the outlet only makes its
clamped cell fuller, never loses a pair.

Within a cell, particles are ordered by global id.  Neighbour sums then run in
an order that does not depend on how the channel is split between ranks, so
an N-rank run repeats the 1-rank run bit for bit (when both load their
compiled kernels from numba's cache: docs/validation.md).
"""
import numpy as np

from ..jit import jit


@jit
def cell_index(x, y, x0, y0, inv_cs, col0, nx, ny):
    """Clamped local (ix, iy) of a point in a grid of nx * ny cells.

    x0 is the origin of the *global* grid and col0 the global column of local
    column 0: the column is computed globally, so a particle falls in the same
    global cell whatever the decomposition (no round-off difference between
    local origins).
    """
    ix = int(np.floor((x - x0) * inv_cs)) - col0
    iy = int(np.floor((y - y0) * inv_cs))
    if ix < 0:
        ix = 0
    elif ix >= nx:
        ix = nx - 1
    if iy < 0:
        iy = 0
    elif iy >= ny:
        iy = ny - 1
    return ix, iy


@jit
def bin_particles(x, y, ids, n, x0, y0, inv_cs, col0, nx, ny, cell_start, order):
    """Counting sort of particles 0..n-1 by cell, ties broken by global id.

    Parameters
    ----------
    x, y, ids : arrays of at least n entries
    cell_start : int64 array of nx*ny + 1 entries (written): particles of
        cell c are ``order[cell_start[c]:cell_start[c+1]]``
    order : int64 array of at least n entries (written)
    """
    ncell = nx * ny
    for c in range(ncell + 1):
        cell_start[c] = 0
    cell = np.empty(n, np.int64)
    for i in range(n):
        ix, iy = cell_index(x[i], y[i], x0, y0, inv_cs, col0, nx, ny)
        c = ix * ny + iy
        cell[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    # insertion sort by id inside each cell (cells hold a few tens of
    # particles, mostly already in id order after the last reordering)
    for c in range(ncell):
        a = cell_start[c]
        b = cell_start[c + 1]
        for k in range(a + 1, b):
            p = order[k]
            key = ids[p]
            m = k - 1
            while m >= a and ids[order[m]] > key:
                order[m + 1] = order[m]
                m -= 1
            order[m + 1] = p


@jit
def cell_codes(x, y, n, x0, y0, inv_cs, col0, nx, ny):
    """Cell code of each of the first n particles."""
    out = np.empty(n, np.int64)
    for i in range(n):
        ix, iy = cell_index(x[i], y[i], x0, y0, inv_cs, col0, nx, ny)
        out[i] = ix * ny + iy
    return out
