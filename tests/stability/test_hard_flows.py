"""Hard flows in periodic reaches: supercritical Fr = 5, and a layer 4 particles deep."""
import math
import time

import numpy as np
import pytest

from mpisph.scene import load
from conftest import CASES
from stability_tools import Monitor, new_sim, summary

G = 9.81


def periodic_reach(length, depth, dx, speed, c_rough, max_speed):
    """cases/periodic_channel_small.toml (1 % slope) resized, with the friction bed."""
    sc = load(CASES / "periodic_channel_small.toml")
    sc.effects = ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls", "friction"]
    sc.walls.c_rough = c_rough
    sc.particles.dx_m = dx
    sc.walls.dxc_m = 0.4 * dx
    sc.domain.x_max_m = length
    sc.walls.segments = [[0.0, 0.0, length, 0.0]]
    b = sc.fluid[0]
    b.x_max_m, b.y_min_m, b.y_max_m, b.vx_m_s = length, dx / 2, dx / 2 + depth, speed
    sc.physics.max_speed_m_s = max_speed
    return sc


@pytest.mark.parametrize("pair_float", ["float64", "float32"])
def test_supercritical_froude_5(pair_float):
    """A 0.3 m layer (6 particles deep) at V = 5 sqrt(g H) = 8.6 m/s over a
    friction bed, 2 m periodic reach, 0.6 s (~5000 steps).

    Hard because: the flow is five times faster than a surface wave, so any
    disturbance (the start from a lattice, the wall-particle row, friction on
    the first row only) is swept along instead of radiating away; c_s is set
    from max_speed = 1.2 V (c_s = 103 m/s), and the flow speed is a tenth of
    it, so pressure noise and the Lennard-Jones row must stay small against
    a large kinetic energy.  Density bound: V^2 / c_s^2 = 0.7 %; we allow 3 %.
    The energy bound: KE never above 1.1 x (initial KE + gravity's work,
    unwrapped across the period), and the flow stays supercritical (Fr > 4).
    The friction must show: the mean speed ends between 1 % and 15 % of V
    below u0 + g_x t, the speed gravity alone gives (the Lennard-Jones walls
    push along their normal only).  With friction off the loss is nil, so
    the check fails (docs/log/testing.md, negative controls).  Also with the
    float32 pair loop (particles.pair_float), to the same bounds."""
    t0 = time.perf_counter()
    H, dx = 0.3, 0.05
    V = 5 * math.sqrt(G * H)
    sc = periodic_reach(2.0, H, dx, V, 0.004, 1.2 * V)
    sc.particles.pair_float = pair_float
    mon = Monitor(new_sim(sc))
    mon.run(0.6, 0.02)
    print(summary(mon, t0))
    mon.assert_stable(0.6, rho_bound=0.03)
    f = mon.sim.fluid
    n = f.n_owned
    u_mean = float((f.mass[:n] * f.vx[:n]).sum() / f.mass[:n].sum())
    depth = float((f.mass[:n] / f.rho[:n]).sum()) / 2.0
    fr = u_mean / math.sqrt(G * depth)
    loss = (V + sc.physics.gravity_m_s2[0] * 0.6 - u_mean) / V
    print(f"Froude at the end {fr:.3f}, friction's loss {100 * loss:.2f} % of V")
    assert fr > 4.0, fr
    assert 0.01 < loss < 0.15, loss


def test_very_shallow_four_particles_deep():
    """D_a = dx / H = 0.25: a 0.2 m layer only 4 particles deep in a 4 m
    periodic friction reach (C_rough = 0.02, as cases/uniform_reach_tiny.toml),
    started as a plug at 1.3 m/s, 4 s (~8000 steps).

    Hard because: every particle is within two kernel lengths of the free
    surface or of the bed, so kernel truncation at the surface and the
    Lennard-Jones row act on the whole depth, and the friction band (within
    r0 of the bed) is a quarter of the water; the layer may break up into
    rows or lift off.  Bounds: density within 5 %: the hydrostatic part is
    only gH/c_s^2 = 0.4 %, but the bed row bounces on the Lennard-Jones row
    at |vy| up to ~0.3 m/s, and an impact at v' compresses by v'/c_s = 1.5 %;
    measured: 2-3.5 % all along the run, in the bed row, not growing.  KE within 1.1 x the energy budget
    (initial KE + gravity's work: friction and viscosity only remove
    energy), the depth (volume / length) within 5 % of 0.2 m and the mean
    velocity within (0, the free-acceleration value V0 + g S0 t)."""
    t0 = time.perf_counter()
    H, dx, V0 = 0.2, 0.05, 1.3
    sc = periodic_reach(4.0, H, dx, V0, 0.02, 2.1)
    mon = Monitor(new_sim(sc))
    depths, speeds = [], []

    def after(m, row):
        f = m.sim.fluid
        n = f.n_owned
        depths.append(float((f.mass[:n] / f.rho[:n]).sum()) / 4.0)
        speeds.append(float((f.mass[:n] * f.vx[:n]).sum() / f.mass[:n].sum()))

    mon.run(4.0, 0.05, after)
    print(summary(mon, t0), f"depth {min(depths):.4f}-{max(depths):.4f}, V {min(speeds):.3f}-{max(speeds):.3f}")
    mon.assert_stable(4.0, rho_bound=0.05)
    assert np.all(np.abs(np.array(depths) / H - 1) < 0.05), (min(depths), max(depths))
    gx = sc.physics.gravity_m_s2[0]
    assert min(speeds) > 0 and max(speeds) < V0 + gx * 4.0 + 1e-9
