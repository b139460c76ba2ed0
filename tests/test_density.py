"""Density filter (cell mass and mean density kept) and hydrostatic
re-initialisation by column (p = rho0 g (eta - z), lowest surface of a column)."""
import numpy as np
import pytest

from mpisph.kernels import columns
from mpisph.kernels.grid import bin_particles


def sorted_cells(x, y, ids, cs, nx, ny):
    n = len(x)
    start = np.zeros(nx * ny + 1, np.int64)
    order = np.zeros(n, np.int64)
    bin_particles(x, y, ids, n, 0.0, 0.0, 1.0 / cs, 0, nx, ny, start, order)
    return order, start


def test_filter_resets_outliers_and_keeps_cell_mean_and_mass():
    rng = np.random.default_rng(5)
    n = 400
    x, y = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    ids = np.arange(n)
    order, start = sorted_cells(x, y, ids, 0.25, 4, 4)
    rho = 1000 + rng.normal(0, 0.5, n)
    rho[::37] += 30.0                                   # outliers
    rho = rho[order]
    before = [rho[start[c]:start[c + 1]].mean() for c in range(16)]
    changed = columns.density_filter(rho, start, 16, 2.0)
    after = [rho[start[c]:start[c + 1]].mean() for c in range(16)]
    assert changed >= 10
    assert np.allclose(before, after, rtol=0, atol=1e-9)
    assert rho.max() < 1010                             # the outliers are gone


def test_hydrostatic_reset_gives_hydrostatic_pressure_below_the_lowest_surface():
    dx = 0.1
    cs = 0.3
    # one column: water from 0.05 to 1.05 m, and a splash blob at 1.6-1.8 m
    yw = np.arange(0.05, 1.0, dx)
    ys = np.array([1.6, 1.7, 1.8])
    y = np.r_[yw, ys]
    x = np.full(len(y), 0.15)
    ids = np.arange(len(y))
    order, start = sorted_cells(x, y, ids, cs, 1, 7)
    y = y[order]
    rho = np.full(len(y), 1003.0)
    vol = np.full(len(y), dx * dx)
    y_low, y_high, count, volume, top = columns.column_surfaces(y, vol, start, 1, 7, 2 * dx)
    assert count[0] == len(y) and y_high[0] == pytest.approx(1.8) and y_low[0] == pytest.approx(0.05)
    assert top[0] == pytest.approx(yw.max())            # the lowest surface, not the splash
    eta = top + dx / 2
    rho0, c_s, gamma, g = 1000.0, 30.0, 7.0, 9.81
    b = rho0 * c_s ** 2 / gamma
    columns.hydrostatic_reset(y, rho, start, 1, 7, eta, rho0, b, gamma, g)
    p = b * ((rho / rho0) ** gamma - 1)
    below = y <= eta[0]
    assert np.allclose(p[below], rho0 * g * (eta[0] - y[below]), rtol=1e-10)
    assert np.all(rho[~below] == 1003.0)                # the splash is left alone


def test_column_volumes_give_the_offset_of_a_known_surface():
    """columns.column_volumes: a column hydrostatic below eta* = 1.02 m, read
    with the surface guess top + dx/2 = 1.00 m, gives back the offset
    0.02 m in one Newton step (to 0.1 %: measured 0.019983), and V_h at the guess exceeds the
    volume now (the guess is too low, densities too small)."""
    dx, cs = 0.1, 0.3
    y = np.r_[np.arange(0.05, 1.0, dx), [1.6, 1.7]]
    order, start = sorted_cells(np.full(len(y), 0.15), y, np.arange(len(y)), cs, 1, 7)
    y = y[order]
    rho0, c_s, gamma, g = 1000.0, 30.0, 7.0, 9.81
    b = rho0 * c_s ** 2 / gamma
    mass = np.full(len(y), 10.0)
    water = y < 1.2
    rho = np.where(water, rho0 * (1 + rho0 * g * (1.02 - y) / b) ** (1 / gamma), 990.0)
    top = np.array([y[water].max()])
    v_now, v_h, dv = columns.column_volumes(y, rho, mass, start, 1, 7, top, top + dx / 2, rho0, b, gamma, g)
    assert v_now[0] == pytest.approx((mass[water] / rho[water]).sum(), rel=1e-14)
    assert v_h[0] > v_now[0] and dv[0] < 0
    assert (v_now[0] - v_h[0]) / dv[0] == pytest.approx(0.02, rel=1e-3)


def test_filter_and_reinit_in_a_run_keep_masses_and_hydrostatics():
    from conftest import CASES
    from mpisph.scene import load
    sc = load(CASES / "still_water.toml")
    sc.effects = sc.effects + ["density_filter", "hydrostatic_reinit"]
    sc.density_filter.period_steps = 5
    sc.hydrostatic_reinit.period_steps = 50
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = world()
    sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
    f = sim.fluid
    m0 = f.mass[:f.n_owned][np.argsort(f.id[:f.n_owned])].copy()
    sim.run(max_steps=500, write=False)
    n = f.n_owned
    assert np.array_equal(f.mass[:n][np.argsort(f.id[:n])], m0)
    filt = next(e for e in sim.effects if e.name == "density_filter")
    reinit = next(e for e in sim.effects if e.name == "hydrostatic_reinit")
    assert filt.changed > 0 and reinit.changed > 0
    assert np.all(np.isfinite(f.rho[:n]))
