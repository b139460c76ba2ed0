"""Gravity: the body force g of E2, in any direction.

A sloped channel keeps its bed along x and tilts gravity instead:
g = 9.81 (sin theta, -cos theta) with tan theta = S0.  Slabs then run
along the channel axis and depth is measured along y.
"""
from ..kernels.integrate import add_acceleration
from .base import Effect
from .registry import register


@register
class Gravity(Effect):
    name = "gravity"

    def __init__(self, scene):
        super().__init__(scene)
        self.gx, self.gy = scene.physics.gravity_m_s2

    def rates(self, ctx):
        add_acceleration(ctx.fluid.n_owned, self.gx, self.gy, ctx.fluid.ax, ctx.fluid.ay)
