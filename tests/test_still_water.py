"""Still water in a tank (cases/still_water.toml, dx = H/20): hydrostatics.

After 5 s: max |v| < 0.05 sqrt(g H); mid-depth pressure within 5 % of
rho0 g (eta - z); and all along the run: no particle beyond a wall, particle
count and total mass exactly conserved, every field finite.
"""
import math

import numpy as np
import pytest

from mpisph.geometry import crossed_walls
from mpisph.scene import load
from conftest import CASES, run_scene

G = 9.81


@pytest.fixture(scope="module")
def still_water():
    scene = load(CASES / "still_water.toml")
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = world()
    sim = Simulation(scene, SlabDecomposition.factory(comm), None, log=None)
    f = sim.fluid
    n0 = f.n_owned
    m0 = f.mass[:n0][np.argsort(f.id[:n0])].copy()
    history = []
    for k in range(50):
        sim.run(t_end=(k + 1) * 0.1, write=False)
        n = f.n_owned
        history.append(dict(t=sim.stepper.t, n=n, mass=f.mass[:n][np.argsort(f.id[:n])].copy(),
                            ids=np.sort(f.id[:n]),
                            crossed=len(crossed_walls(f.x[:n], f.y[:n], scene.walls.segments)),
                            finite=bool(np.all(np.isfinite(np.r_[f.x[:n], f.y[:n], f.vx[:n], f.vy[:n], f.rho[:n]])))))
    return scene, sim, n0, m0, history


def test_no_spurious_velocity(still_water):
    scene, sim, *_ = still_water
    f = sim.fluid
    depth = 1.0
    vmax = np.hypot(f.vx[:f.n_owned], f.vy[:f.n_owned]).max()
    assert sim.stepper.t == pytest.approx(5.0)
    assert vmax < 0.05 * math.sqrt(G * depth), vmax / math.sqrt(G * depth)


def test_mid_depth_pressure_is_hydrostatic(still_water):
    scene, sim, *_ = still_water
    f = sim.fluid
    n = f.n_owned
    x, y, rho = f.x[:n], f.y[:n], f.rho[:n]
    rho0, gamma = scene.particles.rho0_kg_m3, scene.physics.gamma
    p = rho0 * scene.c_s ** 2 / gamma * ((rho / rho0) ** gamma - 1)        # E3
    # free surface: the top particle of each 2dx column, plus dx/2
    dx = scene.particles.dx_m
    cols = np.floor(x / (2 * dx)).astype(int)
    eta = np.median([y[cols == c].max() for c in np.unique(cols)]) + dx / 2
    mid = (np.abs(y - 0.5 * eta) < dx) & (x > 0.5) & (x < 1.5)
    assert mid.sum() > 20
    p_ref = rho0 * G * (eta - y[mid])
    err = abs(p[mid].mean() - p_ref.mean()) / p_ref.mean()
    assert err < 0.05, err


def test_conservation_walls_finite(still_water):
    scene, sim, n0, m0, history = still_water
    for h in history:
        assert h["n"] == n0
        assert np.array_equal(h["ids"], np.arange(n0))
        assert np.array_equal(h["mass"], m0)      # exactly: particle masses never change
        assert h["crossed"] == 0, f"particle beyond a wall at t = {h['t']}"
        assert h["finite"]


def test_walls_hold_a_particle_started_on_a_wall_particle():
    """E6 guard: a fluid particle placed exactly on a wall particle (r = 0)
    gets a finite push along the wall normal and never ends up beyond the wall."""
    scene = load(CASES / "still_water.toml")
    scene.effects = ["lennard_jones_walls", "gravity"]
    scene.fluid = scene.fluid[:1]
    b = scene.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = 0.975, 1.025, -0.025, 0.025   # one particle at (1, 0)
    sim = run_scene(scene, t_end=0.3)
    f = sim.fluid
    assert f.n_owned == 1
    assert np.isfinite(f.y[0]) and f.y[0] > 0.0
    assert not len(crossed_walls(f.x[:1], f.y[:1], scene.walls.segments))
