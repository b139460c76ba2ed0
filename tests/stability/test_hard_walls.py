"""Hard wall cases: particles started on the Lennard-Jones singularity, and a
dam break that hits the end wall and overturns."""
import math
import time

import pytest

from mpisph.scene import load
from conftest import CASES
from stability_tools import Monitor, new_sim, summary

G = 9.81


def near_wall_tank(gap_over_r0):
    """Water at rest 0.4 m deep filling a tank (dx = 0.05, 20 x 8 = 160
    particles): its bottom row and outer columns ``gap_over_r0`` r0 from the
    bed and the side walls (the tank is 19 dx + 2 gap wide)."""
    sc = load(CASES / "still_water.toml")
    sc.effects = ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls"]
    dx = sc.particles.dx_m
    gap = gap_over_r0 * sc.r0
    width = 19 * dx + 2 * gap
    sc.walls.segments = [[0.0, 0.8, 0.0, 0.0], [0.0, 0.0, width, 0.0], [width, 0.0, width, 0.8]]
    sc.domain.x_max_m = width + 0.2
    b = sc.fluid[0]
    b.x_min_m = gap - dx / 2
    b.x_max_m = b.x_min_m + 20 * dx
    b.y_min_m = gap - dx / 2
    b.y_max_m = b.y_min_m + 0.4
    sc.physics.max_speed_m_s = math.sqrt(G * 0.4)
    return sc


def test_particles_started_one_percent_of_r0_from_a_wall():
    """The bottom row and outer columns of a block start 0.01 r0 from the bed
    and the side walls, on the E6 singularity.

    Hard because: E6 holds d0 ((r0/r)^2 - 1)^2 / 4 per unit mass and wall
    particle there (~1e8 J/kg at 0.01 r0, ~1e7 at r_floor = 0.02 r0); taken
    at face value it throws those particles into the water at km/s
    (test_singular_start_without_clearing_blows_up below).  The method's
    answer (geometry.clear_wall_layer, walls.start_gap_over_r0 = 0.9): a
    start inside the wall layer is an initial-state defect that no flow can
    produce -- the barrier is what stops particles -- so the start moves
    such particles out to 0.9 r0 from every wall particle (mass and ids
    kept) and says so.  Asserted: exactly the 34 particles of the bottom
    row and outer columns moved, all now >= 0.9 r0 from every wall particle;
    then, over 0.3 s, the case's own bounds: density within 10 % (measured
    4.9 %, against 3.8 % for the control below: the moved particles keep up
    to ~0.04 d0 of E6 potential and sit 0.1 dx under the next row), KE
    within the energy budget, finite, nothing beyond a wall."""
    import numpy as np
    t0 = time.perf_counter()
    sc = near_wall_tank(0.01)
    sim = new_sim(sc)
    assert sim.moved_from_walls[0] == 20 + 2 * 8 - 2
    f, w = sim.fluid, sim.walls_global
    n = f.n_owned
    r = np.hypot(f.x[:n, None] - w.x[None], f.y[:n, None] - w.y[None])
    assert r.min() >= 0.9 * sc.r0 * (1 - 1e-9)
    mon = Monitor(sim)
    mon.run(0.3, 0.02)
    print(summary(mon, t0))
    mon.assert_stable(0.3, rho_bound=0.1)


def test_singular_start_without_clearing_blows_up():
    """What the clearing prevents: with walls.start_gap_over_r0 = 0 the same
    start keeps its 1e7 J/kg and, within 2e-4 s, either compresses the water
    by over 10 % or trips the blow-up guard (measured before the clearing
    existed: particles at ~1e4 m/s within 10 steps, > 60 % compression)."""
    from mpisph.guard import BlowUp
    sc = near_wall_tank(0.01)
    sc.walls.start_gap_over_r0 = 0.0
    sim = new_sim(sc)
    assert sim.moved_from_walls[0] == 0
    mon = Monitor(sim)
    try:
        mon.run(2e-4, 1e-5)
    except BlowUp:
        return
    assert mon.max_rho_dev() > 0.1 or not all(r["finite"] for r in mon.rows)


def test_particles_started_at_r0_from_a_wall_control():
    """Control for the case above: the same water one r0 from the walls (zero
    E6 potential at the start) stays at rest over 0.3 s: density within 5 %
    (gH/c_s^2 = 1 %, plus the bed row settling into the Lennard-Jones layer
    at up to 0.4 m/s, 0.4 / c_s = 2 %; measured 3.8 %), KE within the energy budget, which here is only the
    settling into the Lennard-Jones layer and the elastic energy."""
    t0 = time.perf_counter()
    sc = near_wall_tank(1.0)
    mon = Monitor(new_sim(sc))
    mon.run(0.3, 0.02)
    print(summary(mon, t0))
    mon.assert_stable(0.3, rho_bound=0.05)


@pytest.mark.parametrize("pair_float", ["float64", "float32"])
def test_dam_break_impact_and_overturning(pair_float):
    """cases/dam_break.toml at dx = a/12.5 = 0.02 m (312 particles), run to
    t = 1.0 s (T = t sqrt(2g/a) = 8.9): the surge hits the end wall at
    T ~ 3.4, runs up it, overturns and falls back as a plunging jet onto
    the flow, then a bore travels back.

    Hard because: impact pressure ~ rho c_s u (u ~ 2 sqrt(g a) ~ 3 m/s),
    jets and a thin runup sheet with few neighbours, a plunging jet that
    closes on the water, particles driven against a corner of two walls.
    The walls are raised to 1.4 m so that the runup stays inside the tank.
    Bounds: density within 15 %: an impact at speed u compresses by
    rho c_s u / (rho0 c_s^2) = u / c_s (water hammer), and the scene's
    max_speed (2 sqrt(2 g a) = 4.4 m/s, c_s = 44 m/s) gives 10 %; the
    corner where the surge meets bed and end wall together is allowed
    half as much again (measured: 10.7 % there, at t = 0.45 s); KE below 1.1 x the potential
    energy released (plus the elastic energy); finite; nothing beyond a wall.
    Also with the float32 pair loop (particles.pair_float), to the same bounds."""
    t0 = time.perf_counter()
    sc = load(CASES / "dam_break.toml")
    sc.particles.pair_float = pair_float
    sc.particles.dx_m = 0.02
    sc.walls.dxc_m = 0.008
    b = sc.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = 0.01, 0.25, 0.01, 0.49      # 12 x 24 at dx = 0.02
    sc.domain.y_max_m = 1.5
    sc.walls.segments = [[0.0, 1.4, 0.0, 0.0], [0.0, 0.0, 1.25, 0.0], [1.25, 0.0, 1.25, 1.4]]
    mon = Monitor(new_sim(sc))
    x_front = []
    mon.run(1.0, 0.01, lambda m, r: x_front.append(float(m.sim.fluid.x[:m.sim.fluid.n_owned].max())))
    print(summary(mon, t0))
    mon.assert_stable(1.0, rho_bound=0.15)
    # it did hit the end wall (the front within 2 dx of x = 1.25)
    assert max(x_front) > 1.25 - 2 * sc.particles.dx_m
