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


@pytest.mark.xfail(strict=True, reason=(
    "E6 at 0.01 r0 holds ~1e8 J/kg (sqrt(2U) = 14 km/s): the particles are shot into the water at "
    "~1e4 m/s within 10 steps and compress it by > 60 % (density bound, or the run's own blow-up "
    "guard); run on in 50-step chunks, vmax reached 1.4e5 m/s, KE ~ 100 x the energy available, "
    "because the force condition dt = force_coef sqrt(h/|a|) takes h as the length scale while the "
    "E6 force varies over r (0.01-0.1 r0).  Needs a method decision (a wall-distance dt condition "
    "and/or a bounded E6 potential), not a bound change"))
def test_particles_started_one_percent_of_r0_from_a_wall():
    """The bottom row and left column of a block start 0.01 r0 from the bed
    and the left wall (r_floor = 0.02 r0, so the nearest wall particles act
    with the floored force; the others at 0.1-0.5 r0 with (r0/r)^4).

    Hard because: the E6 force there is ~1e10 m/s^2 and its potential
    d0 ((r0/r)^2 - 1)^2 / 4 up to ~1e8 J/kg; the run must stay finite, keep
    every particle inside, and (energy) KE can never exceed that potential
    plus gravity's work, whatever the time step does.  Density bound 10 %:
    the ejected particles move far above c_s, so no tighter bound is physical.
    Run for 2e-4 s, sampled every 1e-5 s (the time step is ~1e-7 s)."""
    t0 = time.perf_counter()
    sc = near_wall_tank(0.01)
    mon = Monitor(new_sim(sc))
    mon.run(2e-4, 1e-5)
    print(summary(mon, t0))
    mon.assert_stable(2e-4, rho_bound=0.1)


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


def test_dam_break_impact_and_overturning():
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
    energy released (plus the elastic energy); finite; nothing beyond a wall."""
    t0 = time.perf_counter()
    sc = load(CASES / "dam_break.toml")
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
