"""Outflow (METHOD.md section 5): particles past the downstream end are dropped.

A particle with x >= ``outflow.x_m`` is removed at the next reordering (the
start of the next step, before migration).  The effect counts what left, so
that injected = inside + left holds exactly.
"""
from .base import Effect


class Outflow(Effect):
    name = "outflow"
    writes = ("x",)
    state_summed = ("left_local", "left_mass_local")

    def __init__(self, scene):
        super().__init__(scene)
        self.x_out = scene.outflow.x_m
        self.left_local = 0
        self.left_mass_local = 0.0
        self.decomp = None

    def begin_step(self, stepper):
        f = stepper.fluid
        self.decomp = stepper.decomp
        n = f.n_owned
        gone = f.x[:n] >= self.x_out
        k = int(gone.sum())
        if k:
            self.left_local += k
            self.left_mass_local += float(f.mass[:n][gone].sum())
            f.keep_owned(~gone)

    def counters(self):
        if self.decomp is None:
            return {"left": 0, "left_mass_kg": 0.0}
        s = self.decomp.sum([self.left_local, self.left_mass_local])
        return {"left": int(s[0]), "left_mass_kg": float(s[1])}
