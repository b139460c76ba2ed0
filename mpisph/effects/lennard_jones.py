"""Lennard-Jones wall particles: E6 repulsion, the walls of the paper."""
from ..kernels import pairs
from .base import Effect


class LennardJonesWalls(Effect):
    name = "lennard_jones_walls"
    reads = ()          # only wall particles, which every rank builds itself
    reads_walls = True
    writes = ("ax", "ay", "n_wall")

    def __init__(self, scene):
        super().__init__(scene)
        w = scene.walls
        self.r0 = scene.r0
        self.d0, self.p1, self.p2 = w.d0_m2_s2, w.p1, w.p2
        self.r_floor = w.r_floor_over_r0 * self.r0

    def radius(self):
        return self.r0

    def rates(self, ctx):
        f, g, w = ctx.fluid, ctx.grid, ctx.walls
        pairs.lennard_jones_walls(f.n_owned, f.x, f.y, w.x, w.y, w.nx, w.ny,
                                  g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny, ctx.wall_start, ctx.wall_order,
                                  self.r0, self.d0, self.p1, self.p2, self.r_floor,
                                  f.ax, f.ay, f.n_wall)
