"""Inflow by particle layers, with a controlled-velocity zone (METHOD.md section 5).

Layers of ``n_layer = round(H_in / dx)`` particles, spaced dx in the vertical
from one dx above the bed, are injected at the inlet x_in with the inflow
velocity U = q / (n_layer dx) and hydrostatic density.  Layer k is due at
t_k = k dx / U and is placed at x_in + U (t - t_k), so consecutive layers are
exactly dx apart and the injected discharge is q.  Every rank follows the same
schedule; the rank owning x_in adds the particles.  Ids continue after the
initial particles: id = n_initial + k n_layer + row, whatever the rank count.

Particles upstream of x_in + L_zone move at (U, 0): their velocity is set
after every Runge-Kutta stage.  L_zone is at least the kernel support (the
inlet buffer: the injected layers have no water upstream of them and would be
pushed back by the pressure deficit otherwise), and ``inflow.controlled_zone_dx``
dx when set (the paper's ~10 dx, needed in subcritical flow).
"""
import math

import numpy as np

from ..jit import pjit, prange
from ..kernels.integrate import tait_density
from ..kernels.smoothing import KERNELS, SUPPORT_OVER_H
from .base import Effect


@pjit
def impose_velocity(n, x_zone_end, u, x, vx, vy):
    for i in prange(n):
        if x[i] < x_zone_end:
            vx[i] = u
            vy[i] = 0.0


class Inflow(Effect):
    name = "inflow"
    writes = ("x", "y", "vx", "vy", "rho", "mass", "id")
    # the schedule: layer k is due at t_base + (k - k_base) dx / U; ids follow from k
    state_same = ("layers", "u", "period", "t_base", "k_base")

    def __init__(self, scene):
        super().__init__(scene)
        c = scene.inflow
        dx = scene.particles.dx_m
        self.dx = dx
        self.n_layer = max(1, int(round(c.depth_m / dx)))
        self.u = c.discharge_m2s / (self.n_layer * dx)
        self.period = dx / self.u
        self.x_in = c.x_m
        support = SUPPORT_OVER_H[KERNELS[scene.particles.kernel]] * scene.h
        self.x_zone_end = self.x_in + max(support, c.controlled_zone_dx * dx)
        rho0, gamma = scene.particles.rho0_kg_m3, scene.physics.gamma
        b = scene.tait_b
        self.y = c.bed_y_m + dx * (np.arange(self.n_layer) + 1.0)
        surface = c.bed_y_m + dx * (self.n_layer + 0.5)
        g = abs(scene.physics.gravity_m_s2[1])
        self.rho = np.array([tait_density(rho0 * g * (surface - y), rho0, b, gamma) for y in self.y])
        self.mass = self.rho * dx * dx
        self.first_id = None        # set by the simulation: the number of initial particles
        self.layers = 0             # layers injected so far (same on every rank)
        # the schedule: layer k is due at t_base + (k - k_base) period (set_discharge re-bases it)
        self.t_base = 0.0
        self.k_base = 0

    def attach(self, sim):
        self.first_id = sim.n_global

    def discharge_m2s(self):
        return self.n_layer * self.dx * self.u

    def set_discharge(self, q, t):
        """Change the unit discharge to q from time t on (same layer depth, so U = q / (n_layer dx)).

        The schedule is re-based so that the next layer is due when the last
        one injected, moving at the new U through the controlled zone, is dx
        downstream of the inlet: layers stay exactly dx apart across the change.
        Call it between steps, with t the stepper's time, on every rank.
        """
        last_k = self.layers - 1
        x_last = self.x_in + self.u * (t - (self.t_base + (last_k - self.k_base) * self.period))
        self.u = q / (self.n_layer * self.dx)
        self.period = self.dx / self.u
        self.t_base = t + max(0.0, self.x_in + self.dx - x_last) / self.u
        self.k_base = self.layers

    def begin_step(self, stepper):
        f, d = stepper.fluid, stepper.decomp
        t = stepper.t
        due = self.k_base + int(math.floor((t - self.t_base) / self.period * (1 + 1e-12))) + 1 \
            if t > 0 or self.layers == 0 else 0
        mine = bool(d.owns(np.array([self.x_in]))[0])
        while self.layers < due:
            k = self.layers
            if mine:
                x = self.x_in + self.u * (t - (self.t_base + (k - self.k_base) * self.period))
                ids = self.first_id + k * self.n_layer + np.arange(self.n_layer, dtype=np.int64)
                n = self.n_layer
                f.append_owned([np.full(n, x), self.y.copy(), np.full(n, self.u), np.zeros(n),
                                self.rho.copy(), self.mass.copy()], ids)
            self.layers += 1

    def constrain(self, ctx):
        f = ctx.fluid
        impose_velocity(f.n_owned, self.x_zone_end, self.u, f.x, f.vx, f.vy)

    def counters(self):
        return {"injected": self.layers * self.n_layer, "injected_mass_kg": self.layers * float(self.mass.sum())}
