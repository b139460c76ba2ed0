"""Friction boundary condition (E14-E17): Manning-calibrated wall shear.

A fluid particle with at least one wall particle within r0 receives
E17: a_f = -(C_rough / r0) |v|^2 v / |v|  (from E16, tau_f = rho C_rough |v|^2).

Choice (the paper leaves it open, docs/method.md section 3): the acceleration is applied **once per fluid
particle**, however many wall particles lie within r0, which keeps E17 a
stress on the particle's wall-facing area rather than one that grows with the
wall-particle spacing dxc.  ``walls.friction_count = "pair"`` applies it once
per wall particle within r0 instead (the other reading, for the experiment of
docs/log/alpha_law.md; not calibrated).
"""
from ..kernels import walls as kwalls
from .base import TalliedForce
from .registry import register


@register
class Friction(TalliedForce):
    name = "friction"
    reads_walls = True

    def __init__(self, scene):
        super().__init__(scene)
        self.r0 = scene.r0
        self.c_rough = scene.walls.c_rough
        self.per_pair = scene.walls.friction_count == "pair"
        self.touching = 0           # local fluid particles within r0 of a wall, last stage

    def radius(self):
        return self.r0

    def rates(self, ctx):
        _, _, fx, fy, n = kwalls.wall_forces(*self.wall_args(ctx), self.c_rough, False, True, self.per_pair,
                                             ctx.fluid.ax, ctx.fluid.ay)
        self.tally.add_stage(fx, fy)
        self.touching = n

    def counters(self):
        """Friction force of the last stage and impulse since the start, summed
        over the ranks (collective).  Per metre of bed and averaged over time,
        the streamwise impulse rate is the friction part of tau_b in E7."""
        return {} if self.decomp is None else self.tally.summed(self.decomp, "friction", self.touching)
