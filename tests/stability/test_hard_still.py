"""Hard still-water cases: 100 000 steps with hydrostatic re-initialisation,
and splashing (several free surfaces in one column)."""
import math
import time

import numpy as np
import pytest

from mpisph.scene import load
from conftest import CASES
from stability_tools import Monitor, new_sim, summary

G = 9.81


def tank(width, depth, dx, effects):
    """cases/still_water.toml resized: water ``depth`` deep filling a tank ``width`` wide."""
    sc = load(CASES / "still_water.toml")
    sc.effects = effects
    sc.particles.dx_m, sc.walls.dxc_m = dx, 0.4 * dx
    sc.walls.segments = [[0.0, 2 * depth, 0.0, 0.0], [0.0, 0.0, width, 0.0], [width, 0.0, width, 2 * depth]]
    sc.domain.x_min_m, sc.domain.x_max_m, sc.domain.y_max_m = -0.1, width + 0.1, 4 * depth
    sc.walls.d0_m2_s2 = 3 * G * depth          # as still_water.toml: 3 g H
    sc.physics.max_speed_m_s = math.sqrt(G * depth)
    b = sc.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = dx / 2, width - dx / 2, dx / 2, dx / 2 + depth
    return sc


def pressure(sc, rho):
    rho0, gamma = sc.particles.rho0_kg_m3, sc.physics.gamma
    return rho0 * sc.c_s ** 2 / gamma * ((rho / rho0) ** gamma - 1)      # E3


@pytest.mark.xfail(strict=True, reason=(
    "hydrostatic re-initialisation drifts: over 100k steps (70 s) the top particle sinks from "
    "0.290 to 0.247 m (0.85 dx) and the bed-row pressure falls 3085 -> 2140 Pa (-31 %, first vs "
    "last 10 %) while sum m/rho stays at 0.300 m (+0.1 %).  Without the re-initialisation the "
    "same tank holds its surface at 0.294 m and its bed pressure constant (5221 Pa, above "
    "hydrostatic).  Each reset lowers the pressure to rho0 g (eta - z) with eta = top particle + "
    "dx/2, which no longer holds the particles at their spacing; the column compacts, eta drops, "
    "the next reset lowers it further: density is decoupled from the particle positions.  Tried "
    "(2026-12-14): eta chosen so that each column keeps its volume sum m/rho -- holds this tank "
    "(top 0.2874 m constant from 40k to 100k steps, bed pressure +0.3 %) after a one-time 7.5 mm "
    "settling, but the level then follows each column's mean compression, amplified by "
    "c_s^2 / (g H) ~ 100: in the splash case below the mid-depth pressure differed between columns "
    "by 0.46-4.3x; rejected"))
def test_still_water_100k_steps_with_reinit_does_not_drift():
    """A 0.6 m x 0.3 m tank (dx = 0.05, 66 particles, 6 deep), hydrostatic
    re-initialisation every 200 steps, initial damping for the first second,
    100 000 steps (~75 s simulated).

    Hard because: the re-initialisation resets density from the column's
    detected surface every 200 steps, 500 times; any bias in the surface
    (top particle + dx/2), in the column volume or in the reset compounds
    into a drift of depth or pressure, and 1e5 steps of RK3 with the
    Lennard-Jones walls accumulate rounding and integration error.  Asserted:
    mean depth (liquid volume / water width), the top particle's height
    (within 1 % of H) and bottom-row pressure, first
    10 % of the run against the last 10 %, within 1 %; every sample finite,
    inside, density within 5 % (gH/c_s^2 = 1 %, plus the bed row settling
    into the Lennard-Jones layer in the first second: measured 3.3 %); KE within the energy budget
    (settling + elastic energy + what the density resets add) at every sample; and max |v| at the end
    below 0.05 sqrt(gH)."""
    t0 = time.perf_counter()
    W, H, dx = 0.6, 0.3, 0.05
    sc = tank(W, H, dx, ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls",
                         "initial_damping", "hydrostatic_reinit"])
    sim = new_sim(sc)
    mon = Monitor(sim)
    f = sim.fluid
    ncols = int(round((W - dx) / dx))
    depth, p_bed, top = [], [], []
    steps, chunk = 100_000, 1000
    while sim.stepper.step_count < steps:
        sim.run(t_end=1e9, max_steps=sim.stepper.step_count + chunk, write=False)
        mon.sample()
        n = f.n_owned
        depth.append(float((f.mass[:n] / f.rho[:n]).sum()) / (ncols * dx))
        bed = f.y[:n] < 1.5 * dx
        p_bed.append(float(pressure(sc, f.rho[:n][bed]).mean()))
        top.append(float(f.y[:n].max()))
    print(summary(mon, t0))
    assert sim.stepper.step_count == steps
    for r in mon.rows:
        assert r["finite"] and r["crossed"] == 0, r
        assert r["rho_dev"] < 0.05, r
        assert r["ke"] <= 1.1 * max(r["available"], 1e-9), r
    k = len(depth) // 10
    d_first, d_last = np.mean(depth[:k]), np.mean(depth[-k:])
    p_first, p_last = np.mean(p_bed[:k]), np.mean(p_bed[-k:])
    print(f"depth {d_first:.5f} -> {d_last:.5f} ({d_last / d_first - 1:+.2e}), "
          f"bed pressure {p_first:.1f} -> {p_last:.1f} Pa ({p_last / p_first - 1:+.2e}), t = {sim.stepper.t:.2f} s")
    t_first, t_last = np.mean(top[:k]), np.mean(top[-k:])
    print(f"top particle {t_first:.4f} -> {t_last:.4f} m")
    assert abs(d_last / d_first - 1) < 0.01
    assert abs(t_last - t_first) < 0.01 * H              # the geometric surface does not sink either
    assert abs(p_last / p_first - 1) < 0.01
    # and it is the hydrostatic pressure of that depth (the bed row sits near dx above the bed)
    y_bed = float(f.y[:f.n_owned][f.y[:f.n_owned] < 1.5 * dx].mean())
    assert abs(p_last / (1000 * G * (d_last - y_bed)) - 1) < 0.05
    assert mon.rows[-1]["vmax"] < 0.05 * math.sqrt(G * H)


def test_splash_reinit_uses_the_lowest_surface():
    """A 0.2 m layer (dx = 0.025, 40 x 8) with a detached blob (8 x 4) 0.3 m
    above it, over the middle columns; hydrostatic re-initialisation every 10
    steps; 0.6 s: the blob falls (~0.22 s), hits, splashes.

    Hard because: the columns under the blob hold two free surfaces; the
    re-initialisation must use the lowest one (METHOD.md section 4) -- using
    the highest would add rho0 g (0.3 + 0.1) to the pressure under the blob,
    three times the hydrostatic value at mid-depth -- and through the impact
    and splash the surfaces merge, break and re-form.  Asserted: right after each
    re-initialisation while the blob is in the air, mid-depth pressure under
    the blob equals rho0 g (eta_low - z) within 10 % (eta_low the layer's top
    particle there + dx/2; between re-initialisations the released lattice
    rings acoustically with period ~4H/c_s = 0.03 s, so the pressure is only
    hydrostatic right after a reset); through the whole run finite,
    inside, density within 3 % (3 x gH/c_s^2 with c_s = 28 m/s from
    max_speed = sqrt(2 g 0.3 + g H); measured 0.8 % through the impact),
    KE within 1.1 x the energy budget (the blob's fall, the
    settling, and the elastic energy the resets add)."""
    t0 = time.perf_counter()
    W, H, dx = 1.0, 0.2, 0.025
    sc = tank(W, H, dx, ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls",
                         "hydrostatic_reinit"])
    sc.physics.max_speed_m_s = math.sqrt(2 * G * 0.3 + G * H)
    sc.hydrostatic_reinit.period_steps = 10
    from mpisph.scene import FluidBlock
    b0 = sc.fluid[0]
    y_blob = b0.y_max_m + 0.3
    sc.fluid.append(FluidBlock(x_min_m=0.4, x_max_m=0.6, y_min_m=y_blob, y_max_m=y_blob + 0.1))
    sc.walls.segments = [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, W, 0.0], [W, 0.0, W, 1.0]]
    sc.domain.y_max_m = 1.2
    sim = new_sim(sc)
    mon = Monitor(sim)
    checked = []
    n_layer = 40 * 8

    def check_after_reinit(hook):
        def wrapped(stepper):
            hook(stepper)
            if stepper.step_count % sc.hydrostatic_reinit.period_steps:
                return
            f = stepper.fluid
            n = f.n_owned
            x, y, rho = f.x[:n], f.y[:n], f.rho[:n]
            blob = f.id[:n] >= n_layer
            under = (x > 0.45) & (x < 0.55) & ~blob
            eta_low = y[under].max() + dx / 2                  # the layer's own surface there
            if y[blob].min() > eta_low + 3 * dx:               # the blob is still in the air above it
                mid = under & (np.abs(y - 0.5 * eta_low) < dx)
                p_ref = 1000 * G * (eta_low - y[mid])
                checked.append((stepper.t, float(pressure(sc, rho[mid]).mean() / p_ref.mean())))
        wrapped.__self__ = hook.__self__
        return wrapped

    st = sim.stepper
    st.owned_hooks = [check_after_reinit(h) if h.__self__.name == "hydrostatic_reinit" else h for h in st.owned_hooks]
    mon.run(0.6, 0.01)
    print(summary(mon, t0), "p/p_hydro(low surface) under the blob:",
          f"{min(c[1] for c in checked):.4f}-{max(c[1] for c in checked):.4f} over {len(checked)} samples")
    mon.assert_stable(0.6, rho_bound=0.03)
    assert len(checked) >= 10
    for t, ratio in checked:
        assert abs(ratio - 1) < 0.1, (t, ratio)
