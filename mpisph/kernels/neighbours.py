"""Neighbour lists, built from the cell lists and kept while they hold (Verlet lists).

The one neighbour scan of the code: :func:`block` gives the 5 x 5 cells
around a particle in the lists' grid (cells of half the halo width, see
mpisph.step), and the two builders below walk them; every pair loop then
reads its neighbours from a list instead of scanning cells again at each
Runge-Kutta stage.

* Fluid pairs (:func:`fluid_pairs`): row i of ``nbr`` holds, in its first
  ``count[i]`` entries, the local index j (owned or halo) of every fluid
  particle within ``radius`` of owned particle i, j != i.
* Fluid-wall pairs (:func:`wall_counts`, :func:`wall_pairs`): for the owned
  particles that have a wall particle within ``radius``, the wall particles'
  local indices.

Order: the block's columns left to right, each column's five cells upward
as one contiguous range of the cell-ordered ``order`` array, and particles
within a cell by global id (kernels.grid): the sequence of particles in a
list, hence the order of every pair sum, is the same whatever the
decomposition.

A list stays valid while ``radius`` is the interaction radius plus a skin
and no pair has closed by more than the skin since the list was built: the
stepper keeps the lists for as many steps as that allows (:func:`drift`,
mpisph.step); the pair loops test the true distance at every stage.
"""
import math

from ..jit import jit, pjit, prange
from .grid import cell_index


REACH = 2      # cells on each side: radius <= 2 cells of the lists' grid


@jit
def block(x, y, x0, y0, inv_cs, col0, nx, ny):
    """(jx_lo, jx_hi, jy_lo, jy_hi): the columns and rows, inclusive and
    clamped to the grid, of the 5 x 5 cells around the point (x, y).  Any
    particle within 2 cell sizes of it lies there (clamping is monotone)."""
    ix, iy = cell_index(x, y, x0, y0, inv_cs, col0, nx, ny)
    return max(ix - REACH, 0), min(ix + REACH, nx - 1), max(iy - REACH, 0), min(iy + REACH, ny - 1)


@pjit
def fluid_pairs(n_owned, x, y, order, x0, y0, inv_cs, col0, nx, ny, cell_start, radius, nbr, count, halo):
    """Fill ``nbr[i, :count[i]]`` for the owned particles; returns the largest count.

    ``radius`` must not exceed 2 cell sizes.  A row holds at most
    ``nbr.shape[1]`` entries: when the largest count reaches that, the caller
    grows ``nbr`` and builds again.  ``halo[i]`` = True when the list of i
    holds a halo particle (index >= n_owned): i is then a boundary
    particle, whose sums must wait for the halo exchange.
    """
    r2max = radius * radius
    width = nbr.shape[1]
    for i in prange(n_owned):
        xi = x[i]
        yi = y[i]
        jx_lo, jx_hi, jy_lo, jy_hi = block(xi, yi, x0, y0, inv_cs, col0, nx, ny)
        c = 0
        for jx in range(jx_lo, jx_hi + 1):
            for k in range(cell_start[jx * ny + jy_lo], cell_start[jx * ny + jy_hi + 1]):
                j = order[k]
                dx = xi - x[j]
                dy = yi - y[j]
                # branch-free: write every candidate, advance past a neighbour only
                if c < width:
                    nbr[i, c] = j
                c += (dx * dx + dy * dy < r2max) & (j != i)
        count[i] = c
        far = False
        for m in range(min(c, width)):
            far |= nbr[i, m] >= n_owned
        halo[i] = far
    top = 0
    for i in range(n_owned):
        top = max(top, count[i])
    return top


@pjit
def wall_counts(n_owned, x, y, wx, wy, x0, y0, inv_cs, col0, nx, ny, wcell_start, worder, radius, count):
    """``count[i]``: wall particles within ``radius`` of owned particle i."""
    r2max = radius * radius
    for i in prange(n_owned):
        xi = x[i]
        yi = y[i]
        jx_lo, jx_hi, jy_lo, jy_hi = block(xi, yi, x0, y0, inv_cs, col0, nx, ny)
        c = 0
        for jx in range(jx_lo, jx_hi + 1):
            for k in range(wcell_start[jx * ny + jy_lo], wcell_start[jx * ny + jy_hi + 1]):
                j = worder[k]
                dx = xi - wx[j]
                dy = yi - wy[j]
                c += dx * dx + dy * dy < r2max
        count[i] = c


@pjit
def wall_pairs(near, n_near, x, y, wx, wy, x0, y0, inv_cs, col0, nx, ny, wcell_start, worder, radius, start, wnbr):
    """``wnbr[start[s]:start[s + 1]]``: the wall particles within ``radius``
    of owned particle ``near[s]`` (the counts of :func:`wall_counts`, summed)."""
    r2max = radius * radius
    for s in prange(n_near):
        i = near[s]
        xi = x[i]
        yi = y[i]
        jx_lo, jx_hi, jy_lo, jy_hi = block(xi, yi, x0, y0, inv_cs, col0, nx, ny)
        m = start[s]
        for jx in range(jx_lo, jx_hi + 1):
            for k in range(wcell_start[jx * ny + jy_lo], wcell_start[jx * ny + jy_hi + 1]):
                j = worder[k]
                dx = xi - wx[j]
                dy = yi - wy[j]
                if dx * dx + dy * dy < r2max:
                    wnbr[m] = j
                    m += 1


@jit
def drift(n_owned, x, y, x_built, y_built, vx, vy):
    """What decides whether the lists of the last build still hold for the
    next step (mpisph.step), from the displacements d_i of the owned
    particles since the build: (largest |d_i|, the bounding box of the d_i
    as max dx, -min dx, max dy, -min dy, largest speed).  A pair has closed
    by at most |d_i - d_j|, which is under the box's diagonal; a fluid
    particle has closed on a (fixed) wall particle by at most |d_i|.  With
    no particle: zeros, and a box of -inf (empty)."""
    d2 = 0.0
    v2 = 0.0
    dx_hi = -math.inf
    dx_lo = math.inf
    dy_hi = -math.inf
    dy_lo = math.inf
    for i in range(n_owned):
        dx = x[i] - x_built[i]
        dy = y[i] - y_built[i]
        d2 = max(d2, dx * dx + dy * dy)
        dx_hi = max(dx_hi, dx)
        dx_lo = min(dx_lo, dx)
        dy_hi = max(dy_hi, dy)
        dy_lo = min(dy_lo, dy)
        v2 = max(v2, vx[i] * vx[i] + vy[i] * vy[i])
    return d2 ** 0.5, dx_hi, -dx_lo, dy_hi, -dy_lo, v2 ** 0.5
