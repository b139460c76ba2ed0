"""Pressure: E3 Tait equation of state, E1 continuity, pressure term of E2."""
from ..kernels import integrate, pairs
from ..kernels.vmath import whole_exponent
from .base import Effect
from .registry import register


@register
class Pressure(Effect):
    name = "pressure"
    computes = ("p", "pr")      # E3's pressure and p / rho^2 (integrate.tait_pressure_factor)
    reads = ("x", "y", "vx", "vy", "rho", "mass")

    def __init__(self, scene):
        super().__init__(scene)
        self.kernel = scene.kernel_id
        self.h = scene.h
        self.support = scene.support
        self.rho0 = scene.particles.rho0_kg_m3
        self.gamma = scene.physics.gamma
        self.b = scene.tait_b                  # E3: B = rho0 c_s^2 / gamma
        self.gamma_int = whole_exponent(self.gamma)

    def radius(self):
        return self.support

    def particle_pass(self, ctx, lo, hi):
        f = ctx.fluid
        # E3 on owned and halo particles: the halo carries rho, not p
        integrate.tait_pressure_factor(lo, hi, f.rho, self.rho0, self.b, self.gamma, self.gamma_int, f.p, f.pr)

    def pair_rates(self, ctx, particles):
        f, nb = ctx.fluid, ctx.lists
        pairs.continuity_pressure(particles, len(particles), nb.nbr, nb.count, f.x, f.y, f.vx, f.vy, f.pr, f.mass,
                                  self.h, self.kernel, self.support, f.drho, f.ax, f.ay)
