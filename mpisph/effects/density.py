"""Density filter and hydrostatic re-initialisation by column (METHOD.md section 4).

Both act on the owned particles at the start of a step, after migration and
the reordering by cell, every ``period_steps`` steps; cells and columns lie in
one slab as a whole, so no halo is involved and the result does not depend on
the decomposition.
"""
from ..kernels import columns
from .base import Effect


def _owned_cells(stepper):
    """Cell starts of the owned particles.

    ``owned_pass`` hooks run right after ``Stepper.reorder``, which binned the
    owned particles and put them in cell order, so ``grid.cell_start`` indexes
    the arrays directly; no second binning is needed.
    """
    g = stepper.grid
    return g, g.cell_start


class DensityFilter(Effect):
    """Per cell: a density outside mean +- k std is given the cell mean;
    the cell's mean density and every mass are kept."""
    name = "density_filter"
    writes = ("rho",)
    state_summed = ("changed",)     # its phase is step_count % every: the stepper's step is kept

    def __init__(self, scene):
        super().__init__(scene)
        self.k = scene.density_filter.k_std
        self.every = scene.density_filter.period_steps
        self.changed = 0

    def owned_pass(self, stepper):
        if stepper.step_count % self.every:
            return
        g, start = _owned_cells(stepper)
        self.changed += columns.density_filter(stepper.fluid.rho, start, g.nx * g.ny, self.k)


class HydrostaticReinit(Effect):
    """Per column of cells: density reset to hydrostatic below the column's
    lowest free surface eta = (top of the connected water) + dx/2."""
    name = "hydrostatic_reinit"
    writes = ("rho",)
    state_summed = ("changed",)

    def __init__(self, scene):
        super().__init__(scene)
        c = scene.hydrostatic_reinit
        self.every = c.period_steps
        self.gap = c.gap_over_dx * scene.particles.dx_m
        self.half_dx = 0.5 * scene.particles.dx_m
        self.rho0 = scene.particles.rho0_kg_m3
        self.gamma = scene.physics.gamma
        self.b = self.rho0 * scene.c_s ** 2 / self.gamma
        self.g = abs(scene.physics.gravity_m_s2[1])
        self.changed = 0

    def surfaces(self, stepper):
        f = stepper.fluid
        g, start = _owned_cells(stepper)
        vol = f.mass[:f.n_owned] / f.rho[:f.n_owned]
        return g, start, columns.column_surfaces(f.y, vol, start, g.nx, g.ny, self.gap)

    def owned_pass(self, stepper):
        if stepper.step_count % self.every:
            return
        g, start, (_, _, _, _, top) = self.surfaces(stepper)
        self.changed += columns.hydrostatic_reset(stepper.fluid.y, stepper.fluid.rho, start, g.nx, g.ny,
                                                  top + self.half_dx, self.rho0, self.b, self.gamma, self.g)
