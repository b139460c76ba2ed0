"""The effect interface (see :mod:`mpisph.effects`)."""
import math


class Effect:
    name = ""
    reads = ()          # fluid fields read from neighbours (halo fields)
    reads_walls = False  # needs the wall particles near slab faces
    # effects this one needs in the scene, with why: the scene is refused without them (scene.validate)
    requires = {}
    # particle fields its particle_pass computes, on owned and halo particles, for other effects to read
    computes = ()
    # fields it reads that another effect computes: the scene is refused unless one of its effects does
    uses = ()
    # its own TOML section, named as the effect: a dataclass of keys (mpisph.params.bounded for their
    # bounds), None when it has none (effects.registry)
    Params = None

    @classmethod
    def check(cls, scene, path):
        """Checks across keys that bounds alone do not catch, where the scene
        names this effect (raise mpisph.params.SceneError naming the key)."""

    def __init__(self, scene):
        self.scene = scene

    def radius(self):
        """Interaction radius (m): how far from a particle this effect reads."""
        return 0.0

    def parts(self):
        """The named effects this object computes: itself, or a fused
        effect's parts (effects.fused); checkpoints and counters see these."""
        return (self,)

    def wall_args(self, ctx):
        """The leading arguments of kernels.walls.wall_forces for this stage:
        the fluid-wall list, fluid and wall particles, E6 parameters (d0 = 0
        where the scene has no Lennard-Jones walls)."""
        f, w, nb, sc = ctx.fluid, ctx.walls, ctx.lists, self.scene
        ww = sc.walls
        return (nb.near, len(nb.near), nb.wall_start, nb.wall_nbr, f.x, f.y, f.vx, f.vy, w.x, w.y, w.nx, w.ny,
                f.mass, sc.r0, ww.d0_m2_s2, ww.p1, ww.p2, ww.r_floor_over_r0 * sc.r0)

    def particle_pass(self, ctx, lo, hi):
        """Per-particle factors its pair loop reads, on particles [lo, hi):
        owned ones, then halo ones once the halo has arrived (one RK stage)."""

    def pair_rates(self, ctx, particles):
        """Add this effect's pair sums for the owned ``particles`` (an index
        array; a stage may call it twice, for the interior particles and for
        the boundary ones): the hook of the effects that read neighbours."""

    def rates(self, ctx):
        """Add this effect's contribution to the rates (one RK stage)."""

    def dt_limit(self, ctx):
        """Largest stable dt this effect allows (after the first stage)."""
        return math.inf

    def attach(self, sim):
        """Called once the simulation has its initial particles."""

    def begin_step(self, stepper):
        """Add or remove particles (owned only), before migration and halo;
        only where ``stepper.editing`` (with ``time.defer_edits``, only at the
        steps whose lists are rebuilt anyway: mpisph.step)."""

    def owned_pass(self, stepper):
        """Change owned particles' values after migration and reordering by
        cell, before the halo is built (filters, re-initialisation)."""

    def owned_pass_due(self, step_count):
        """Whether ``owned_pass`` acts before step ``step_count``: the stepper
        then migrates and reorders by cell first (mpisph.step)."""
        return True

    def constrain(self, ctx):
        """Impose values on owned particles after each Runge-Kutta stage."""

    def end_step(self, stepper):
        """Called after each completed step, once dt is known (tallies)."""

    def counters(self):
        """Global counters this effect keeps (for output and mass balance)."""
        return {}

    # What a checkpoint keeps (mpisph.checkpoint): names of attributes that
    # are the same on every rank, and of those that are this rank's part of
    # a global total (restored as the total on rank 0 and zero elsewhere, so
    # that a restart may use another rank count).  Numbers or lists of numbers.
    state_same = ()
    state_summed = ()

    def state(self):
        return ({k: _plain(getattr(self, k)) for k in self.state_same},
                {k: _plain(getattr(self, k)) for k in self.state_summed})

    def set_state(self, same, summed):
        for k, v in list(same.items()) + list(summed.items()):
            cur = getattr(self, k)
            if isinstance(cur, list):
                cur[:] = v
            else:
                setattr(self, k, type(cur)(v))

    # Hook names the integrator looks for; an effect overrides those it needs.
    HOOKS = ("particle_pass", "pair_rates", "rates", "dt_limit", "begin_step", "owned_pass", "constrain",
             "end_step")

    def provides(self, hook):
        return getattr(type(self), hook) is not getattr(Effect, hook)


def _plain(v):
    return [float(a) for a in v] if isinstance(v, (list, tuple)) else v


class ForceTally:
    """The impulse an effect gives the fluid (N s per metre of width), integrated
    with the same stage weights as the momentum, so that over a run
    P(t) - P(0) = sum over effects of their impulses (plus gravity's)."""

    def __init__(self):
        self.stage = []
        self.impulse = [0.0, 0.0]
        self.last = (0.0, 0.0)

    def add_stage(self, fx, fy):
        self.stage.append((fx, fy))
        self.last = (fx, fy)

    def summed(self, decomp, prefix, touching):
        """The force of the last stage (N/m) and the impulse since the start
        (N s/m), with ``touching`` (this rank's particles it acted on), summed
        over the ranks (collective), as counters named after ``prefix``."""
        s = decomp.sum([self.last[0], self.last[1], self.impulse[0], self.impulse[1], touching])
        return {f"{prefix}_force_x_N_m": float(s[0]), f"{prefix}_force_y_N_m": float(s[1]),
                f"{prefix}_impulse_x_N_s_m": float(s[2]), f"{prefix}_impulse_y_N_s_m": float(s[3]),
                f"{prefix}_particles": int(s[4])}

    def close_step(self, dt, weights):
        """Add the step's impulse: dt times the stage forces, weighted as the
        integrator weighs the stage rates in the momentum (kernels.integrate.STAGE_WEIGHTS)."""
        if len(self.stage) == len(weights):
            for w, (fx, fy) in zip(weights, self.stage):
                self.impulse[0] += dt * w * fx
                self.impulse[1] += dt * w * fy
        self.stage = []


class TalliedForce(Effect):
    """An effect that applies a force to the fluid and keeps a
    :class:`ForceTally` of it: the force of the last stage, and the impulse
    since the start that the momentum budget sums (``state_summed``)."""
    state_summed = ("impulse",)     # the tally's impulse (N s/m)

    def __init__(self, scene):
        super().__init__(scene)
        self.tally = ForceTally()   # local force (N/m) and impulse (N s/m)
        self.decomp = None          # for the counters' sums over the ranks

    def attach(self, sim):
        self.decomp = sim.decomp

    def end_step(self, stepper):
        self.tally.close_step(stepper.dt, stepper.stage_weights)

    @property
    def impulse(self):
        return self.tally.impulse
