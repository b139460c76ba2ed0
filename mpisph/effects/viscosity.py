"""Artificial viscosity: E4-E5 (Monaghan), the only turbulence model used."""
import numpy as np

from ..kernels import integrate, pairs
from ..kernels.vmath import whole_exponent
from .base import Effect
from .registry import register


@register
class ArtificialViscosity(Effect):
    name = "artificial_viscosity"
    computes = ("c",)           # the local sound speed (integrate.sound_speed)
    reads = ("x", "y", "vx", "vy", "rho", "mass")

    def __init__(self, scene):
        super().__init__(scene)
        self.kernel = scene.kernel_id
        self.h = scene.h
        self.support = scene.support
        ph = scene.physics
        self.alpha, self.beta, self.gamma = ph.alpha, ph.beta, ph.gamma
        self.c_s = scene.c_s
        self.rho0 = scene.particles.rho0_kg_m3
        self.coef = scene.time.viscous_coef
        self.c_exp = 0.5 * (self.gamma - 1.0)        # c = c_s (rho / rho0)^((gamma - 1) / 2)
        self.c_exp_int = whole_exponent(self.c_exp)

    def radius(self):
        return self.support

    def particle_pass(self, ctx, lo, hi):
        f = ctx.fluid
        integrate.sound_speed(lo, hi, f.rho, self.rho0, self.c_s, self.c_exp, self.c_exp_int, f.c)

    def pair_rates(self, ctx, particles):
        f, nb = ctx.fluid, ctx.lists
        pairs.artificial_viscosity(particles, len(particles), nb.nbr, nb.count, f.x, f.y, f.vx, f.vy, f.rho, f.c,
                                   f.mass, self.h, self.kernel, self.support, self.alpha, self.beta,
                                   f.ax, f.ay, f.mu_max)

    def dt_limit(self, ctx):
        # Monaghan's viscous condition: dt <= C h / (c_s + 0.6 (alpha c_s + beta mu_max))
        # (the fused loop writes mu_max only where beta, which weighs it, is not 0)
        n = ctx.fluid.n_owned
        mu = float(np.max(ctx.fluid.mu_max[:n])) if n and self.beta else 0.0
        return self.coef * self.h / (self.c_s + 0.6 * (self.alpha * self.c_s + self.beta * mu))
