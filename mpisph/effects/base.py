"""The effect interface (see :mod:`mpisph.effects`)."""
import math


class Effect:
    name = ""
    reads = ()          # fluid fields read from neighbours (halo fields)
    reads_walls = False  # needs the wall particles near slab faces
    writes = ()         # rate arrays it adds to

    def __init__(self, scene):
        self.scene = scene

    def radius(self):
        """Interaction radius (m): how far from a particle this effect reads."""
        return 0.0

    def rates(self, ctx):
        """Add this effect's contribution to the rates (one RK stage)."""

    def dt_limit(self, ctx):
        """Largest stable dt this effect allows (after the first stage)."""
        return math.inf

    def attach(self, sim):
        """Called once the simulation has its initial particles."""

    def begin_step(self, stepper):
        """Add or remove particles (owned only), before migration and halo."""

    def owned_pass(self, stepper):
        """Change owned particles' values after migration and reordering by
        cell, before the halo is built (filters, re-initialisation)."""

    def constrain(self, ctx):
        """Impose values on owned particles after each Runge-Kutta stage."""

    def counters(self):
        """Global counters this effect keeps (for output and mass balance)."""
        return {}

    # Hook names the integrator looks for; an effect overrides those it needs.
    HOOKS = ("rates", "dt_limit", "begin_step", "owned_pass", "constrain")

    def provides(self, hook):
        return getattr(type(self), hook) is not getattr(Effect, hook)
