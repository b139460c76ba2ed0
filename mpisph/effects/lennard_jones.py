"""Lennard-Jones wall particles: E6 repulsion, the walls of the paper."""
from ..kernels import walls as kwalls
from .base import TalliedForce
from .registry import register


@register
class LennardJonesWalls(TalliedForce):
    name = "lennard_jones_walls"
    reads = ()          # only wall particles, which every rank builds itself
    reads_walls = True

    def __init__(self, scene):
        super().__init__(scene)
        w = scene.walls
        self.r0 = scene.r0
        self.d0, self.p1, self.p2 = w.d0_m2_s2, w.p1, w.p2
        self.r_floor = w.r_floor_over_r0 * self.r0

    def radius(self):
        return self.r0

    def rates(self, ctx):
        fx, fy, _, _, _ = kwalls.wall_forces(*self.wall_args(ctx), 0.0, True, False, False, ctx.fluid.ax, ctx.fluid.ay)
        self.tally.add_stage(fx, fy)

    def counters(self):
        """Wall force of the last stage and impulse since the start, summed over
        the ranks (collective).  The streamwise part is the form drag of the
        wall-particle row: the Lennard-Jones share of tau_b."""
        t = self.tally
        if self.decomp is None:
            return {}
        s = self.decomp.sum([t.last[0], t.last[1], t.impulse[0], t.impulse[1]])
        return {"wall_force_x_N_m": float(s[0]), "wall_force_y_N_m": float(s[1]),
                "wall_impulse_x_N_s_m": float(s[2]), "wall_impulse_y_N_s_m": float(s[3])}
