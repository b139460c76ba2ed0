"""Density filter and hydrostatic re-initialisation by column (docs/method.md section 4).

Both act on the owned particles at the start of a step, after migration and
the reordering by cell, every ``period_steps`` steps; cells and columns lie in
one slab as a whole, so no halo is involved and the result does not depend on
the decomposition.
"""
from dataclasses import dataclass

import numpy as np

from ..kernels import columns
from ..params import bounded
from .base import Effect
from .registry import register


@dataclass
class DensityFilterParams:
    k_std: float = bounded(2.0, 0, open_lo=True)  # density_filter: reset densities outside cell mean +- k_std * std
    period_steps: int = bounded(20, 1)  # density_filter: run every this many steps


@dataclass
class HydrostaticReinitParams:
    period_steps: int = bounded(200, 1)  # hydrostatic_reinit: run every this many steps
    gap_over_dx: float = bounded(2.0, 0, open_lo=True)  # hydrostatic_reinit: a vertical gap > this * dx ends the connected water
    level_weight: float = bounded(0.1, 0, 1, note=", 0 meaning the literal surface")  # hydrostatic_reinit: eta = top + dx/2 + delta, delta averaged with this weight per reset (0: literal, drifts)


def _owned_cells(stepper):
    """Cell starts of the owned particles.

    ``owned_pass`` hooks run right after ``Stepper.reorder``, which binned the
    owned particles and put them in cell order, so ``grid.cell_start`` indexes
    the arrays directly; no second binning is needed.
    """
    g = stepper.grid
    return g, g.cell_start


@register
class DensityFilter(Effect):
    """Per cell: a density outside mean +- k std is given the cell mean;
    the cell's mean density and every mass are kept."""
    name = "density_filter"
    Params = DensityFilterParams
    state_summed = ("changed",)     # its phase is step_count % every: the stepper's step is kept

    def __init__(self, scene):
        super().__init__(scene)
        self.k = scene.density_filter.k_std
        self.every = scene.density_filter.period_steps
        self.changed = 0

    def owned_pass_due(self, step_count):
        return step_count % self.every == 0

    def owned_pass(self, stepper):
        if not self.owned_pass_due(stepper.step_count):
            return
        g, start = _owned_cells(stepper)
        self.changed += columns.density_filter(stepper.fluid.rho, start, g.nx * g.ny, self.k)


@register
class HydrostaticReinit(Effect):
    """Per column of cells: density reset to hydrostatic below the column's
    lowest free surface (section 4).

    The connected water of a column ends at its lowest surface particle (the
    first vertical gap above ``gap_over_dx`` dx; a splash above it is another
    surface).  The surface is eta = top + dx/2 + delta, with delta one
    offset common to all columns.

    Why the offset: with delta = 0 (the literal reading, ``level_weight =
    0``) the reset ratchets down over many resets.  The SPH lattice holds its
    spacing at a pressure a little above rho0 g (top + dx/2 - z); each reset
    takes that margin away, the columns compact, the top sinks, the next
    reset follows it (tests/stability/test_hard_still.py: 0.85 dx in 500
    resets).  The margin is measured at each reset as the offset o for which
    the hydrostatic densities would give the connected water of all columns
    the volume sum m/rho it has now, and delta follows it as an exponential
    average, delta <- (1 - w) delta + w o, w = ``level_weight``.  Why
    averaged: o reads the mean compression times c_s^2 / g, so an acoustic
    transient of 0.1 % swings it by ~c_s^2 / g * 1e-3 (8 cm at c_s = 28 m/s);
    w = 1 (o itself) scattered the pressure under a splash between -3.5 and
    2 times hydrostatic, while the margin the lattice needs is steady.  One
    offset for all columns (a column's own o is as noisy as its acoustic
    state).  The sums are exactly rounded (math.fsum over columns), so delta
    is the same whatever the decomposition; it is kept in checkpoints."""
    name = "hydrostatic_reinit"
    Params = HydrostaticReinitParams
    state_same = ("offset",)
    state_summed = ("changed",)

    def __init__(self, scene):
        super().__init__(scene)
        c = scene.hydrostatic_reinit
        self.every = c.period_steps
        self.gap = c.gap_over_dx * scene.particles.dx_m
        self.half_dx = 0.5 * scene.particles.dx_m
        self.rho0 = scene.particles.rho0_kg_m3
        self.gamma = scene.physics.gamma
        self.b = scene.tait_b
        self.g = abs(scene.physics.gravity_m_s2[1])
        self.weight = c.level_weight
        self.offset = 0.0                  # delta (m): the common surface offset
        self.changed = 0

    def surfaces(self, stepper):
        f = stepper.fluid
        g, start = _owned_cells(stepper)
        vol = f.mass[:f.n_owned] / f.rho[:f.n_owned]
        return g, start, columns.column_surfaces(f.y, vol, start, g.nx, g.ny, self.gap)

    def owned_pass_due(self, step_count):
        return step_count % self.every == 0

    def owned_pass(self, stepper):
        if not self.owned_pass_due(stepper.step_count):
            return
        g, start, (_, _, _, _, top) = self.surfaces(stepper)
        f = stepper.fluid
        eta = top + self.half_dx
        if self.weight > 0.0:
            v_now, v_h, dv = columns.column_volumes(f.y, f.rho, f.mass, start, g.nx, g.ny, top, eta,
                                                    self.rho0, self.b, self.gamma, self.g)
            tot = stepper.decomp.fsum_columns(np.stack([v_now, v_h, dv]))
            # o: one Newton step on sum_c V_h(eta_c + o) = sum_c V_now (V_h is linear
            # in eta to O(g dx / c_s^2))
            o = (tot[0] - tot[1]) / tot[2] if tot[2] != 0.0 else 0.0
            self.offset = (1.0 - self.weight) * self.offset + self.weight * o
            eta = eta + self.offset
        self.changed += columns.hydrostatic_reset(f.y, f.rho, start, g.nx, g.ny, eta,
                                                  self.rho0, self.b, self.gamma, self.g)
