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


def test_still_water_100k_steps_with_reinit_does_not_drift():
    """A 0.6 m x 0.3 m tank (dx = 0.05, 66 particles, 6 deep), hydrostatic
    re-initialisation every 200 steps, initial damping for the first second,
    100 000 steps (~75 s simulated).

    Hard because: the re-initialisation resets density from the column's
    detected surface every 200 steps, 500 times; any bias in the surface,
    in the column volume or in the reset compounds into a drift of depth or
    pressure, and 1e5 steps of RK3 with the Lennard-Jones walls accumulate
    rounding and integration error.

    What needed fixing (the method, mpisph/effects/density.py): with the
    literal surface, top particle + dx/2 (``level_weight = 0``), the top
    sank 0.283 -> 0.248 m and the bed pressure (fit p(0)) fell 3171 -> 2597
    Pa from 10k to 100k steps, still sinking at the end: each reset took
    away the margin of pressure the lattice holds its spacing with.  The
    surface now carries a common offset that follows that margin
    (``level_weight`` = 0.1; measured here: offset 9.2 mm, top 0.2908 ->
    0.2901 -> 0.2887 m over the first 10 %, steps 40-50k and the last 10 %,
    bed pressure +0.04 % from 40-50k to the end).  A weight of 1 (the offset
    that keeps the volume at each reset) held this tank too, but scattered
    the pressure under the splash of the next case between -3.5 and 2 times
    hydrostatic; a per-column volume-keeping surface, 0.46-4.3 times.

    Asserted (level_weight 0.1): the mean depth (liquid volume / water width), first 10 % of
    the run against the last 10 %, within 1 %; the top particle's height and
    the bed-row pressure, after the starting square lattice has relaxed
    (steps 40-50k against 90-100k), within 1 % (of H, and of itself), and
    the top over the whole run within 5 % of H; the bed pressure hydrostatic
    below the surface (top particle + dx/2 + the offset) within 5 %; every
    sample finite, inside, density within 5 % (gH/c_s^2 = 1 %, plus the bed
    row settling into the Lennard-Jones layer in the first second); KE
    within the energy budget (settling + elastic energy + what the density
    resets add) at every sample; and max |v| at the end below 0.05 sqrt(gH)."""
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
    k = len(depth) // 10                                 # samples per 10 % of the run
    d_first, d_last = np.mean(depth[:k]), np.mean(depth[-k:])
    settled = slice(4 * k, 5 * k)                        # steps 40-50k: the lattice has relaxed
    p_first, p_last = np.mean(p_bed[settled]), np.mean(p_bed[-k:])
    offset = next(e for e in sim.effects if e.name == "hydrostatic_reinit").offset
    print(f"depth {d_first:.5f} -> {d_last:.5f} ({d_last / d_first - 1:+.2e}), "
          f"bed pressure 40-50k {p_first:.1f} -> {p_last:.1f} Pa ({p_last / p_first - 1:+.2e}), "
          f"surface offset {offset * 1e3:.2f} mm, t = {sim.stepper.t:.2f} s")
    t_first, t_set, t_last = np.mean(top[:k]), np.mean(top[settled]), np.mean(top[-k:])
    print(f"top particle {t_first:.4f} -> {t_set:.4f} (40-50k) -> {t_last:.4f} m")
    assert abs(d_last / d_first - 1) < 0.01
    assert abs(t_last - t_set) < 0.01 * H                # the geometric surface does not sink either
    assert abs(t_last - t_first) < 0.05 * H              # ... beyond the lattice's relaxation
    assert abs(p_last / p_first - 1) < 0.01
    # and it is the hydrostatic pressure below the surface the reset used
    y_bed = float(f.y[:f.n_owned][f.y[:f.n_owned] < 1.5 * dx].mean())
    assert abs(p_last / (1000 * G * (t_last + dx / 2 + offset - y_bed)) - 1) < 0.05
    assert mon.rows[-1]["vmax"] < 0.05 * math.sqrt(G * H)


@pytest.mark.parametrize("weight", [0.1, 0.0])
def test_splash_reinit_uses_the_lowest_surface(weight):
    """A 0.2 m layer (dx = 0.025, 40 x 8) with a detached blob (8 x 4) 0.3 m
    above it, over the middle columns; hydrostatic re-initialisation every 10
    steps; 0.6 s: the blob falls (~0.22 s), hits, splashes.

    Hard because: the columns under the blob hold two free surfaces; the
    re-initialisation must use the lowest one (docs/method.md section 4) -- using
    the highest would add rho0 g (0.3 + 0.1) to the pressure under the blob,
    three times the hydrostatic value at mid-depth -- and through the impact
    and splash the surfaces merge, break and re-form.  Asserted, with the
    surface offset (level_weight 0.1) and without it (0): right after each re-initialisation while the blob is in the air,
    mid-depth pressure under the blob equals rho0 g (eta_low + offset - z)
    within 10 % (eta_low the layer's top particle there + dx/2, offset the
    common offset of the surfaces, 0 without it; between
    re-initialisations the released lattice rings acoustically with period
    ~4H/c_s = 0.03 s, so the pressure is only hydrostatic right after a
    reset); through the whole run finite,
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
    sc.hydrostatic_reinit.level_weight = weight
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
                offset = hook.__self__.offset
                p_ref = 1000 * G * (eta_low + offset - y[mid])
                checked.append((stepper.t, float(pressure(sc, rho[mid]).mean() / p_ref.mean())))
        wrapped.__self__ = hook.__self__
        return wrapped

    st = sim.stepper
    st.owned_hooks = [check_after_reinit(h) if h.__self__.name == "hydrostatic_reinit" else h for h in st.owned_hooks]
    mon.run(0.6, 0.01)
    print(summary(mon, t0), weight, "p/p_hydro(low surface) under the blob:",
          f"{min(c[1] for c in checked):.4f}-{max(c[1] for c in checked):.4f} over {len(checked)} samples")
    mon.assert_stable(0.6, rho_bound=0.03)
    assert len(checked) >= 10
    for t, ratio in checked:
        assert abs(ratio - 1) < 0.1, (t, ratio)
