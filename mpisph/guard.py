"""The blow-up guard: stop every rank, say where, keep the last good state.

Checked (scene ``[guard]``):

* every step, at the first Runge-Kutta stage: velocities and accelerations
  finite (Stepper.choose_dt; the dt reduction carries the verdict, so no
  extra collective);
* every step: dt above ``time.dt_min_s`` (Stepper._dt_floor);
* every ``guard.every_steps`` steps, after the step: positions, velocities
  and densities finite, |rho / rho0 - 1| <= ``guard.density_tolerance``,
  and no particle more than ``guard.wall_tolerance_dx`` dx beyond a wall
  segment (mpisph.geometry.crossed_walls).

When a check fails on any rank, every rank learns it in the same collective,
rank 0 gathers the failures (particle id, position, velocity, density, the
step, and each effect's contribution to that particle's acceleration at its
last evaluation, so the effect that drove it is named), the last state that
passed a check is written to ``RUN/blowup_last_good.h5`` (same layout as a
checkpoint), and :class:`BlowUp` is raised on every rank; the CLI prints the
message and exits 1.
"""
import math

import numpy as np

from .checkpoint import FIELDS as KEPT, write_arrays     # the last good state: a checkpoint's fields
from .geometry import crossed_walls
from .jit import jit

FINITE, DENSITY, WALL, ACCEL, DT = 1, 2, 3, 4, 5
WHAT = {FINITE: "non-finite position, velocity or density", DENSITY: "density out of bounds",
        WALL: "particle beyond a wall", ACCEL: "non-finite velocity or acceleration",
        DT: "the particle that sets dt"}


class BlowUp(RuntimeError):
    """The run became unstable; the message says where."""


@jit
def first_bad(n, x, y, vx, vy, rho, rho_lo, rho_hi):
    """(index, code) of the first owned particle that fails a check, or (-1, 0)."""
    for i in range(n):
        if not (np.isfinite(x[i]) and np.isfinite(y[i]) and np.isfinite(vx[i]) and np.isfinite(vy[i])
                and np.isfinite(rho[i])):
            return i, FINITE
        if rho[i] < rho_lo or rho[i] > rho_hi:
            return i, DENSITY
    return -1, 0


def contributions(stepper, k):
    """Each rate effect's (ax, ay) on owned particle k, evaluated for the
    current positions (the rate arrays are restored after).

    The particles are binned and the neighbour lists built again first: the
    step's lists belong to its start, or to none before the first step (a
    failure found by the check at step 0), and the pair loops index through
    them -- with stale or empty lists they read past their arrays (a
    segfault, measured with a particle started behind the bed)."""
    f, ctx = stepper.fluid, stepper.ctx
    n = f.n_owned
    stepper.build_lists()
    saved = [a[:n].copy() for a in (f.ax, f.ay, f.drho)]
    out = []
    for name, evaluate in stepper.effect_evaluations():
        f.ax[:n] = 0.0
        f.ay[:n] = 0.0
        f.drho[:n] = 0.0
        try:
            evaluate()
            out.append((name, float(f.ax[k]), float(f.ay[k])))
        except Exception as exc:        # a diagnosis must not hide the failure it explains
            out.append((name, math.nan, repr(exc)))
    for a, s in zip((f.ax, f.ay, f.drho), saved):
        a[:n] = s
    return out


class Guard:
    def __init__(self, sim):
        sc = sim.scene
        g = sc.guard
        self.sim = sim
        self.every = g.every_steps
        rho0 = sc.particles.rho0_kg_m3
        self.rho_lo, self.rho_hi = rho0 * (1 - g.density_tolerance), rho0 * (1 + g.density_tolerance)
        self.wall_tol = g.wall_tolerance_dx * sc.particles.dx_m
        self.segments = sc.walls.segments
        self.good = None           # (t, step, n) of the last state that passed; its rows in _buf
        self._buf = {}

    def local_failure(self):
        """(code, index) of this rank's first failing particle, or None."""
        f = self.sim.fluid
        n = f.n_owned
        k, code = first_bad(n, f.x, f.y, f.vx, f.vy, f.rho, self.rho_lo, self.rho_hi)
        if k >= 0:
            return code, k
        if self.segments and self.wall_tol >= 0:
            bad = crossed_walls(f.x[:n], f.y[:n], self.segments, tol=self.wall_tol)
            if len(bad):
                return WALL, int(bad[0])
        return None

    def check(self, force=False):
        """After a step (every ``every`` steps, or ``force``): collective."""
        st = self.sim.stepper
        if not force and (self.every <= 0 or st.step_count % self.every):
            return
        fail = self.local_failure()
        if self.sim.decomp.max(1.0 if fail else 0.0) > 0:
            self.stop(fail)
        f = self.sim.fluid
        n = f.n_owned
        if not self._buf or len(self._buf["x"]) < n:          # grown, not reallocated per check
            self._buf = {k: np.empty(max(n, 16) * 3 // 2, getattr(f, k).dtype) for k in KEPT}
        for k in KEPT:
            self._buf[k][:n] = getattr(f, k)[:n]
        self.good = (st.t, st.step_count, n)

    def stop(self, fail, reason=None):
        """Every rank: gather the failures, write the last good state, raise BlowUp."""
        sim, d, st, f = self.sim, self.sim.decomp, self.sim.stepper, self.sim.fluid
        report = None
        if fail:
            code, k = fail
            report = dict(rank=d.rank, what=WHAT[code], id=int(f.id[k]), x=float(f.x[k]), y=float(f.y[k]),
                          vx=float(f.vx[k]), vy=float(f.vy[k]), rho=float(f.rho[k]),
                          effects=contributions(st, k))
        reports = [r for r in d.gather(report) or [] if r]
        saved = self.write_last_good()
        msg = None
        if d.rank == 0:
            lines = [f"blow-up at step {st.step_count}, t = {st.t:.6g} s" + (f": {reason}" if reason else "") + ":"]
            for r in reports:
                lines.append(f"  {r['what']}: particle id {r['id']} (rank {r['rank']}) at ({r['x']:.6g}, {r['y']:.6g}) m, "
                             f"v = ({r['vx']:.4g}, {r['vy']:.4g}) m/s, rho = {r['rho']:.6g} kg/m^3")
                eff = [e for e in r["effects"] if isinstance(e[2], float)]
                if eff:
                    worst = max(eff, key=lambda e: (not math.isfinite(math.hypot(e[1], e[2])), abs(math.hypot(e[1], e[2]))))
                    parts = ", ".join(f"{name} ({ax:.3g}, {ay:.3g})" for name, ax, ay in eff)
                    lines.append(f"    acceleration by effect (m/s^2), last evaluation: {parts}; largest: {worst[0]}")
                for name, _, err in (e for e in r["effects"] if not isinstance(e[2], float)):
                    lines.append(f"    {name} could not be evaluated for the diagnosis: {err}")
            lines.append(f"  last good state (t = {saved[0]:.6g} s, step {saved[1]}) written to {saved[2]}"
                         if saved else "  no good state to write (no check had passed, or no run folder)")
            msg = "\n".join(lines)
        msg = d.bcast(msg)
        raise BlowUp(msg)

    def write_last_good(self):
        """The last good state as RUN/blowup_last_good.h5 (collective); (t, step, path) or None."""
        sim = self.sim
        if sim.folder is None or self.good is None:
            return None
        t, step, n = self.good
        path = sim.folder / "blowup_last_good.h5"
        write_arrays(path, sim.decomp, {k: self._buf[k][:n] for k in KEPT},
                     dict(t=t, step=step, scene_json=sim.scene.to_json()))
        return t, step, path
