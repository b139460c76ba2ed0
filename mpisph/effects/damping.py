"""Initial damping: a relaxation phase that removes the start-up transient.

With Lennard-Jones walls (E6) and the symmetric pressure term of E2, a
particle near a wall feels the kernel truncation as a pull of about
2 p / (rho sqrt(pi) h) towards the wall; the fluid first settles into the
Lennard-Jones layer, and in a closed tank that start-up compression rings
for tens of seconds (alpha = 0.01 damps acoustic modes only slowly).
This effect adds  a = -w(t) v / tau,  w(t) = 1 - t / t_d  for t < t_d and 0
after, so the fluid relaxes to its discrete equilibrium and then evolves
freely.  It is not part of the paper's method: a scene names it when it
starts from a state that is not in discrete equilibrium.
"""
from ..jit import pjit, prange
from .base import Effect
from .registry import register


@pjit
def add_damping(n, coef, vx, vy, ax, ay):
    for i in prange(n):
        ax[i] -= coef * vx[i]
        ay[i] -= coef * vy[i]


@register
class InitialDamping(Effect):
    name = "initial_damping"

    def __init__(self, scene):
        super().__init__(scene)
        self.t_d = scene.physics.damping_time_s
        self.tau = scene.physics.damping_tau_s

    def rates(self, ctx):
        w = 1.0 - ctx.t / self.t_d
        if w > 0.0:
            add_damping(ctx.fluid.n_owned, w / self.tau, ctx.fluid.vx, ctx.fluid.vy, ctx.fluid.ax, ctx.fluid.ay)
