"""Shared monitor for the hard-case stability tests (tests/stability/).

``Monitor`` advances a one-rank Simulation in short intervals and, after each
one, records what a stable run must keep:

* every field (x, y, vx, vy, rho) finite;
* no particle beyond a wall (``mpisph.geometry.crossed_walls``);
* max |rho/rho0 - 1|;
* the kinetic energy against the energy available to it.

The energy budget.  Pressure and artificial viscosity are internal pair forces;
gravity, the Lennard-Jones walls (a sum of central pair potentials) and the
Tait equation of state (an elastic energy) are conservative; artificial
viscosity and friction only dissipate.  So, per particle tracked from its
first sample (t = 0, or the sample after its injection),

    KE(t) <= sum_i [KE_i,0 + U_LJ,i,0 + E_el,i,0 + m_i g.(r_i - r_i,0)] - U_LJ(t) - E_el(t)

with r_i unwrapped across a periodic boundary.  ``energy_available`` is the
right-hand side, plus the elastic energy that density resets (hydrostatic
re-initialisation, density filter) add, which the monitor counts by wrapping
their hooks; a stable integrator keeps KE / available below 1 (plus the
time-integration error, a few per cent: the tests allow 1.1).  U_LJ is the E6
potential d0 ((r0/r)^2 - 1)^2 / 4 per unit mass and per wall particle within
r0 (continued linearly below r_floor, where the force is held constant),
E_el the Tait energy per unit mass int_{rho0}^{rho} p / rho'^2 drho'.
"""
import math

import numpy as np

from mpisph.geometry import crossed_walls


def tait_energy(rho, rho0, b, gamma):
    """Elastic energy per unit mass of E3, zero at rho0."""
    return b * ((rho ** (gamma - 1) / rho0 ** gamma - 1.0 / rho0) / (gamma - 1) + 1.0 / rho - 1.0 / rho0)


def lj_potential(x, y, wx, wy, r0, d0, r_floor):
    """E6 potential energy per unit mass of each fluid particle (sum over wall particles within r0)."""
    out = np.zeros(len(x))
    f_floor = d0 * ((r0 / r_floor) ** 4 - (r0 / r_floor) ** 2) / r_floor
    u_floor = d0 * ((r0 / r_floor) ** 2 - 1) ** 2 / 4
    for k in range(0, len(x), 256):
        dx = x[k:k + 256, None] - wx[None, :]
        dy = y[k:k + 256, None] - wy[None, :]
        r = np.hypot(dx, dy)
        q2 = (r0 / np.maximum(r, r_floor)) ** 2
        u = np.where(r < r_floor, u_floor + f_floor * (r_floor - r), d0 * (q2 - 1) ** 2 / 4)
        out[k:k + 256] = np.where(r < r0, u, 0.0).sum(axis=1)
    return out


class Monitor:
    """Samples a one-rank Simulation; ``rows`` holds one dict per sample."""

    def __init__(self, sim):
        self.sim = sim
        sc = sim.scene
        self.scene = sc
        self.rho0 = sc.particles.rho0_kg_m3
        self.gamma = sc.physics.gamma
        self.b = self.rho0 * sc.c_s ** 2 / self.gamma
        self.g = np.array(sc.physics.gravity_m_s2, float)
        self.segments = sc.walls.segments
        self.lj = "lennard_jones_walls" in sc.effects
        w = sim.walls_global
        self.wx, self.wy = np.asarray(w.x), np.asarray(w.y)
        self.r0, self.d0 = sc.r0, sc.walls.d0_m2_s2
        self.r_floor = sc.walls.r_floor_over_r0 * self.r0
        self.period = sc.domain.x_max_m - sc.domain.x_min_m if sc.domain.periodic_x else None
        self.e0 = {}          # id -> energy available at its first sample (KE + U_LJ + E_el), J
        self.pos0 = {}        # id -> (x, y) at its first sample (unwrapped frame)
        self.xu = {}          # id -> (unwrapped x, last raw x)
        self.rows = []
        # density resets (hydrostatic re-initialisation, density filter) are not
        # conservative: they change the elastic energy without any work done.
        # Wrap their hooks to count that energy as an external source.
        self.reset_energy = 0.0
        st = sim.stepper
        st.owned_hooks = [self._counting(h) if h.__self__.name in ("hydrostatic_reinit", "density_filter") else h
                          for h in st.owned_hooks]
        self.sample()

    def _counting(self, hook):
        def wrapped(stepper):
            f = stepper.fluid
            n = f.n_owned
            before = float((f.mass[:n] * tait_energy(f.rho[:n], self.rho0, self.b, self.gamma)).sum())
            hook(stepper)
            after = float((f.mass[:n] * tait_energy(f.rho[:n], self.rho0, self.b, self.gamma)).sum())
            self.reset_energy += after - before
        wrapped.__self__ = hook.__self__      # the stepper's timers name the hook by its effect
        return wrapped

    def state(self):
        f = self.sim.fluid
        n = f.n_owned
        return {k: getattr(f, k)[:n].copy() for k in ("x", "y", "vx", "vy", "rho", "mass", "id")}

    def sample(self):
        s = self.state()
        x, y, vx, vy, rho, m, ids = (s[k] for k in ("x", "y", "vx", "vy", "rho", "mass", "id"))
        finite = bool(np.all(np.isfinite(np.r_[x, y, vx, vy, rho])))
        ke_i = 0.5 * m * (vx ** 2 + vy ** 2)
        if finite:
            u_lj = m * lj_potential(x, y, self.wx, self.wy, self.r0, self.d0, self.r_floor) if self.lj else 0 * m
            e_el = m * tait_energy(rho, self.rho0, self.b, self.gamma)
        else:
            u_lj = e_el = np.full_like(m, np.nan)
        avail = 0.0
        for k, i in enumerate(ids.tolist()):
            xi = x[k]
            if i not in self.e0:
                self.e0[i] = ke_i[k] + u_lj[k] + e_el[k]
                self.pos0[i] = (xi, y[k])
                self.xu[i] = (xi, xi)
            elif self.period is not None:
                xu, last = self.xu[i]
                d = xi - last
                d -= self.period * round(d / self.period)
                self.xu[i] = (xu + d, xi)
            else:
                self.xu[i] = (xi, xi)
            x0, y0 = self.pos0[i]
            avail += self.e0[i] + m[k] * (self.g[0] * (self.xu[i][0] - x0) + self.g[1] * (y[k] - y0))
        avail -= float(u_lj.sum() + e_el.sum())
        avail += self.reset_energy
        row = dict(t=self.sim.stepper.t, n=len(x), finite=finite,
                   crossed=len(crossed_walls(x, y, self.segments)) if finite else -1,
                   rho_dev=float(np.max(np.abs(rho / self.rho0 - 1))) if len(x) else 0.0,
                   ke=float(ke_i.sum()), available=avail, vmax=float(np.sqrt((vx ** 2 + vy ** 2).max())) if len(x) else 0.0)
        self.rows.append(row)
        return row

    def run(self, t_end, interval, after=None):
        """Advance to t_end in steps of ``interval``, sampling after each; stop early on non-finite state."""
        st = self.sim.stepper
        while st.t < t_end * (1 - 1e-12):
            self.sim.run(t_end=min(t_end, st.t + interval), write=False)
            row = self.sample()
            if after is not None:
                after(self, row)
            if not row["finite"]:
                break
        return self.rows

    # ------------------------------------------------------------ summaries
    def max_rho_dev(self):
        return max(r["rho_dev"] for r in self.rows)

    def max_ke_ratio(self, floor=0.0):
        """max over samples after the first of KE / max(available, floor)."""
        rows = [r for r in self.rows[1:] if r["ke"] > 0]
        return max(r["ke"] / max(r["available"], floor) for r in rows) if rows else 0.0

    def assert_stable(self, t_end, rho_bound, ke_margin=1.1, ke_floor=1e-9, check_ke=True):
        """The four checks of every hard case, over every sample, and that t_end was reached."""
        for r in self.rows:
            assert r["finite"], f"non-finite field at t = {r['t']:.4g}"
            assert r["crossed"] == 0, f"{r['crossed']} particle(s) beyond a wall at t = {r['t']:.4g}"
            assert r["rho_dev"] < rho_bound, f"|rho/rho0 - 1| = {r['rho_dev']:.4g} >= {rho_bound} at t = {r['t']:.4g}"
            bound = ke_margin * max(r["available"], ke_floor)
            assert not check_ke or r["ke"] <= bound, (f"KE {r['ke']:.6g} J > {ke_margin} x available {r['available']:.6g} J "
                                      f"at t = {r['t']:.4g}")
        assert self.sim.stepper.t == pytest_approx(t_end), (self.sim.stepper.t, t_end)


def pytest_approx(v):
    import pytest
    return pytest.approx(v, rel=1e-9, abs=1e-12)


def new_sim(scene):
    """A one-rank Simulation of ``scene`` (no output)."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = world()
    return Simulation(scene, SlabDecomposition.factory(comm), None, log=None)


def summary(mon, t0):
    """A one-line summary for the report (printed with pytest -s)."""
    import time
    return (f"t_end {mon.sim.stepper.t:.4g} s, steps {mon.sim.stepper.step_count}, n {mon.rows[-1]['n']}, "
            f"max|drho/rho0| {mon.max_rho_dev():.4g}, max KE/available {mon.max_ke_ratio():.4g}, "
            f"vmax {max(r['vmax'] for r in mon.rows):.4g}, wall {time.perf_counter() - t0:.1f} s")


G = 9.81
SQRT = math.sqrt
