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

The stage (``outflow.stage``, beyond the paper): a subcritical river takes its
water level from downstream, and a free end draws it down towards critical
depth.  With ``stage = "level"``, ``"normal"`` or ``"rating"`` the buffer holds
a water level Y: its particles keep the buffer's speed but take the
hydrostatic density of a column whose surface is at Y, rho = rho(rho0 g (Y - y))
by E3 (rho0 above Y).  The water upstream then sees downstream of it the
pressure of that column, not its own: a pressure (Dirichlet) outlet with the
speed extrapolated from upstream, as an imposed-level buffer zone is built.
Water still leaves at x_m and is counted; masses are not touched, so the
mass balance stays exact.  Y is ``outflow.level_m`` ("level"), or a function
of the discharge q arriving at the buffer, q = u d with d = count dx^2 / buffer_m
the depth of the water in the zone upstream of it: the table
``outflow.rating_curve`` of [q, level] rows, linear between rows and held at
its ends ("rating"), or ``outflow.bed_y_m`` plus Manning's normal depth
(q n / S0^(1/2))^(3/5) of the scene's walls.manning_n and slope ("normal").
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ..calibration import normal_depth
from ..jit import jit, pjit, prange
from ..kernels.integrate import tait_density
from ..params import SceneError, bounded, pair_table
from .base import Effect
from .registry import register

@dataclass
class OutflowParams:
    x_m: float = 1.0e30             # outflow: particles at x >= x_m leave the channel
    buffer_m: float = bounded(0.0, 0, note=", 0 meaning none")  # outflow: particles in [x_m - buffer_m, x_m) glide along the bed at the mean speed of the water just upstream, keeping their density
    stage: str = "free"             # outflow: "free" (a free overfall), or the buffer holds a water level: "level" (outflow.level_m), "normal" (the normal depth of walls.manning_n and the slope for the q arriving), "rating" (outflow.rating_curve)
    level_m: float = math.nan       # outflow: the water level y (m) the buffer holds, with stage = "level"
    bed_y_m: float = 0.0            # outflow: y of the bed at the outlet (stage = "normal"; the floor of every level)
    rating_curve: list = field(default_factory=list)  # outflow: [[q m^2/s, level y m], ...], q and level rising, with stage = "rating"


STAGES = ("free", "level", "normal", "rating")
# the stage's buffer lets water out at u (d / (Y - bed))^STAGE_GAIN, u and d the speed and depth of the water
# arriving: a gate that closes as the level falls below Y and opens as it rises, at rest where d = Y
STAGE_GAIN = 2.0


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
def hold_buffer(n, x_start, u, level, x, y, vx, vy, rho, vx_n, rho_n, rho0, g, b, gamma):
    """Particles at x >= x_start move at u along the bed (at their step-start
    vx where u is NaN: no water upstream yet) with their step-start rho, or
    where ``level`` is not NaN (a stage) with the hydrostatic density (E3) of
    a column whose surface is at ``level`` (rho0 above it)."""
    for i in prange(n):
        if x[i] >= x_start:
            vx[i] = u if u == u else vx_n[i]
            vy[i] = 0.0
            rho[i] = tait_density(rho0 * g * max(level - y[i], 0.0), rho0, b, gamma) if level == level else rho_n[i]


def rating_table(path, value, bed_y):
    """``outflow.rating_curve`` as (q, level) arrays: two or more [q, level]
    rows, q >= 0 and both rising, every level above the bed; or SceneError."""
    key = "outflow.rating_curve"
    q, level = pair_table(path, key, value, ("q m^2/s", "level m"))
    if q[0] < 0 or not (np.all(np.diff(q) > 0) and np.all(np.diff(level) > 0)):
        raise SceneError(path, key, f"q (>= 0) and the level must both rise from row to row: a rating curve is "
                                    f"monotone (got {value!r})")
    if level[0] <= bed_y:
        raise SceneError(path, key, f"every level must lie above the bed, outflow.bed_y_m = {bed_y:g} "
                                    f"(got {level[0]:g} at q = {q[0]:g})")
    return q, level


def bed_slope(scene):
    """S0 = tan(theta) of the scene's gravity (physics.gravity_m_s2 = g (sin, -cos))."""
    gx, gy = scene.physics.gravity_m_s2
    return gx / -gy


@register
class Outflow(Effect):
    name = "outflow"
    Params = OutflowParams
    state_summed = ("left_local", "left_mass_local")

    @classmethod
    def check(cls, scene, path):
        """Downstream of the inlet, its buffer too, where the scene has one;
        the stage and what it needs."""
        cls._check_stage(scene, path)
        if "inflow" not in scene.effects:
            return
        c = scene.inflow
        if not scene.outflow.x_m > c.x_m:
            raise SceneError(path, "outflow.x_m", f"must lie downstream of inflow.x_m = {c.x_m} (got {scene.outflow.x_m})")
        if not scene.outflow.x_m - scene.outflow.buffer_m > c.x_m:
            raise SceneError(path, "outflow.buffer_m", f"the buffer [outflow.x_m - buffer_m, outflow.x_m) must lie "
                                                       f"downstream of inflow.x_m = {c.x_m} (got buffer_m = "
                                                       f"{scene.outflow.buffer_m} with x_m = {scene.outflow.x_m})")

    @classmethod
    def _check_stage(cls, scene, path):
        o = scene.outflow
        if o.stage not in STAGES:
            raise SceneError(path, "outflow.stage", f"unknown {o.stage!r}; allowed: {', '.join(STAGES)}")
        if o.stage == "free":
            return
        if not o.buffer_m > 0:
            raise SceneError(path, "outflow.buffer_m", f"must be > 0 with outflow.stage = {o.stage!r}: the level "
                                                       f"is held in the buffer [x_m - buffer_m, x_m) (a kernel "
                                                       f"support or more, e.g. {2 * scene.support:.3g} m)")
        if o.stage == "level":
            if not o.level_m > o.bed_y_m:
                raise SceneError(path, "outflow.level_m", f"must be given, and above the bed outflow.bed_y_m = "
                                                          f"{o.bed_y_m:g}, with outflow.stage = 'level' (got "
                                                          f"{o.level_m:g})")
            if o.level_m > scene.domain.y_max_m:
                raise SceneError(path, "outflow.level_m", f"lies above domain.y_max_m = {scene.domain.y_max_m:g} "
                                                          f"(got {o.level_m:g})")
        elif o.stage == "rating":
            rating_table(path, o.rating_curve, o.bed_y_m)
        elif "manning_friction" not in scene.effects:
            raise SceneError(path, "outflow.stage", "'normal' takes the normal depth of walls.manning_n: add "
                                                    "'manning_friction' to effects, or give the level ('level') "
                                                    "or a rating curve ('rating')")
        elif not bed_slope(scene) > 0:
            raise SceneError(path, "outflow.stage", f"'normal' needs a bed sloping down the channel (S0 > 0; got "
                                                    f"S0 = {bed_slope(scene):g}): there is no normal depth on a "
                                                    f"flat or adverse bed; give the level or a rating curve")
        if o.stage != "rating" and o.rating_curve:
            raise SceneError(path, "outflow.rating_curve", f"is read only with outflow.stage = 'rating' (got stage "
                                                           f"= {o.stage!r})")

    def __init__(self, scene):
        super().__init__(scene)
        o = scene.outflow
        self.stage = o.stage
        if o.stage == "rating":
            self.rating = rating_table(scene.path, o.rating_curve, o.bed_y_m)
        self.rho0, self.tait = scene.particles.rho0_kg_m3, (scene.tait_b, scene.physics.gamma)
        self.g_normal = abs(scene.physics.gravity_m_s2[1])
        self.area = scene.particles.dx_m ** 2
        self.level = float("nan")          # this step's level (m; NaN: no stage), set in begin_step (state: none, as u_buffer)
        self.q_arriving = float("nan")     # and the discharge it was read for (m^2/s)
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
            if self.stage != "free":
                self.q_arriving = total * QUANTUM * self.area / (self.x_out - self.x_buffer)
                self.level = self.level_for(self.q_arriving)
                depth = count * self.area / (self.x_out - self.x_buffer)
                head = self.level - self.scene.outflow.bed_y_m
                if count > 0:
                    self.u_buffer = max(self.u_buffer, 0.0) * min(depth / head, 2.0) ** STAGE_GAIN

    def level_for(self, q):
        """The level Y the buffer holds for the discharge q arriving (module docstring)."""
        o = self.scene.outflow
        if self.stage == "level":
            return o.level_m
        if self.stage == "rating":
            return float(np.interp(q, *self.rating))
        return o.bed_y_m + normal_depth(max(q, 0.0), self.scene.walls.manning_n, bed_slope(self.scene))     # E8

    def constrain(self, ctx):
        if not self.buffer:
            return
        f = ctx.fluid
        hold_buffer(f.n_owned, self.x_buffer, self.u_buffer, self.level, f.x, f.y, f.vx, f.vy, f.rho, f.vx_n,
                    f.rho_n, self.rho0, self.g_normal, *self.tait)

    def counters(self):
        stage = {} if self.stage == "free" else {"outlet_level_m": self.level, "outlet_q_m2s": self.q_arriving}
        if self.decomp is None:
            return {"left": 0, "left_mass_kg": 0.0, **stage}
        s = self.decomp.sum([self.left_local, self.left_mass_local])
        return {"left": int(s[0]), "left_mass_kg": float(s[1]), **stage}
