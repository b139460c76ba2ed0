"""Inflow by particle layers, with a controlled-velocity zone (docs/method.md section 5).

Rows of particles, ``n_layer = round(H_in / dx)`` of them, spaced dx in the
vertical from one dx above the bed, are injected at the inlet x_in with
hydrostatic density.  Row r moves at u_r: the inflow velocity
U = q / (n_layer dx) in every row (the paper's), or, with
``inflow.row_speeds_m_s``, a given velocity profile scaled to carry q
(sum_r u_r dx = q; for example the developed profile of a periodic reach of
the same channel, so that the water enters with the shear it will have and
the channel need not develop it from a plug).  Row r's k-th particle is due
at t_k = k dx / u_r and placed at x_in + u_r (t - t_k), so a row's particles
are exactly dx apart and the injected discharge is q (with
``time.defer_edits`` a particle is added at the first step that rebuilds
its lists after it is due, where it would have been by then).  Every rank follows
the same schedule; the rank owning x_in adds the particles.  Ids continue
after the initial particles: id = n_initial + k n_layer + r, whatever the
rank count.

Particles upstream of x_in + L_zone move at (u_r, 0): their velocity is set
after every Runge-Kutta stage.  L_zone is at least the kernel support (the
inlet buffer: the injected layers have no water upstream of them and would be
pushed back by the pressure deficit otherwise), and ``inflow.controlled_zone_dx``
dx when set (the paper's ~10 dx, needed in subcritical flow).

Beyond the paper:

- The subcritical inlet (``inflow.control = "subcritical"``).  In subcritical
  flow the upstream end may set q only; the depth comes from downstream.  The
  inlet then feeds the lowest n_active of its rows, all at U = q / (n_active dx),
  and n_active follows the depth of the water just downstream of the
  controlled zone (in [x_zone_end, x_zone_end + 2 support): d = count dx^2 /
  2 support, exact sums): one row more when d / dx exceeds n_active by more
  than HYSTERESIS, one fewer when it falls short by as much, never so few
  that U would pass physics.max_speed_m_s, never more than the rows below
  ``inflow.max_depth_m``.  It starts at ``inflow.depth_m``; an empty window
  leaves it as it is.  The rows' densities are hydrostatic below the fed
  depth, and the mass injected is summed as the particles go in.
- A hydrograph (``inflow.discharge_series = [[t, q], ...]``): q(t) linear
  between the rows and held beyond them, set at the start of every step by
  :meth:`Inflow.set_discharge`.  With the supercritical inlet the rows' speeds
  follow q and the depth stays; with the subcritical inlet the depth follows
  the water downstream.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from ..jit import pjit, prange
from ..kernels.integrate import tait_density
from ..params import SceneError, bounded, number_list, pair_table
from .base import Effect
from .outflow import zone_speeds
from .registry import register


def hydrograph(path, value):
    """``inflow.discharge_series`` as (t, q) arrays: two or more [t, q] rows,
    times rising, every q > 0; or SceneError."""
    key = "inflow.discharge_series"
    t, q = pair_table(path, key, value, ("t s", "q m^2/s"))
    if not np.all(np.diff(t) > 0):
        raise SceneError(path, key, f"the times must rise from row to row (got {list(t)})")
    if not np.all(q > 0):
        raise SceneError(path, key, f"every q must be > 0 (got {list(q)})")
    return t, q


@dataclass
class InflowParams:
    discharge_m2s: float = bounded(1.0, 0, open_lo=True)  # inflow: unit discharge q (m^2/s per metre of width)
    depth_m: float = bounded(0.5, 0, open_lo=True)  # inflow: depth of the injected layers (rounded to whole dx)
    x_m: float = 0.0                # inflow: x of the inlet (new layers start here)
    bed_y_m: float = 0.0            # inflow: y of the bed wall at the inlet
    controlled_zone_dx: float = bounded(10.0, 0)  # inflow: length of the controlled-velocity zone in dx (0: inlet buffer only)
    row_speeds_m_s: list = field(default_factory=list)  # inflow: a velocity profile, one speed per row from the bed up, scaled to carry the discharge ([]: uniform)
    control: str = "supercritical"  # inflow: "supercritical" (the paper's: depth and velocity set at the inlet) or "subcritical" (q only; the depth follows the water downstream, starting at depth_m)
    max_depth_m: float = bounded(0.0, 0, note=", 0 meaning up to the domain's top")  # inflow: the subcritical inlet's deepest feed
    discharge_series: list = field(default_factory=list)  # inflow: a hydrograph [[t s, q m^2/s], ...], times rising, q > 0, linear between rows (replaces discharge_m2s)


CONTROLS = ("supercritical", "subcritical")
HYSTERESIS = 0.6        # rows: how far the depth downstream must stray before the subcritical inlet follows


@pjit
def impose_velocity(n, x_zone_end, u_rows, first_id, ids, x, vx, vy):
    """Particles upstream of the zone's end move at their row's speed (the
    row from the id; particles older than the inflow's, at the rows' mean)."""
    n_layer = len(u_rows)
    mean = 0.0
    for r in range(n_layer):
        mean += u_rows[r]
    mean /= n_layer
    for i in prange(n):
        if x[i] < x_zone_end:
            k = ids[i] - first_id
            vx[i] = u_rows[k % n_layer] if k >= 0 else mean
            vy[i] = 0.0


@register
class Inflow(Effect):
    name = "inflow"
    Params = InflowParams
    # the schedule: row r's k-th particle is due at t_base[r] + (k - k_base[r]) dx / u[r]
    state_same = ("counts", "u_rows", "t_base_rows", "k_base_rows", "n_active", "mass_in")

    @classmethod
    def check(cls, scene, path):
        """The inlet's depth and profile, its place, and the speed it needs against physics.max_speed_m_s."""
        p, d, c = scene.particles, scene.domain, scene.inflow
        q_top = cls._check_control(scene, path)
        if c.depth_m < 0.5 * p.dx_m:
            raise SceneError(path, "inflow.depth_m", f"must be at least dx/2 = {p.dx_m / 2} (got {c.depth_m})")
        rows = max(1, int(round(c.depth_m / p.dx_m)))
        if c.row_speeds_m_s:
            speeds = number_list(path, "inflow.row_speeds_m_s", c.row_speeds_m_s, rows)
            if not all(v > 0 for v in speeds):
                raise SceneError(path, "inflow.row_speeds_m_s", f"every speed must be > 0 (got {c.row_speeds_m_s})")
            c.row_speeds_m_s = speeds
        if not d.x_min_m <= c.x_m < d.x_max_m:
            raise SceneError(path, "inflow.x_m", f"must lie in the [domain] box [{d.x_min_m}, {d.x_max_m})")
        if d.periodic_x:
            raise SceneError(path, "effects", "inflow needs a non-periodic domain (domain.periodic_x = false)")
        # what the inlet can deliver: rows of round(depth/dx) particles carrying q
        layers = rows
        shape = c.row_speeds_m_s or [1.0]
        u = q_top / (layers * p.dx_m) * max(shape) / (sum(shape) / len(shape))
        if u > scene.physics.max_speed_m_s:
            raise SceneError(path, "inflow.discharge_m2s",
                             f"q = {q_top} m^2/s through {layers} layers of dx = {p.dx_m} m "
                             f"(inflow.depth_m = {c.depth_m}) needs an inflow velocity of {u:.3g} m/s, above "
                             f"physics.max_speed_m_s = {scene.physics.max_speed_m_s} (which sets the sound speed); "
                             f"raise physics.max_speed_m_s to at least {u:.3g} or inflow.depth_m to at least "
                             f"{q_top / scene.physics.max_speed_m_s:.3g} m")
        full = (min(scene.outflow.x_m, d.x_max_m) - c.x_m) * c.depth_m / p.dx_m ** 2
        if not full <= 1e9:
            raise SceneError(path, "inflow.depth_m", f"the channel full at the inflow depth holds {full:.3g} particles "
                                                     f"(more than 1e9): shorten the channel or coarsen particles.dx_m")

    @classmethod
    def _check_control(cls, scene, path):
        """The inlet's control, the hydrograph, and the keys that go with
        them; the largest q the inlet will carry."""
        c = scene.inflow
        if c.control not in CONTROLS:
            raise SceneError(path, "inflow.control", f"unknown {c.control!r}; allowed: {', '.join(CONTROLS)}")
        q_top = c.discharge_m2s
        if c.discharge_series:
            t, q = hydrograph(path, c.discharge_series)
            c.discharge_m2s = float(np.interp(0.0, t, q))       # the q the inlet starts with
            q_top = float(q.max())
        if c.control == "subcritical":
            if c.row_speeds_m_s:
                raise SceneError(path, "inflow.row_speeds_m_s", "the subcritical inlet feeds its rows at one speed "
                                                                "(the depth it feeds changes): remove "
                                                                "row_speeds_m_s or set inflow.control = "
                                                                "'supercritical'")
            if c.max_depth_m and c.max_depth_m < c.depth_m:
                raise SceneError(path, "inflow.max_depth_m", f"must be at least inflow.depth_m = {c.depth_m:g} "
                                                             f"(got {c.max_depth_m:g})")
        elif c.max_depth_m:
            raise SceneError(path, "inflow.max_depth_m", "is read only by the subcritical inlet "
                                                         "(inflow.control = 'subcritical')")
        return q_top

    def __init__(self, scene):
        super().__init__(scene)
        c = scene.inflow
        dx = scene.particles.dx_m
        self.dx = dx
        self.subcritical = c.control == "subcritical"
        self.n_active = max(1, int(round(c.depth_m / dx)))      # rows fed now (all of them, supercritical)
        top = c.max_depth_m or scene.domain.y_max_m - c.bed_y_m - dx
        self.n_layer = max(self.n_active, int(math.floor(top / dx))) if self.subcritical else self.n_active
        shape = np.array(c.row_speeds_m_s, float) if c.row_speeds_m_s else np.ones(self.n_layer)
        self.u_rows = list(shape * c.discharge_m2s / (dx * shape[:self.n_active].sum()))
        self.series = hydrograph(scene.path, c.discharge_series) if c.discharge_series else None
        self.x_in = c.x_m
        self.x_zone_end = self.x_in + max(scene.support, c.controlled_zone_dx * dx)
        self.window = (self.x_zone_end, self.x_zone_end + 2 * scene.support)
        self.u_max = scene.physics.max_speed_m_s
        self.y = c.bed_y_m + dx * (np.arange(self.n_layer) + 1.0)
        self._set_densities()
        self.mass_in = 0.0          # mass injected so far (kg/m; summed as it goes in: subcritical)
        self.first_id = None        # set by the simulation: the number of initial particles
        self.counts = [0] * self.n_layer        # particles injected so far, per row (same on every rank)
        self.t_base_rows = [0.0] * self.n_layer
        self.k_base_rows = [0] * self.n_layer

    def _set_densities(self):
        """Hydrostatic densities and masses of the rows, below the surface of the rows fed."""
        sc, dx = self.scene, self.dx
        rho0, gamma, b = sc.particles.rho0_kg_m3, sc.physics.gamma, sc.tait_b
        surface = sc.inflow.bed_y_m + dx * (self.n_active + 0.5)
        g = abs(sc.physics.gravity_m_s2[1])
        self.rho = np.array([tait_density(rho0 * g * max(surface - y, 0.0), rho0, b, gamma) for y in self.y])
        self.mass = self.rho * dx * dx

    @property
    def u(self):
        """The mean inflow velocity q / (n_active dx)."""
        return float(np.mean(self.u_rows[:self.n_active]))

    @property
    def layers(self):
        """Particles injected in the bottom row (with a uniform inflow: the layers)."""
        return self.counts[0]

    def attach(self, sim):
        self.first_id = sim.n_global

    def discharge_m2s(self):
        return self.dx * float(np.sum(self.u_rows[:self.n_active]))

    def set_discharge(self, q, t):
        """Change the unit discharge to q from time t on (the same rows and
        profile shape: every u_r scaled by q / q_old).

        Each row's schedule is re-based so that its next particle is due when
        its last one, moving at the new speed through the controlled zone, is
        dx downstream of the inlet: rows stay exactly dx apart across the
        change.  Call it between steps, with t the stepper's time, on every rank.
        """
        self._retime([u * q / self.discharge_m2s() for u in self.u_rows], self.n_active, t)

    def _retime(self, u_new, n_active, t):
        """Rows at the speeds ``u_new`` with the lowest ``n_active`` fed, from
        time t: rows fed before and after are re-based as in set_discharge, a
        row fed anew has its first particle due now."""
        for r in range(self.n_layer):
            if r < min(n_active, self.n_active) and self.counts[r] > 0:
                last_x = self._x(r, self.counts[r] - 1, t)
                self.t_base_rows[r] = t + max(0.0, self.x_in + self.dx - last_x) / u_new[r]
            elif r < n_active:
                self.t_base_rows[r] = t
            self.k_base_rows[r] = self.counts[r]
            self.u_rows[r] = u_new[r]
        if n_active != self.n_active:
            self.n_active = n_active
            self._set_densities()

    def _follow(self, stepper):
        """The subcritical inlet: feed the depth held just downstream of the
        controlled zone (module docstring), at the speed that carries q."""
        f = stepper.fluid
        count = stepper.decomp.sum([zone_speeds(f.n_owned, *self.window, f.x, f.vx)[0]])[0]
        if count == 0:
            return
        rows = count * self.dx / (self.window[1] - self.window[0])      # the depth there, in dx
        want = self.n_active + int(rows > self.n_active + HYSTERESIS) - int(rows < self.n_active - HYSTERESIS)
        q = self.discharge_m2s()
        want = int(min(max(want, 1, int(math.ceil(q / (self.u_max * self.dx) - 1e-9))), self.n_layer))
        if want != self.n_active:
            self._retime([q / (want * self.dx)] * self.n_layer, want, stepper.t)

    def _x(self, r, k, t):
        """Where row r's k-th particle is at time t."""
        u = self.u_rows[r]
        return self.x_in + u * (t - (self.t_base_rows[r] + (k - self.k_base_rows[r]) * (self.dx / u)))

    def _due(self, r, t):
        """How many particles of row r are due by time t (none more where it is not fed)."""
        if r >= self.n_active:
            return self.counts[r]
        if t <= 0 and self.counts[r] > 0:
            return self.counts[r]
        if t <= 0:
            return 1
        period = self.dx / self.u_rows[r]
        return self.k_base_rows[r] + int(math.floor((t - self.t_base_rows[r]) / period * (1 + 1e-12))) + 1

    def begin_step(self, stepper):
        t = stepper.t
        if self.series is not None:
            q = float(np.interp(t, *self.series))
            if q != self.discharge_m2s():
                self.set_discharge(q, t)
        if self.subcritical:
            self._follow(stepper)
        if not stepper.editing:        # time.defer_edits: the particles due wait for the next build
            return
        f, d = stepper.fluid, stepper.decomp
        due = [self._due(r, t) for r in range(self.n_layer)]
        mine = bool(d.owns(np.array([self.x_in]))[0])
        while any(self.counts[r] < due[r] for r in range(self.n_layer)):
            rows = [r for r in range(self.n_layer) if self.counts[r] < due[r]
                    and self.counts[r] == min(self.counts[q] for q in range(self.n_layer) if self.counts[q] < due[q])]
            if mine:
                k = np.array([self.counts[r] for r in rows], np.int64)
                idx = np.array(rows, np.int64)
                x = np.array([self._x(r, self.counts[r], t) for r in rows])
                u = np.array([self.u_rows[r] for r in rows])
                f.append_owned([x, self.y[idx].copy(), u, np.zeros(len(rows)), self.rho[idx].copy(),
                                self.mass[idx].copy()], self.first_id + k * self.n_layer + idx)
            for r in rows:
                self.counts[r] += 1
                self.mass_in += float(self.mass[r])

    def constrain(self, ctx):
        f = ctx.fluid
        impose_velocity(f.n_owned, self.x_zone_end, np.array(self.u_rows), self.first_id, f.id, f.x, f.vx, f.vy)

    def counters(self):
        mass = self.mass_in if self.subcritical else float(sum(c * m for c, m in zip(self.counts, self.mass)))
        out = {"injected": int(sum(self.counts)), "injected_mass_kg": mass}
        if self.subcritical or self.series is not None:
            out.update(inlet_q_m2s=self.discharge_m2s(), inlet_rows=self.n_active)
        return out

    def set_state(self, same, summed):
        if "layers" in same:           # a checkpoint of the uniform schedule, before the rows had their own
            n = self.n_layer
            same = dict(counts=[int(same["layers"])] * n, u_rows=[float(same["u"])] * n,
                        t_base_rows=[float(same["t_base"])] * n, k_base_rows=[int(same["k_base"])] * n)
        same.setdefault("n_active", self.n_active)      # a checkpoint from before the subcritical inlet
        same.setdefault("mass_in", self.mass_in)
        super().set_state(same, summed)
        if self.subcritical:
            self._set_densities()
