"""The neighbour lists of one step (kernels.neighbours), kept for its stages.

Built by the stepper after the halo (``Stepper.prepare``): the fluid-pair
list when an effect reads neighbouring fluid particles, the fluid-wall list
when one reads wall particles.  The fluid list also splits the owned
particles into *interior* ones, whose neighbours are all owned, and
*boundary* ones, which have a halo particle in their list: at the second and
third Runge-Kutta stage the interior sums are computed while the halo is in
flight.
"""
import numpy as np

from .kernels import neighbours

ROW_ALIGN = 8          # list rows are grown to a multiple of this many entries


class NeighbourLists:
    def __init__(self, fluid_radius, wall_radius):
        """``fluid_radius`` / ``wall_radius``: list radii (interaction radius
        plus the skin), 0 for a list no effect needs."""
        self.fluid_radius, self.wall_radius = float(fluid_radius), float(wall_radius)
        self.nbr = np.zeros((0, 4 * ROW_ALIGN), np.uint32)
        self.count = np.zeros(0, np.uint32)
        self.halo = np.zeros(0, np.bool_)
        self.all = self.interior = self.boundary = np.zeros(0, np.uint32)
        self.near = np.zeros(0, np.uint32)          # owned particles with wall neighbours
        self.wall_start = np.zeros(1, np.int64)
        self.wall_nbr = np.zeros(0, np.uint32)
        self._wcount = np.zeros(0, np.int64)

    def build(self, fluid, grid, order, walls, wall_start, wall_order):
        """Lists for the current positions: ``order`` and ``grid.cell_start``
        bin the owned and halo particles, ``wall_order`` and ``wall_start``
        the wall particles."""
        n = fluid.n_owned
        g = grid
        if self.fluid_radius > 0:
            if len(self.count) < n:
                rows = int(1.25 * n) + 16
                self.nbr = np.zeros((rows, self.nbr.shape[1]), np.uint32)
                self.count = np.zeros(rows, np.uint32)
                self.halo = np.zeros(rows, np.bool_)
            args = (n, fluid.x, fluid.y, order, g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny, g.cell_start,
                    self.fluid_radius)
            top = neighbours.fluid_pairs(*args, self.nbr, self.count, self.halo)
            # the branch-free build writes each candidate at the next free slot: a
            # row is complete only while it has a spare one
            if top >= self.nbr.shape[1]:         # a row overflowed: widen them all, build again
                width = -(-int(1.25 * top + 1) // ROW_ALIGN) * ROW_ALIGN
                self.nbr = np.zeros((len(self.count), width), np.uint32)
                neighbours.fluid_pairs(*args, self.nbr, self.count, self.halo)
            self.all = np.arange(n, dtype=np.uint32)
            on_face = self.halo[:n]
            self.boundary = np.flatnonzero(on_face).astype(np.uint32)
            self.interior = np.flatnonzero(~on_face).astype(np.uint32)
        if self.wall_radius > 0:
            if len(self._wcount) < n:
                self._wcount = np.zeros(int(1.25 * n) + 16, np.int64)
            w = walls
            args = (fluid.x, fluid.y, w.x, w.y, g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny, wall_start, wall_order,
                    self.wall_radius)
            neighbours.wall_counts(n, *args, self._wcount)
            counts = self._wcount[:n]
            self.near = np.flatnonzero(counts).astype(np.uint32)
            self.wall_start = np.zeros(len(self.near) + 1, np.int64)
            np.cumsum(counts[self.near], out=self.wall_start[1:])
            if len(self.wall_nbr) < self.wall_start[-1]:
                self.wall_nbr = np.zeros(int(1.25 * self.wall_start[-1]) + 16, np.uint32)
            neighbours.wall_pairs(self.near, len(self.near), *args, self.wall_start, self.wall_nbr)

    def pairs(self):
        """Fluid pairs listed (the sum of the row counts)."""
        return int(self.count[:len(self.all)].sum())
