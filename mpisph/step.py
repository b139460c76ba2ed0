"""The time step: third-order TVD Runge-Kutta over the scene's effects.

Ties the layers together.  Before a step (``prepare``): migration, the
reordering by cell, the halo and the neighbour lists (mpisph.lists) -- or
nothing while the lists of an earlier step still hold (see *Keeping the
lists* below).  At every stage (``evaluate``): zero the rates, then the effects
that read neighbours (``particle_pass`` on each particle, ``pair_rates`` on
the pairs), then every other effect's ``rates``, each group in the scene's
order; after the first stage, the global dt from the Courant and force
conditions and the effects' own limits.  Nothing here branches on an
effect's name.

The halo overlaps with work: on more than one rank, at every stage but the
first after a build (which uses the values ``build_halo`` sent) the halo's
update is posted first, the pair sums of the interior particles (no halo
particle in their list) are computed while it travels, and those of the
boundary particles after it has arrived.  A particle's sums are the same
whichever group it falls in, so the results do not depend on the
decomposition.  One rank (whose halo is its own periodic images) sums all
its particles in one pass.

Keeping the lists: the halo and the lists are chosen with the interaction
radius plus a skin (the halo width minus the radius).  They hold as long as
no pair has closed by more than the skin since the build.  ``prepare``
bounds that from the particles' displacements since the build
(``neighbours.drift``): fluid pairs have closed by at most the diagonal of
the displacements' bounding box (a reach that moves as a whole closes none)
and fluid particles on the fixed walls by at most the largest displacement;
to each it adds the most particles can move in the coming step (their
speed times the Courant dt, plus the force condition's share).  The lists
are built again when either bound would pass the skin; when particles were
added, removed or reordered (inflow, outflow, a rebalance); when an
``owned_pass`` is due (the filter reads the cell order); after a
checkpoint; and at least every ``rebuild_every`` steps.  The rebalancer
runs only before a build (``before_build``).
Between builds nothing migrates and the local order stays fixed.  Every
condition is global and the same whatever the rank count, so the lists are
built at the same steps on 1 and N ranks and the sums keep their order.
With ``time.defer_edits`` (beyond the paper, off by default) the
begin-step hooks add and remove particles only at a step that builds for
one of the other reasons: the inflow's particles wait for it, those past
the outlet stay until it, so their edits force no build (what they cost:
docs/log/performance.md).  The decision is taken before the hooks run, and
is as global as the others.
``MPISPH_LIST_REUSE=0`` rebuilds before every step (for measuring it); the
results then differ in the last bits, as the rows' order follows the cells
of the build.
"""
import os
import math
import time

import numpy as np

from . import guard
from .effects.base import Effect
from .kernels import grid as kgrid
from .kernels import integrate
from .kernels import neighbours
from .lists import NeighbourLists
from .particles import STATE_FIELDS

LIST_REUSE = os.environ.get("MPISPH_LIST_REUSE", "1") not in ("", "0")

# Shu-Osher TVD RK3: u <- a u_n + b (u + dt L(u)), u_n the step's start
RK3 = ((0.0, 1.0), (0.75, 0.25), (1.0 / 3.0, 2.0 / 3.0))


class Grid:
    """The local cell grid of a rank: its slab's columns plus halo columns."""

    def __init__(self, x0, col0, y0, cell_size, nx, ny):
        # x0: origin of the global grid; col0: global column of local column 0
        self.x0, self.col0, self.y0, self.cell_size = float(x0), int(col0), float(y0), float(cell_size)
        self.inv_cs = 1.0 / self.cell_size
        self.nx, self.ny = int(nx), int(ny)
        self.cell_start = np.zeros(self.nx * self.ny + 1, np.int64)

    def bin(self, x, y, ids, n, order):
        kgrid.bin_particles(x, y, ids, n, self.x0, self.y0, self.inv_cs, self.col0, self.nx, self.ny,
                            self.cell_start, order)
        return self.cell_start


class StageContext:
    """What an effect's hooks see: particles, walls, grid and the step's
    neighbour lists."""

    def __init__(self, fluid, walls, grid, wall_start, wall_order, lists):
        self.fluid, self.walls, self.grid = fluid, walls, grid
        self.wall_start, self.wall_order = wall_start, wall_order
        self.cell_start = grid.cell_start
        self.order = np.zeros(0, np.int64)
        self.lists = lists
        self.list_grid = grid  # the lists' grid (Stepper.set_bounds): ``order`` bins owned + halo in it
        self.t = 0.0          # time at the start of the current step


class Stepper:
    """Advances fluid particles by one step of ``time.integrator`` with the given effects."""

    def __init__(self, scene, effects, decomp, fluid, walls_global, timers=None):
        self.scene, self.effects, self.decomp, self.fluid = scene, effects, decomp, fluid
        self.h = scene.h
        self.c_s = scene.c_s
        self.cfl, self.force_coef = scene.time.cfl, scene.time.force_coef
        self.integrator = scene.time.integrator
        self.stage_weights = integrate.STAGE_WEIGHTS[self.integrator]
        self.dt_max = scene.time.dt_max_s
        self.radius = max([e.radius() for e in effects] + [0.0])
        # fields read from neighbours: the union over the active effects
        self.halo_fields = tuple(dict.fromkeys(f for e in effects for f in e.reads))
        self.needs_walls = any(e.reads_walls for e in effects)
        # each hook of Effect.HOOKS: the bound methods of the effects that provide it, in the scene's order
        hooks = {name: [getattr(e, name) for e in effects if e.provides(name)] for name in Effect.HOOKS}
        self.pair_effects = [hook.__self__ for hook in hooks["pair_rates"]]
        self.rate_hooks = hooks["rates"]
        # list radii: interaction radius plus the halo's skin (kept while no
        # pair can have closed by the skin since the build, see _rebuild_due)
        skin = decomp.width - self.radius
        fluid_r = max([e.radius() for e in self.pair_effects] + [0.0])
        wall_r = max([e.radius() for e in effects if e.reads_walls] + [0.0])
        self.lists = NeighbourLists(fluid_r + skin if fluid_r else 0.0, wall_r + skin if wall_r else 0.0)
        self.skin = skin
        self.reuse = LIST_REUSE
        self.rebuild_every = 100      # at least this often (the same on every rank count)
        self.rebuilds = 0             # builds of the halo and lists so far
        self._stale = True            # the next prepare must rebuild
        self._halo_due = False        # the halo's values are older than the positions
        self._edits = -1              # fluid.edits at the last build
        self._built = (np.zeros(0), np.zeros(0))     # owned positions at the last build
        self.owned_due = [hook.__self__.owned_pass_due for hook in hooks["owned_pass"]]
        self.before_build = []        # callables run before a build's migration (the rebalancer)
        self.dt_hooks = hooks["dt_limit"]
        self.begin_hooks = hooks["begin_step"]
        # time.defer_edits: the hooks add and remove particles only at the steps whose lists the
        # skin rebuilds anyway (prepare); ``editing`` tells them whether this step is one
        self.defer_edits = scene.time.defer_edits
        self.editing = True
        self.constrain_hooks = hooks["constrain"]
        self.owned_hooks = hooks["owned_pass"]
        self.end_hooks = hooks["end_step"]
        self.walls_global = walls_global
        self.timers = timers if timers is not None else {}
        self.t = 0.0
        self.step_count = 0
        self.dt = 0.0
        self.on_blowup = None         # guard.Guard.stop, set by the simulation
        self.dt_min = scene.time.dt_min_s
        self.overlap = True           # overlap the halo with the interior pairs (False: for measuring it)
        self.set_bounds()

    def set_bounds(self):
        """(Re)build the local grids and bin the walls after the slab bounds change.

        Two grids: the decomposition's cells (the reordering, the density
        filter and re-initialisation) and the neighbour lists' cells, half
        the halo width on a side, so that the 5 x 5 cells around a particle
        hold every particle within the halo width (the lists' radius is at
        most that) with fewer candidates than 3 x 3 cells of the width."""
        d, dom = self.decomp, self.scene.domain
        height = dom.y_max_m - dom.y_min_m
        ny = max(1, int(math.ceil(height / d.cell_size)))
        self.grid = Grid(d.x0, d.grid_col_lo, dom.y_min_m, d.cell_size, d.grid_ncols, ny)
        ls = 0.5 * d.width
        col0 = int(math.floor((d.x_lo - d.width - d.x0) / ls)) - 1
        ncols = int(math.ceil((d.x_hi - d.x_lo + 2 * d.width) / ls)) + 3
        self.list_grid = Grid(d.x0, col0, dom.y_min_m, ls, ncols, max(1, int(math.ceil(height / ls))))
        self.walls = d.select_walls(self.walls_global)
        g = self.list_grid
        self.wall_start = np.zeros(g.nx * g.ny + 1, np.int64)
        self.wall_order = np.zeros(self.walls.n, np.int64)
        kgrid.bin_particles(self.walls.x, self.walls.y, self.walls.id, self.walls.n,
                            g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny, self.wall_start, self.wall_order)
        self.ctx = StageContext(self.fluid, self.walls, self.grid, self.wall_start, self.wall_order, self.lists)
        self.ctx.list_grid = self.list_grid
        self._stale = True

    def _tick(self, name, t0):
        t1 = time.perf_counter()
        self.timers[name] = self.timers.get(name, 0.0) + (t1 - t0)
        return t1

    def reorder(self):
        """Owned particles in (cell, id) order, so memory access follows space."""
        f, g = self.fluid, self.grid
        n = f.n_owned
        order = np.empty(n, np.int64)
        g.bin(f.x, f.y, f.id, n, order)
        f.permute_owned(order)

    def prepare(self):
        """Before each step: the hooks that add or remove particles, then
        migration, reordering, halo and neighbour lists -- or, while the
        lists of the last build hold, nothing more (the first stage resends
        the halo's values)."""
        t0 = time.perf_counter()
        if self.defer_edits:
            rebuild = self._rebuild_due()
            t0 = self._tick("list_check", t0)
        self.editing = not self.defer_edits or rebuild
        for hook in self.begin_hooks:
            hook(self)
            t0 = self._tick(hook.__self__.name, t0)
        if not self.defer_edits:
            rebuild = self._rebuild_due()
            t0 = self._tick("list_check", t0)
        if not rebuild:
            self._halo_due = True        # the first stage resends the halo, overlapped (evaluate)
            return
        for hook in self.before_build:
            hook()
        self.decomp.migrate(self.fluid, STATE_FIELDS)
        t0 = self._tick("migrate", t0)
        self.reorder()
        t0 = self._tick("reorder", t0)
        for hook in self.owned_hooks:
            hook(self)
            t0 = self._tick(hook.__self__.name, t0)
        self.decomp.build_halo(self.fluid, self.halo_fields)
        t0 = self._tick("halo", t0)
        self.build_lists()
        self._remember_build()
        self._tick("neighbour_search", t0)

    def force_rebuild(self):
        """Rebuild before the next step (after a checkpoint, so that a restart
        from it, which must build, builds at the same step as the run)."""
        self._stale = True

    def _rebuild_due(self):
        """Whether the halo and lists must be built again before this step
        (module docstring); collective unless a global rule decides."""
        k = self.step_count
        if (not self.reuse or self._stale or k % max(1, self.rebuild_every) == 0
                or any(due(k) for due in self.owned_due)):
            return True
        f = self.fluid
        n = f.n_owned
        if f.edits != self._edits:        # particles came, went or changed places here
            far = [math.inf] * 5 + [0.0]
        else:
            far = neighbours.drift(n, f.x, f.y, *self._built, f.vx, f.vy)
        moved, dx_hi, minus_dx_lo, dy_hi, minus_dy_lo, vmax = self.decomp.max_array(far)
        # how far pairs may have closed since the build: fluid pairs by the
        # diagonal of the displacements' box (a flow that moves as a whole
        # closes none), at most 2 moved; fluid on the fixed walls by moved
        fluid_closed = min(2.0 * moved, math.hypot(dx_hi + minus_dx_lo, dy_hi + minus_dy_lo))
        # the most a particle moves in the coming step: the Courant dt (and the
        # skin cap of choose_dt) at this speed, plus the force condition's share
        reach = min(self.cfl * self.h * vmax / (self.c_s + vmax), 0.25 * self.skin)
        reach += 0.5 * self.force_coef ** 2 * self.h
        holds = fluid_closed + 2.0 * reach <= self.skin
        if self.needs_walls:
            holds = holds and moved + reach <= self.skin
        return not holds

    def _remember_build(self):
        f = self.fluid
        n = f.n_owned
        xb, yb = self._built
        if len(xb) < n:
            xb, yb = np.zeros(f.capacity), np.zeros(f.capacity)
            self._built = (xb, yb)
        xb[:n] = f.x[:n]
        yb[:n] = f.y[:n]
        self._edits = f.edits
        self._stale = False
        self.rebuilds += 1

    def build_lists(self):
        """Bin owned + halo particles and build the neighbour lists for the
        current positions (``prepare``; the guard's diagnosis)."""
        f, ctx = self.fluid, self.ctx
        if len(ctx.order) < f.n_total:
            ctx.order = np.zeros(f.capacity, np.int64)
        self.list_grid.bin(f.x, f.y, f.id, f.n_total, ctx.order)
        self.lists.build(f, self.list_grid, ctx.order, self.walls, self.wall_start, self.wall_order)

    def evaluate(self, stage=0):
        """Rates of all active effects for the current positions (one stage).

        Stage 0 after a build uses the halo ``build_halo`` sent; at any other
        stage the halo's update is overlapped with the interior particles'
        pairs."""
        f, ctx, lists = self.fluid, self.ctx, self.lists
        n = f.n_owned
        f.ax[:n] = 0.0
        f.ay[:n] = 0.0
        f.drho[:n] = 0.0
        ctx.t = self.t
        t0 = time.perf_counter()
        resend = stage > 0 or self._halo_due
        self._halo_due = False
        # one rank sends its halo (periodic images) to itself: nothing to
        # overlap, so one pass over all particles saves the second calls
        if resend and self.pair_effects and self.overlap and self.decomp.size > 1:
            self.decomp.start_update_halo(f)
            t0 = self._tick("halo", t0)
            t0 = self._pairs(0, n, lists.interior, t0)
            self.decomp.finish_update_halo(f)
            t0 = self._tick("halo", t0)
            t0 = self._pairs(n, f.n_total, lists.boundary, t0)
        elif self.pair_effects:
            if resend:
                self.decomp.update_halo(f)
                t0 = self._tick("halo", t0)
            t0 = self._pairs(0, f.n_total, lists.all, t0)
        for hook in self.rate_hooks:
            hook(ctx)
            t0 = self._tick(hook.__self__.name, t0)

    def effect_evaluations(self):
        """(name, callable) for each rate effect: one evaluation of its rates
        on every owned particle, alone (the guard's diagnosis)."""
        f, ctx = self.fluid, self.ctx

        def pairs_of(e):
            e.particle_pass(ctx, 0, f.n_total)
            e.pair_rates(ctx, self.lists.all)
        return ([(e.name, lambda e=e: pairs_of(e)) for e in self.pair_effects]
                + [(hook.__self__.name, lambda hook=hook: hook(ctx)) for hook in self.rate_hooks])

    def _pairs(self, lo, hi, particles, t0):
        """Per-particle factors on [lo, hi), then pair sums of ``particles``."""
        for e in self.pair_effects:
            e.particle_pass(self.ctx, lo, hi)
            if len(particles):
                e.pair_rates(self.ctx, particles)
            t0 = self._tick(e.name, t0)
        return t0

    def choose_dt(self):
        """Global dt from the first-stage rates (allreduce min)."""
        f = self.fluid
        vmax, amax = integrate.max_speed_accel(f.n_owned, f.vx, f.vy, f.ax, f.ay)
        if not (math.isfinite(vmax) and math.isfinite(amax)):
            # the dt reduction carries the verdict (-1): every rank learns it at once
            k = int(np.flatnonzero(~np.isfinite(f.vx[:f.n_owned] + f.vy[:f.n_owned]
                                                + f.ax[:f.n_owned] + f.ay[:f.n_owned]))[0])
            if self.decomp.min(-1.0) < 0 and self.on_blowup is not None:
                self.on_blowup((guard.ACCEL, k))
            raise FloatingPointError(
                f"non-finite velocity or acceleration at step {self.step_count}, t = {self.t:.6g} s: "
                f"particle id {f.id[k]} at ({f.x[k]:.6g}, {f.y[k]:.6g}) m")
        dt = min(self.dt_max, self.cfl * self.h / (self.c_s + vmax))
        if amax > 0:
            dt = min(dt, self.force_coef * math.sqrt(self.h / amax))
        for hook in self.dt_hooks:
            dt = min(dt, hook(self.ctx))
        # Skin: the halo and the neighbour lists are chosen at a build, with
        # the interaction radius plus the skin (halo width - radius); no pair
        # may close by more than the skin before the next build, so no particle
        # may move more than half of it.  Within one step: vmax dt <= skin / 4, plus at most
        # force_coef^2 h / 2 (= 0.03 h) from the acceleration, under half the
        # skin for the Gaussian's 0.3 h and Wendland's 0.2 h.  Binding only
        # for particles far faster than the flow; the width does not depend
        # on the rank count, so neither does dt.
        skin = self.decomp.width - self.radius
        if vmax > 0 and skin > 0:
            dt = min(dt, 0.25 * skin / vmax)
        dt = self.decomp.min(dt)
        if dt < 0 and self.on_blowup is not None:
            self.on_blowup(None)              # another rank failed
        if skin <= 0:
            raise RuntimeError(f"halo width {self.decomp.width:.3g} m is not larger than the interaction "
                               f"radius {self.radius:.3g} m")
        return dt

    def _dt_floor(self, dt):
        """The time step fell below time.dt_min_s: stop every rank (dt is global),
        naming the particle behind the binding condition (speed or acceleration)."""
        f, n = self.fluid, self.fluid.n_owned
        v = np.hypot(f.vx[:n], f.vy[:n]) if n else np.zeros(1)
        a = np.hypot(f.ax[:n], f.ay[:n]) if n else np.zeros(1)
        vmax, amax = self.decomp.max(v.max()), self.decomp.max(a.max())
        dt_speed = self.cfl * self.h / (self.c_s + vmax)
        dt_force = self.force_coef * math.sqrt(self.h / amax) if amax > 0 else math.inf
        by_speed = dt_speed <= dt_force
        local, top = (v, vmax) if by_speed else (a, amax)
        mine = n > 0 and local.max() == top
        what = f"speed {vmax:.3g} m/s (Courant)" if by_speed else f"acceleration {amax:.3g} m/s^2 (force condition)"
        msg = (f"time step {dt:.3g} s fell below time.dt_min_s = {self.dt_min:.3g} s at step {self.step_count}, "
               f"t = {self.t:.6g} s, bound by the largest {what}")
        if self.on_blowup is not None:
            self.on_blowup((guard.DT, int(np.argmax(local))) if mine else None, reason=msg)
        raise guard.BlowUp(msg)

    def step(self, t_end=math.inf, prepared=False):
        """One full step of the scene's integrator; returns dt.  ``prepared``: prepare() was called already."""
        f = self.fluid
        if not prepared:
            self.prepare()
        n = f.n_owned
        f.x_n[:n] = f.x[:n]
        f.y_n[:n] = f.y[:n]
        f.vx_n[:n] = f.vx[:n]
        f.vy_n[:n] = f.vy[:n]
        f.rho_n[:n] = f.rho[:n]
        dt = self._first_stage(t_end)
        if self.integrator == "rk3":
            for s, (a, b) in enumerate(RK3):
                if s > 0:
                    self.evaluate(s)
                self._advance(self._rk_stage, n, a, b, dt)
        else:
            self._symplectic_step(n, dt)
        self.t += dt
        self.step_count += 1
        self.dt = dt
        for hook in self.end_hooks:
            hook(self)
        return dt

    def _first_stage(self, t_end):
        """The rates at the step's start and the step's global dt (clipped to t_end)."""
        self.evaluate(0)
        t0 = time.perf_counter()
        dt = self.choose_dt()
        if dt < self.dt_min:
            self._dt_floor(dt)
        if self.t + dt > t_end:
            dt = max(t_end - self.t, 1e-300)
        self._tick("dt", t0)
        return dt

    def _advance(self, update, *args):
        """One stage's update of the owned particles, ``update(*args)``, then the effects' constraints."""
        t0 = time.perf_counter()
        update(*args)
        for hook in self.constrain_hooks:
            hook(self.ctx)
        self._tick("integrate", t0)

    def _rk_stage(self, n, a, b, dt):
        """u <- a u_n + b (u + dt L(u)) on the owned particles (kernels.integrate.rk_stage)."""
        f = self.fluid
        integrate.rk_stage(n, a, b, dt, f.x_n, f.y_n, f.vx_n, f.vy_n, f.rho_n,
                           f.x, f.y, f.vx, f.vy, f.rho, f.ax, f.ay, f.drho)

    def _symplectic_step(self, n, dt):
        """``time.integrator = "symplectic"`` (beyond the paper): a predictor
        to the half step, u_n + (dt / 2) L(u_n), and a corrector from the rates
        there (kernels.integrate.symplectic_close): two force evaluations a
        step against RK3's three, second order in dt."""
        f = self.fluid
        self._advance(self._rk_stage, n, 0.0, 1.0, 0.5 * dt)
        self.evaluate(1)
        self._advance(integrate.symplectic_close, n, dt, f.x_n, f.y_n, f.vx_n, f.vy_n, f.rho_n,
                      f.x, f.y, f.vx, f.vy, f.rho, f.ax, f.ay, f.drho)
