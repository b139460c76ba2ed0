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
from .base import Effect, ForceTally


@pjit
def wall_friction(n_owned, x, y, vx, vy, wx, wy, x0, y0, inv_cs, col0, nx, ny, wcell_start, worder,
                  r0, c_rough, mass, ax, ay):
    """Adds E17 to (ax, ay); returns the total friction force (N per m of width)
    on the owned particles and how many of them touch the wall."""
    r02 = r0 * r0
    k = c_rough / r0
    fx = 0.0
    fy = 0.0
    touching = 0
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
            fx -= mass[i] * k * speed * vx[i]
            fy -= mass[i] * k * speed * vy[i]
            touching += 1
    return fx, fy, touching


class Friction(Effect):
    name = "friction"
    state_summed = ("impulse",)     # the tally's impulse (N s/m), for the momentum budget
    reads_walls = True
    writes = ("ax", "ay")

    def __init__(self, scene):
        super().__init__(scene)
        self.r0 = scene.r0
        self.c_rough = scene.walls.c_rough
        self.tally = ForceTally()   # local friction force and impulse (N/m, N s/m)
        self.touching = 0           # local fluid particles within r0 of a wall, last stage
        self.decomp = None

    def attach(self, sim):
        self.decomp = sim.decomp

    def radius(self):
        return self.r0

    def rates(self, ctx):
        f, g, w = ctx.fluid, ctx.grid, ctx.walls
        fx, fy, n = wall_friction(f.n_owned, f.x, f.y, f.vx, f.vy, w.x, w.y, g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny,
                      ctx.wall_start, ctx.wall_order, self.r0, self.c_rough, f.mass, f.ax, f.ay)
        self.tally.add_stage(fx, fy)
        self.touching = n

    def end_step(self, stepper):
        self.tally.close_step(stepper.dt)

    def counters(self):
        """Friction force of the last stage and impulse since the start, summed
        over the ranks (collective).  Per metre of bed and averaged over time,
        the streamwise impulse rate is the friction part of tau_b in E7."""
        t = self.tally
        if self.decomp is None:
            return {}
        s = self.decomp.sum([t.last[0], t.last[1], t.impulse[0], t.impulse[1], self.touching])
        return {"friction_force_x_N_m": float(s[0]), "friction_force_y_N_m": float(s[1]),
                "friction_impulse_x_N_s_m": float(s[2]), "friction_impulse_y_N_s_m": float(s[3]),
                "friction_particles": int(s[4])}

    @property
    def impulse(self):
        return self.tally.impulse
