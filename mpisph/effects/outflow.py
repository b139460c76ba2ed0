"""Outflow (METHOD.md section 5): particles past the downstream end are dropped.

A particle with x >= ``outflow.x_m`` is removed at the next reordering (the
start of the next step, before migration).  The effect counts what left, so
that injected = inside + left holds exactly.

The outflow buffer (``outflow.buffer_m`` > 0, beyond the paper): particles
in [x_m - buffer_m, x_m) keep the streamwise velocity and the density they
had at the start of the step, after every Runge-Kutta stage, and move along
the bed (vy = 0), so they glide out at the height, speed and density they
entered the buffer with (a frozen vy could carry one through the bed, whose
force the buffer no longer applies).  They stay the
neighbours of the water upstream, which then sees a whole kernel with the
pressure it had itself, not the free end that a dropped particle leaves: the
inlet's controlled zone does the same upstream (effects.inflow).  Without
it the end is a free boundary in the pressure field, and since the sound
speed is many times the flow speed its relief reaches upstream.  Forces
computed on buffer particles (the bed's among them) are not applied to them.
"""
from ..jit import pjit, prange
from .base import Effect


@pjit
def hold_buffer(n, x_start, x, vx, vy, rho, vx0, rho0):
    """Particles at x >= x_start get back their step-start vx and rho, and
    move along the bed (vy = 0)."""
    for i in prange(n):
        if x[i] >= x_start:
            vx[i] = vx0[i]
            vy[i] = 0.0
            rho[i] = rho0[i]


class Outflow(Effect):
    name = "outflow"
    writes = ("x", "vx", "vy", "rho")          # vx, vy, rho: the buffer's
    state_summed = ("left_local", "left_mass_local")

    def __init__(self, scene):
        super().__init__(scene)
        self.x_out = scene.outflow.x_m
        self.buffer = scene.outflow.buffer_m > 0
        self.x_buffer = self.x_out - scene.outflow.buffer_m
        self.left_local = 0
        self.left_mass_local = 0.0
        self.decomp = None

    def begin_step(self, stepper):
        f = stepper.fluid
        self.decomp = stepper.decomp
        n = f.n_owned
        gone = f.x[:n] >= self.x_out
        k = int(gone.sum())
        if k:
            self.left_local += k
            self.left_mass_local += float(f.mass[:n][gone].sum())
            f.keep_owned(~gone)

    def constrain(self, ctx):
        if not self.buffer:
            return
        f = ctx.fluid
        hold_buffer(f.n_owned, self.x_buffer, f.x, f.vx, f.vy, f.rho, f.vx0, f.rho_0)

    def counters(self):
        if self.decomp is None:
            return {"left": 0, "left_mass_kg": 0.0}
        s = self.decomp.sum([self.left_local, self.left_mass_local])
        return {"left": int(s[0]), "left_mass_kg": float(s[1])}
