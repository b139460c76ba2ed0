"""Outflow (docs/method.md section 5): particles past the downstream end are dropped.

A particle with x >= ``outflow.x_m`` is removed at the next reordering (the
start of the next step, before migration; with ``time.defer_edits``, of the
next step that rebuilds its lists).  The effect counts what left, so
that injected = inside + left holds exactly.

The outflow buffer (``outflow.buffer_m`` > 0, beyond the paper): the
particles in [x_m - buffer_m, x_m) move together along the bed (vy = 0) at
one speed, the mean streamwise speed at the start of the step of the water
just upstream, in [x_m - 2 buffer_m, x_m - buffer_m), and keep their
step-start density after every Runge-Kutta stage.  They stay the neighbours of the water upstream, which
then sees a whole kernel with the pressure it had itself, not the free end
that a dropped particle leaves: the inlet's controlled zone does the same
upstream (effects.inflow).  Without it the end is a free boundary in the
pressure field, and since the sound speed is many times the flow speed its
relief reaches upstream.  One speed for all, not each particle's own: a
particle that entered slow would otherwise crawl through the buffer and the
water behind it would pile up (docs/log/channels.md).  The mean is of speeds
rounded to QUANTUM, summed as integers, so it is exact and the same on any
rank count.  Forces computed on buffer particles (the bed's among them) are
not applied to them.
"""
from dataclasses import dataclass

import numpy as np

from ..jit import jit, pjit, prange
from ..params import SceneError, bounded
from .base import Effect
from .registry import register

@dataclass
class OutflowParams:
    x_m: float = 1.0e30             # outflow: particles at x >= x_m leave the channel
    buffer_m: float = bounded(0.0, 0, note=", 0 meaning none")  # outflow: particles in [x_m - buffer_m, x_m) glide along the bed at the mean speed of the water just upstream, keeping their density


QUANTUM = 1e-6          # m/s: the buffer's speeds are summed in these units (exactly, as integers)


@jit
def zone_speeds(n, x_lo, x_hi, x, vx):
    """(count, sum of vx / QUANTUM rounded) of the particles in [x_lo, x_hi):
    integer-valued floats, so sums over ranks are exact in any order."""
    count = 0.0
    total = 0.0
    for i in range(n):
        if x_lo <= x[i] < x_hi:
            count += 1.0
            total += np.rint(vx[i] / QUANTUM)
    return count, total


@pjit
def hold_buffer(n, x_start, u, x, vx, vy, rho, vx_n, rho_n):
    """Particles at x >= x_start move at u along the bed (at their step-start
    vx where u is NaN: no water upstream yet) with their step-start rho."""
    for i in prange(n):
        if x[i] >= x_start:
            vx[i] = u if u == u else vx_n[i]
            vy[i] = 0.0
            rho[i] = rho_n[i]


@register
class Outflow(Effect):
    name = "outflow"
    Params = OutflowParams
    state_summed = ("left_local", "left_mass_local")

    @classmethod
    def check(cls, scene, path):
        """Downstream of the inlet, its buffer too, where the scene has one."""
        if "inflow" not in scene.effects:
            return
        c = scene.inflow
        if not scene.outflow.x_m > c.x_m:
            raise SceneError(path, "outflow.x_m", f"must lie downstream of inflow.x_m = {c.x_m} (got {scene.outflow.x_m})")
        if not scene.outflow.x_m - scene.outflow.buffer_m > c.x_m:
            raise SceneError(path, "outflow.buffer_m", f"the buffer [outflow.x_m - buffer_m, outflow.x_m) must lie "
                                                       f"downstream of inflow.x_m = {c.x_m} (got buffer_m = "
                                                       f"{scene.outflow.buffer_m} with x_m = {scene.outflow.x_m})")

    def __init__(self, scene):
        super().__init__(scene)
        self.x_out = scene.outflow.x_m
        self.buffer = scene.outflow.buffer_m > 0
        self.x_buffer = self.x_out - scene.outflow.buffer_m
        self.u_buffer = float("nan")       # this step's buffer speed (m/s), set in begin_step (state: none,
                                           # since it is computed from the step-start particles)
        self.left_local = 0
        self.left_mass_local = 0.0
        self.decomp = None

    def begin_step(self, stepper):
        f = stepper.fluid
        self.decomp = stepper.decomp
        n = f.n_owned
        gone = f.x[:n] >= self.x_out
        k = int(gone.sum()) if stepper.editing else 0      # time.defer_edits: they leave at the next build
        if k:
            self.left_local += k
            self.left_mass_local += float(f.mass[:n][gone].sum())
            f.keep_owned(~gone)
        if self.buffer:
            zone = (2 * self.x_buffer - self.x_out, self.x_buffer)
            count, total = self.decomp.sum(list(zone_speeds(f.n_owned, *zone, f.x, f.vx)))
            self.u_buffer = total * QUANTUM / count if count > 0 else float("nan")

    def constrain(self, ctx):
        if not self.buffer:
            return
        f = ctx.fluid
        hold_buffer(f.n_owned, self.x_buffer, self.u_buffer, f.x, f.vx, f.vy, f.rho, f.vx_n, f.rho_n)

    def counters(self):
        if self.decomp is None:
            return {"left": 0, "left_mass_kg": 0.0}
        s = self.decomp.sum([self.left_local, self.left_mass_local])
        return {"left": int(s[0]), "left_mass_kg": float(s[1])}
