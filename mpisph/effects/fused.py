"""Pressure and artificial viscosity in one pair loop, when a scene has both.

Not an effect a scene names: :func:`mpisph.effects.build` puts it in place of
the two (at the first one's position) so that the neighbour scan, distance
and kernel gradient of each pair are computed once (kernels.pairs.
pressure_viscosity).  Each part keeps its own parameters, fields and time-step
limit; a scene with only one of them runs that effect's own loop.
"""
import numpy as np

from ..kernels import pairs
from .base import Effect


class PressureViscosity(Effect):
    def __init__(self, pressure, viscosity):
        super().__init__(pressure.scene)
        self.p, self.v = pressure, viscosity
        self.name = f"{pressure.name}+{viscosity.name}"
        self.reads = tuple(dict.fromkeys(pressure.reads + viscosity.reads))
        self.writes = tuple(dict.fromkeys(pressure.writes + viscosity.writes))
        self.nb = np.zeros((0, pairs.NB_FIELDS))     # packed neighbour rows, reused

    def radius(self):
        return max(self.p.radius(), self.v.radius())

    def rates(self, ctx):
        f, g, p, v = ctx.fluid, ctx.grid, self.p, self.v
        p.prepare(ctx)
        v.prepare(ctx)
        if len(self.nb) < f.n_total:
            self.nb = np.zeros((f.capacity, pairs.NB_FIELDS))
        pairs.pack_neighbours(f.n_total, ctx.order, f.x, f.y, f.vx, f.vy, f.pr, f.c, f.rho, f.mass, self.nb)
        pairs.pressure_viscosity(f.n_owned, f.x, f.y, f.vx, f.vy, f.rho, f.pr, f.c, self.nb, ctx.order,
                                 g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny, ctx.cell_start,
                                 p.h, p.kernel, p.support, v.alpha, v.beta,
                                 f.drho, f.ax, f.ay, f.mu_max)

    def dt_limit(self, ctx):
        return self.v.dt_limit(ctx)
