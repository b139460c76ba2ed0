"""The wall's missing pressure term: an option, not the paper's method.

A fluid particle near a Lennard-Jones wall has no SPH neighbours on the
wall's side, so E2's pressure sum lacks the half of the kernel there and
pushes the particle toward the wall with about 2 p / (rho h sqrt(pi)) (the
Gaussian at the wall); the wall's E6 repulsion alone holds it, and the
particles crowd into a dense row at the bed (docs/log/table1.md, the friction
band).  This effect adds the term a fluid at the particle's own pressure
beyond the wall would give (kernels.walls.wall_pressure), so the pressure sum
near the wall is the interior's; E6 still keeps particles out of the wall.
The paper's walls (docs/method.md section 2) have no such term: a scene names ``wall_pressure`` to try it.
"""
from ..kernels import walls as kwalls
from .base import TalliedForce
from .registry import register


@register
class WallPressure(TalliedForce):
    name = "wall_pressure"
    reads_walls = True
    uses = ("p",)

    def __init__(self, scene):
        super().__init__(scene)
        self.kernel = scene.kernel_id
        self.h = scene.h
        self.support = scene.support
        self.length = scene.walls.dxc_m

    def radius(self):
        return self.support

    def rates(self, ctx):
        f, w, nb = ctx.fluid, ctx.walls, ctx.lists
        fx, fy = kwalls.wall_pressure(nb.near, len(nb.near), nb.wall_start, nb.wall_nbr, f.x, f.y, f.vx, f.vy, w.x,
                                      w.y, w.nx, w.ny, f.p, f.rho, f.mass, self.h, self.kernel, self.length,
                                      f.drho, f.ax, f.ay)
        self.tally.add_stage(fx, fy)

    def counters(self):
        t = self.tally
        if self.decomp is None:
            return {}
        s = self.decomp.sum([t.last[0], t.last[1]])
        return {"wall_pressure_force_x_N_m": float(s[0]), "wall_pressure_force_y_N_m": float(s[1])}
