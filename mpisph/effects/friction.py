"""Friction boundary condition (E14-E17): Manning-calibrated wall shear.

A fluid particle with at least one wall particle within r0 receives
E17: a_f = -(C_rough / r0) |v|^2 v / |v|  (from E16, tau_f = rho C_rough |v|^2).

Choice (METHOD.md leaves it open): the acceleration is applied **once per fluid
particle**, however many wall particles lie within r0, which keeps E17 a
stress on the particle's wall-facing area rather than one that grows with the
wall-particle spacing dxc.
"""
import math

from ..jit import pjit, prange
from ..kernels.grid import cell_index
from .base import Effect


@pjit
def wall_friction(n_owned, x, y, vx, vy, wx, wy, x0, y0, inv_cs, col0, nx, ny, wcell_start, worder,
                  r0, c_rough, ax, ay):
    r02 = r0 * r0
    k = c_rough / r0
    for i in prange(n_owned):
        ix, iy = cell_index(x[i], y[i], x0, y0, inv_cs, col0, nx, ny)
        near = False
        for jx in range(ix - 1, ix + 2):
            if near or jx < 0 or jx >= nx:
                continue
            for jy in range(iy - 1, iy + 2):
                if near or jy < 0 or jy >= ny:
                    continue
                c = jx * ny + jy
                for m in range(wcell_start[c], wcell_start[c + 1]):
                    j = worder[m]
                    dxw = x[i] - wx[j]
                    dyw = y[i] - wy[j]
                    if dxw * dxw + dyw * dyw < r02:
                        near = True
                        break
        if near:
            speed = math.sqrt(vx[i] * vx[i] + vy[i] * vy[i])
            # E17: |a_f| = C_rough |v|^2 / r0, against v
            ax[i] -= k * speed * vx[i]
            ay[i] -= k * speed * vy[i]


class Friction(Effect):
    name = "friction"
    reads_walls = True
    writes = ("ax", "ay")

    def __init__(self, scene):
        super().__init__(scene)
        self.r0 = scene.r0
        self.c_rough = scene.walls.c_rough

    def radius(self):
        return self.r0

    def rates(self, ctx):
        f, g, w = ctx.fluid, ctx.grid, ctx.walls
        wall_friction(f.n_owned, f.x, f.y, f.vx, f.vy, w.x, w.y, g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny,
                      ctx.wall_start, ctx.wall_order, self.r0, self.c_rough, f.ax, f.ay)
