"""Effects that share one loop, when a scene has both (not effects a scene names).

:func:`mpisph.effects.build` puts a fused effect in place of its parts (at
the first one's position), so that their common work is done once:

* :class:`PressureViscosity`: pressure and artificial viscosity in one pair
  loop (kernels.pairs.pressure_viscosity): the distance and kernel gradient
  of each pair computed once;
* :class:`WallForces`: the Lennard-Jones walls and the friction wall in one
  pass over the fluid-wall pairs (kernels.walls.wall_forces).

Each part keeps its own parameters, state, tallies, counters and time-step
limit (``parts()``: what checkpoints and counters see); a scene with only
one of them runs that effect's own loop.
"""
import numpy as np

from ..kernels import integrate, pairs
from ..kernels import walls as kwalls
from .base import Effect


class Fused(Effect):
    def __init__(self, *parts):
        super().__init__(parts[0].scene)
        self._parts = parts
        self.name = "+".join(p.name for p in parts)
        self.reads = tuple(dict.fromkeys(f for p in parts for f in p.reads))
        self.reads_walls = any(p.reads_walls for p in parts)
        self.computes = tuple(dict.fromkeys(f for p in parts for f in p.computes))
        self.uses = tuple(dict.fromkeys(f for p in parts for f in p.uses))

    def parts(self):
        return self._parts

    def radius(self):
        return max(p.radius() for p in self._parts)

    def attach(self, sim):
        for p in self._parts:
            p.attach(sim)

    def counters(self):
        out = {}
        for p in self._parts:
            out.update(p.counters())
        return out


class PressureViscosity(Fused):
    def __init__(self, pressure, viscosity):
        super().__init__(pressure, viscosity)
        self.pressure, self.viscosity = pressure, viscosity
        # particles.pair_float: the float32 loop's constants, rounded once (None: float64), and its
        # packed rows (kernels.pairs.pack32), filled by particle_pass for the rows it passes over
        self.k32 = None
        self.packed = np.zeros((0, pairs.PACKED_COLUMNS), np.float32)
        if pressure.scene.particles.pair_float == "float32":
            self.k32 = pairs.float32_constants(pressure.h, pressure.kernel, pressure.support,
                                               viscosity.alpha, viscosity.beta)

    def particle_pass(self, ctx, lo, hi):
        f, p, v = ctx.fluid, self.pressure, self.viscosity
        integrate.tait_and_sound_speed(lo, hi, f.rho, p.rho0, p.b, p.gamma, p.gamma_int, v.c_s, v.c_exp,
                                       v.c_exp_int, f.p, f.pr, f.c)
        if self.k32 is not None:
            if len(self.packed) < f.capacity:          # rows already packed this stage are kept
                grown = np.zeros((f.capacity, pairs.PACKED_COLUMNS), np.float32)
                grown[:len(self.packed)] = self.packed
                self.packed = grown
            pairs.pack32(lo, hi, f.vx, f.vy, f.rho, f.pr, f.c, f.mass, self.packed)

    def pair_rates(self, ctx, particles):
        f, nb, p, v = ctx.fluid, ctx.lists, self.pressure, self.viscosity
        if self.k32 is not None:
            pairs.pressure_viscosity32(particles, len(particles), nb.nbr, nb.count, f.x, f.y, self.packed,
                                       self.k32, p.kernel, f.drho, f.ax, f.ay, f.mu_max, v.beta != 0.0)
            return
        pairs.pressure_viscosity(particles, len(particles), nb.nbr, nb.count, f.x, f.y, f.vx, f.vy, f.rho, f.pr,
                                 f.c, f.mass, p.h, p.kernel, p.support, v.alpha, v.beta,
                                 f.drho, f.ax, f.ay, f.mu_max, v.beta != 0.0)

    def dt_limit(self, ctx):
        return self.viscosity.dt_limit(ctx)


class WallForces(Fused):
    def __init__(self, lennard_jones, friction):
        super().__init__(lennard_jones, friction)
        self.lj, self.fr = lennard_jones, friction

    def rates(self, ctx):
        lj_x, lj_y, fr_x, fr_y, n = kwalls.wall_forces(*self.lj.wall_args(ctx), self.fr.c_rough, True, True,
                                                       self.fr.per_pair, ctx.fluid.ax, ctx.fluid.ay)
        self.lj.tally.add_stage(lj_x, lj_y)
        self.fr.tally.add_stage(fr_x, fr_y)
        self.fr.touching = n

    def end_step(self, stepper):
        self.lj.end_step(stepper)
        self.fr.end_step(stepper)
