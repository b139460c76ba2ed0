"""Set up a scene and run it: particles, decomposition, effects, output, progress."""
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import effects as effects_mod
from . import geometry, recorders
from .kernels import integrate
from .particles import STATE_FIELDS, Fluid
from .step import Stepper

HALO_SKIN = 0.1   # halo width = (1 + HALO_SKIN) * largest interaction radius


REBALANCE_BY = ("count", "time")


def rebalance_setting():
    """``MPISPH_REBALANCE_BY``: what the slab bounds balance, ``count`` (the
    owned particles, the default: the bounds are the same in every run) or
    ``time`` (each rank's particles weighed by its measured cost per
    particle-step: a slower core gets fewer; for shared machines whose cores
    run at unequal speeds, docs/log/performance.md).  The sums do not depend
    on the bounds, so neither do the results."""
    by = os.environ.get("MPISPH_REBALANCE_BY", "count").strip().lower() or "count"
    if by not in REBALANCE_BY:
        raise ValueError(f"environment variable MPISPH_REBALANCE_BY={by!r}: allowed values are "
                         f"{', '.join(REBALANCE_BY)}")
    return by


class Simulation:
    """One run of a scene on the ranks of ``decomp``'s communicator."""

    def __init__(self, scene, decomp_factory, folder=None, log=sys.stdout, fuse=True):
        self.scene = scene
        self.log = log
        # fuse: pressure and artificial viscosity in one pair loop (effects.fused)
        self.effects = effects_mod.build(scene, fuse=fuse)
        radius = max([e.radius() for e in self.effects] + [scene.h])
        dom = scene.domain
        length = dom.x_max_m - dom.x_min_m
        if dom.periodic_x:
            # the period must be a whole number of columns no narrower than the radius
            ncols = max(1, int(math.floor(length / radius * (1 + 1e-12))))
        else:
            ncols = max(1, int(math.ceil(length / radius * (1 - 1e-12))))
        cell = length / ncols if dom.periodic_x else radius
        self.decomp = decomp_factory(dom.x_min_m, cell, ncols, (1.0 + HALO_SKIN) * radius, dom.periodic_x)
        d = self.decomp
        self.walls_global = geometry.wall_particles(scene.walls.segments, scene.walls.dxc_m)
        self.fluid = self._initial_fluid()
        self.timers = {}
        self.stepper = Stepper(scene, self.effects, d, self.fluid, self.walls_global, self.timers)
        from .guard import Guard
        self.guard = Guard(self)
        self.stepper.on_blowup = self.guard.stop
        for e in self.effects:
            e.attach(self)
        self.folder = Path(folder) if folder else None
        self.diag_rows = []
        # dynamic load balance: every `rebalance_every` steps, move the bounds
        # when max/mean of the per-rank particle count passes the threshold
        # (checked when the stepper rebuilds its lists, see maybe_rebalance)
        self.rebalance_every = 50
        # MPISPH_REBALANCE_THRESHOLD: for measuring what the threshold costs (the sums do not depend on it)
        self.rebalance_threshold = float(os.environ.get("MPISPH_REBALANCE_THRESHOLD", "1.2"))
        self.rebalance_by = rebalance_setting()
        self._work_mark = (time.perf_counter(), d.reduce_s, 0)     # (wall, time in reductions, step) at the last check
        self.rebalances = 0
        self._balanced_at = 0        # step of the last check
        self.stepper.before_build.append(self.maybe_rebalance)
        self._recorders = None       # snapshots, profiles, probes (mpisph.recorders), opened by run()
        self._resume = None          # the recorders' positions from a checkpoint (restore)
        ck = scene.checkpoint
        self.checkpoint_every_s = ck.interval_s
        self.checkpoint_every_wall_s = ck.wall_interval_s
        self.checkpoint_every_steps = 0
        self.stop_after_steps = None   # stop (with a checkpoint) after this many steps of this run() call
        self.stop_requested = False    # set by a signal handler: checkpoint and stop at the next step
        self.stopped = None            # why run() stopped early: "steps" or "signal"
        self.last_checkpoint = None
        self._ck_step = None           # the step of the newest checkpoint written or restored
        self._n_checkpoints = 0
        # tests: MPISPH_TEST_NAN=STEP:RANK makes the first owned particle's vx NaN on RANK after STEP
        self._test_nan = tuple(int(v) for v in os.environ.get("MPISPH_TEST_NAN", "").split(":") if v) or None

    def _initial_fluid(self):
        """This rank's part of the initial lattice: the slab bounds from the
        lattice's particles per column (none built), the lattice columns in
        the slab, cleared from the walls' E6 layer, then migrated to the
        owners of their cleared positions (a move of at most r0)."""
        sc, d = self.scene, self.decomp
        p, ph = sc.particles, sc.physics
        counts = geometry.lattice_column_counts(sc.fluid, p.dx_m, d.x0, d.cell_size, d.ncols)
        self.n_global = int(counts.sum())
        d.balance(counts)
        lo = -math.inf if d.rank == 0 else d.x_lo          # the end slabs own what lies beyond the ends
        hi = math.inf if d.rank == d.size - 1 else d.x_hi
        init = geometry.fluid_blocks(sc.fluid, p.dx_m, p.rho0_kg_m3, sc.tait_b, ph.gamma, ph.gravity_m_s2, lo, hi)
        moved, largest = geometry.clear_wall_layer(init["x"], init["y"], self.walls_global, sc.walls.segments,
                                                   sc.walls.start_gap_over_r0 * sc.r0, sc.r0)
        self.moved_from_walls = (int(d.sum([moved])[0]), d.max(largest))
        if self.moved_from_walls[0] and self.log and d.rank == 0:
            self.log.write(f"[mpisph] moved {self.moved_from_walls[0]} fluid particle(s) that started closer than "
                           f"{sc.walls.start_gap_over_r0:g} r0 to a wall out to that distance (largest move "
                           f"{self.moved_from_walls[1]:.3g} m; walls.start_gap_over_r0, 0 = off)\n")
        fluid = Fluid(int(len(init["x"]) * 1.5) + 64)
        fluid.set_owned(init)
        d.migrate(fluid, STATE_FIELDS)
        return fluid

    # ------------------------------------------------------------ checkpoints
    def output_state(self):
        """Where the recorders are (for a checkpoint): mpisph.recorders.output_state."""
        return recorders.output_state(self._recorders)

    def restore(self, path):
        """Continue from a checkpoint file: particles, time, step, effects, writers.

        The slab bounds are recomputed for this run's rank count from the
        particles' histogram (as at the start of a run), and each rank reads
        only its slab's rows (checkpoint.read_slab)."""
        from . import checkpoint
        d, st = self.decomp, self.stepper
        meta, data = checkpoint.read_slab(path, d)
        self.fluid.set_owned(data)
        st.set_bounds()
        st.t, st.step_count, st.dt = float(meta["t"]), int(meta["step"]), float(meta["dt"])
        self.rebalances = int(meta["rebalances"])
        for e in self.parts():
            summed = meta["effects_summed"].get(e.name, {})
            if d.rank != 0:
                summed = {k: ([0.0] * len(v) if isinstance(v, list) else 0) for k, v in summed.items()}
            e.set_state(meta["effects_same"].get(e.name, {}), summed)
        self._resume = meta["output"]
        self._ck_step = st.step_count
        return meta

    def _checkpoint(self):
        from . import checkpoint
        # tests: MPISPH_TEST_CRASH_IN_CHECKPOINT=k fails the k-th checkpoint write mid-file
        self._n_checkpoints += 1
        crash = os.environ.get("MPISPH_TEST_CRASH_IN_CHECKPOINT", "") == str(self._n_checkpoints)
        self.last_checkpoint = checkpoint.write(self, self.folder, crash_for_test=crash)
        self._ck_step = self.stepper.step_count
        self.stepper.force_rebuild()          # as a restart from this file will
        if self.decomp.rank == 0 and self.log:
            self.log.write(f"[mpisph] checkpoint {self.last_checkpoint.name} at t = {self.stepper.t:.6g} s\n")
            self.log.flush()

    def maybe_rebalance(self):
        """Move the slab bounds if the load is out of balance (with hysteresis).

        The load is the owned particle count, which is the same in every run
        of a scene, so the bounds (and the halo choice) are reproducible.
        Called by the stepper before it builds its halo and lists (a step
        that rebuilds whatever the rank count), at most once in
        ``rebalance_every`` steps: the lists are then rebuilt at the same
        steps on 1 and N ranks, so the sums keep their order.
        """
        from decomposition import slabs
        d, st = self.decomp, self.stepper
        if d.size == 1 or self.rebalance_every <= 0 or st.step_count - self._balanced_at < self.rebalance_every:
            return False
        self._balanced_at = st.step_count
        weights = d.column_counts(self.fluid.x[:self.fluid.n_owned])
        costs = (slabs.relative_costs(d.loads(self._cost_per_particle_step()), slabs.slab_loads(weights, d.edges))
                 if self.rebalance_by == "time" else None)
        new_edges = slabs.balanced_edges(weights, d.size, d.min_cols, costs)
        if not slabs.should_rebalance(weights, d.edges, new_edges, self.rebalance_threshold, costs=costs):
            return False
        d.set_edges(new_edges)
        d.redistribute(self.fluid, STATE_FIELDS)
        st.set_bounds()
        self.rebalances += 1
        return True

    def _cost_per_particle_step(self):
        """This rank's wall seconds per owned particle-step since the last
        check, less the time it spent inside the reductions waiting for the
        others (MPISPH_REBALANCE_BY=time); 0 without particles."""
        now, waited, step = time.perf_counter(), self.decomp.reduce_s, self.stepper.step_count
        t0, w0, k0 = self._work_mark
        self._work_mark = (now, waited, step)
        n = self.fluid.n_owned * max(1, step - k0)
        return max(0.0, (now - t0) - (waited - w0)) / n if n else 0.0

    # ------------------------------------------------------------ diagnostics
    def diagnostics(self):
        f = self.fluid
        m, px, py, ke, vmax, rmin, rmax, bad = integrate.diagnostics(f.n_owned, f.x, f.y, f.vx, f.vy, f.rho, f.mass)
        d = self.decomp
        s = d.sum([f.n_owned, m, px, py, ke, bad])
        return dict(t=self.stepper.t, step=self.stepper.step_count, dt=self.stepper.dt, n=int(s[0]), mass=s[1],
                    px=s[2], py=s[3], ke=s[4], vmax=d.max(vmax), rho_min=d.min(rmin), rho_max=d.max(rmax),
                    nonfinite=int(s[5]), **self.counters())

    def gather_state(self):
        """All particles on rank 0, sorted by id (tests, small runs); None elsewhere."""
        f, d = self.fluid, self.decomp
        n = f.n_owned
        cols = np.stack([f.x[:n], f.y[:n], f.vx[:n], f.vy[:n], f.rho[:n], f.mass[:n], f.id[:n].astype(float)], 1)
        allrows = d.gatherv(cols) if d.size > 1 else cols
        if allrows is None:
            return None
        allrows = allrows[np.argsort(allrows[:, 6], kind="stable")]
        names = ("x", "y", "vx", "vy", "rho", "mass", "id")
        out = {k: allrows[:, i] for i, k in enumerate(names)}
        out["id"] = out["id"].astype(np.int64)
        return out

    # ---------------------------------------------------------------- running
    def run(self, t_end=None, max_steps=None, write=True):
        """Advance to t_end (default: the scene's); write snapshots and progress."""
        sc, st, d = self.scene, self.stepper, self.decomp
        whole = t_end is None          # the CLI's call: the final state is always written
        t_end = sc.time.end_s if t_end is None else t_end
        if write and self.folder is not None and self._recorders is None:
            # they live across calls, so that run(t1); run(t2) appends to one set of files
            self._recorders = recorders.open_recorders(self, self._resume)
        out = (self._recorders or []) if write else []
        checkpoints = write and self.folder is not None
        clock = self._start_clock(st)
        self.stopped = None
        self.diag_rows.append(self.diagnostics())
        self.guard.check(force=True)          # the starting state is the first good one
        while st.t < t_end * (1 - 1e-12) and (max_steps is None or st.step_count < max_steps):
            st.step(t_end)
            if self._test_nan and st.step_count == self._test_nan[0] and d.rank == self._test_nan[1] \
                    and self.fluid.n_owned:
                self.fluid.vx[0] = math.nan
            t0 = time.perf_counter()
            self.guard.check()
            t1 = time.perf_counter()
            clock["psteps"] += self.fluid.n_owned
            for r in out:
                if r.due(st.t):
                    r.write(st.t, st.step_count)
            now = time.perf_counter()
            self.timers["guard"] = self.timers.get("guard", 0.0) + (t1 - t0)
            self.timers["records"] = self.timers.get("records", 0.0) + (now - t1)
            # rank 0's clock decides (every 10 steps), so that all ranks enter
            # the collective diagnostics together
            tick = st.step_count % 10 == 0
            if tick and d.bcast(now - clock["printed"] >= sc.output.progress_interval_s):
                self.diag_rows.append(self.diagnostics())
                self._progress(now - clock["wall0"], st.step_count - clock["steps0"],
                               float(d.sum([clock["psteps"]])[0]), t_end)
                clock["printed"] = now
            if checkpoints and self._checkpoint_if_due(clock, tick, now):
                break
        self._finish(out[0] if out else None, whole, checkpoints, clock, t_end)
        return self.diag_rows[-1]

    def _start_clock(self, st):
        """This call's counters: wall clock, steps and particle-steps done, the
        last progress line and checkpoint, the next checkpoint by simulated time."""
        wall0 = time.perf_counter()
        self._t_run0 = st.t            # this call's start: the ETA counts its own progress only (a restart)
        self._builds_run0 = st.rebuilds
        return dict(wall0=wall0, printed=wall0, checkpointed=wall0, steps0=st.step_count, psteps=0.0,
                    next_ck=self._next_checkpoint_time(st.t))

    def _next_checkpoint_time(self, t):
        """The first multiple of checkpoint.interval_s after t: the same times
        in a run and in its restart, whose checkpoints (each forces a list
        rebuild, as a restart does) then fall at the same steps."""
        every = self.checkpoint_every_s
        if not every > 0:
            return math.inf
        return every * (math.floor(t / every * (1 + 1e-12)) + 1)

    def _checkpoint_if_due(self, clock, tick, now):
        """A checkpoint when one is due (simulated time, steps, wall clock, a
        signal, stop_after_steps); True when the run is to stop here."""
        st, d = self.stepper, self.decomp
        # a signal on any rank stops every rank at the same step
        stop = d.max(1.0 if self.stop_requested else 0.0) > 0
        by_steps = self.stop_after_steps is not None and st.step_count - clock["steps0"] >= self.stop_after_steps
        due = (stop or by_steps or st.t >= clock["next_ck"] * (1 - 1e-12)
               or (self.checkpoint_every_steps > 0 and st.step_count % self.checkpoint_every_steps == 0)
               or (tick and self.checkpoint_every_wall_s > 0
                   and d.bcast(now - clock["checkpointed"] >= self.checkpoint_every_wall_s)))
        if due and st.t < self.scene.time.end_s * (1 - 1e-12):
            self._checkpoint()
            clock["checkpointed"] = time.perf_counter()
            clock["next_ck"] = self._next_checkpoint_time(st.t)
        if stop or by_steps:
            self.stopped = "signal" if stop else "steps"
            return True
        return False

    def _finish(self, snapshots, whole, checkpoints, clock, t_end):
        """After the loop: the last diagnostics, the final snapshot and
        checkpoint of a whole run, and the run's totals."""
        st, sc, d = self.stepper, self.scene, self.decomp
        self.diag_rows.append(self.diagnostics())
        at_end = st.t >= sc.time.end_s * (1 - 1e-12)
        if snapshots is not None and not self.stopped and snapshots.last_time() < st.t and (whole or at_end):
            snapshots.write(st.t, st.step_count)                      # the final state
        if checkpoints and whole and not self.stopped and at_end and st.step_count != self._ck_step:
            # the end state, so that a run with a larger time.end_s goes on from here (its last
            # step was cut to land on end_s, which a run straight to the larger end_s would not do)
            self._checkpoint()
        self.wall_seconds = time.perf_counter() - clock["wall0"]
        self.particle_steps = float(d.sum([clock["psteps"]])[0])
        if d.rank == 0 and self.log:
            self._progress(self.wall_seconds, st.step_count - clock["steps0"], self.particle_steps, t_end,
                           final=True)

    def parts(self):
        """The named effects, fused ones as their parts (effects.fused)."""
        return [p for e in self.effects for p in e.parts()]

    def counters(self):
        """Global counters of the effects (injected, left, ...), and with an
        inlet or an outlet the fluid's mass (kg/m) for the balance (collective)."""
        out = {}
        for e in self.effects:
            out.update(e.counters())
        if "injected" in out or "left" in out:
            out["fluid_mass_kg"] = float(self.decomp.sum([float(self.fluid.mass[:self.fluid.n_owned].sum())])[0])
        return out

    def fluid_with_pressure(self):
        """Fluid with p filled in for the owned particles (for snapshots)."""
        f = self.fluid
        ph = self.scene.physics
        rho0 = self.scene.particles.rho0_kg_m3
        integrate.tait_pressure(f.n_owned, f.rho, rho0, self.scene.tait_b, ph.gamma, f.p)
        return f

    def _progress(self, wall, steps, psteps, t_end, final=False):
        if self.decomp.rank != 0 or not self.log:
            return
        st = self.stepper
        sps = steps / wall if wall > 0 else 0.0
        pps = psteps / wall if wall > 0 else 0.0
        rate = (st.t - self._t_run0) / wall if wall > 0 else 0.0      # simulated s per wall s, this call
        eta = (t_end - st.t) / rate if rate > 0 else math.inf
        word = "done" if final else "t"
        self.log.write(f"[mpisph] {word} {st.t:.4g}/{t_end:.4g} s  step {st.step_count}  dt {st.dt:.3e} s  "
                       f"{sps:.1f} steps/s  {pps / 1e6:.3f} M particle-steps/s  "
                       f"{'wall %.1f s' % wall if final else 'ETA %.0f s' % eta}\n")
        builds = st.rebuilds - self._builds_run0
        if final and steps:
            how = "kept while they hold, mpisph.step" if st.reuse else "rebuilt before every step: MPISPH_LIST_REUSE=0"
            self.log.write(f"[mpisph] halo and neighbour lists built {builds} times in {steps} steps ({how})\n")
        self.log.flush()
