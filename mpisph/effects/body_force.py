"""A constant body force per unit mass beside gravity (beyond the paper: an option).

``[body_force] a_m_s2 = [ax, ay]`` accelerates every fluid particle by the
same vector, for example a horizontal reach driven along x instead of by a
tilted gravity, or a momentum budget with a known forcing.  Pair forces
cancel in pairs and this one acts on every particle alike, so without walls
the total momentum grows by (sum of masses) a_m_s2 per second.
"""
from dataclasses import dataclass, field

from ..params import number_list
from .base import Effect
from ..kernels.integrate import add_acceleration
from .registry import register


@dataclass
class BodyForceParams:
    a_m_s2: list = field(default_factory=lambda: [0.0, 0.0])  # body_force: acceleration (x, y) of every fluid particle


@register
class BodyForce(Effect):
    name = "body_force"
    Params = BodyForceParams

    @classmethod
    def check(cls, scene, path):
        """Two finite numbers."""
        scene.body_force.a_m_s2 = number_list(path, "body_force.a_m_s2", scene.body_force.a_m_s2, 2)

    def __init__(self, scene):
        super().__init__(scene)
        self.ax, self.ay = scene.body_force.a_m_s2

    def rates(self, ctx):
        add_acceleration(ctx.fluid.n_owned, self.ax, self.ay, ctx.fluid.ax, ctx.fluid.ay)
