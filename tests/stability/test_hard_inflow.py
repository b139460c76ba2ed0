"""Inflow made hard: the discharge quadrupled in mid-run."""
import time

import numpy as np
import pytest

from mpisph.scene import load
from conftest import ROOT
from stability_tools import Monitor, new_sim, summary


def short_channel(q, max_speed):
    """tests/channel_tiny.toml cut to 6 m (outflow at 6 m)."""
    sc = load(ROOT / "tests" / "channel_tiny.toml")
    sc.domain.x_max_m = 6.5
    sc.outflow.x_m = 6.0
    sc.walls.segments = [[-0.5, 0.0, 6.5, 0.0]]
    sc.inflow.discharge_m2s = q
    sc.physics.max_speed_m_s = max_speed
    sc.profiles.interval_s = 0.0
    return sc


def test_inflow_discharge_quadrupled_mid_run():
    """q = 0.5 m^2/s (U = 1.25 m/s through 4 rows) for 1.5 s, then set to
    q = 2 (U = 5 m/s) with ``Inflow.set_discharge`` and run 1.5 s more; 6 m
    channel at 1 % slope, friction bed, outflow at 6 m.

    Hard because: a fourfold jump of the inlet velocity sends a surge into the
    slower water downstream (a bore), the controlled zone switches from 1.25
    to 5 m/s in one step, and the layer schedule must restart so that the new
    layers neither pile onto nor leave a gap behind the last old one.
    c_s = 10 x 6 m/s.  Asserted: finite, nothing beyond the bed, density within
    10 % (U^2/c_s^2 = 0.7 %, but the zone's velocity jumps by dU = 3.75 m/s
    in one step: water hammer dU / c_s = 6.3 %, allowed 1.5 x; measured
    6.8 %); the kinetic energy below 1.1 x the Bernoulli head: the controlled
    zone sets velocities and its pressure pushes the water downstream, so
    the energy budget of stability_tools (closed systems) does not apply;
    instead each particle's KE is bounded by its mass times the total head
    at the inlet, U^2/2 + |g_y| eta_in, plus gravity's along-slope work
    g_x (x - x_in) and the drop |g_y| (eta_in - y), summed; the injected
    volume against time after the change has slope q = 2 within 1 % and
    stays within one layer of q t; the first new layer is dx from the last
    old one (within 1 %)."""
    t0 = time.perf_counter()
    sc = short_channel(0.5, 6.0)
    sim = new_sim(sc)
    inflow = next(e for e in sim.effects if e.name == "inflow")
    dx = sc.particles.dx_m
    heads = []
    g_x, g_y = sc.physics.gravity_m_s2
    eta_in = sc.inflow.bed_y_m + dx * (inflow.n_layer + 0.5)

    def head_bound(m, row, u):
        ff = m.sim.fluid
        nn = ff.n_owned
        h = 0.5 * u ** 2 + abs(g_y) * (2 * eta_in - ff.y[:nn]) + g_x * (ff.x[:nn] - sc.inflow.x_m)
        heads.append((row["t"], row["ke"], float((ff.mass[:nn] * h).sum())))

    mon = Monitor(sim)
    mon.run(1.5, 0.05, lambda m, r: head_bound(m, r, inflow.u))
    t_switch, layers_switch = sim.stepper.t, inflow.layers
    f = sim.fluid
    n = f.n_owned
    last_old_ids = inflow.first_id + (layers_switch - 1) * inflow.n_layer
    inflow.set_discharge(2.0, t_switch)
    assert inflow.discharge_m2s() == 2.0
    dx = sc.particles.dx_m
    rows = []
    spacing = []

    def after(m, row):
        head_bound(m, row, inflow.u)
        c = m.sim.counters()
        rows.append((m.sim.stepper.t, c["injected"] - layers_switch * inflow.n_layer))
        ff = m.sim.fluid
        nn = ff.n_owned
        ids = ff.id[:nn]
        if not spacing and np.any(ids == last_old_ids + inflow.n_layer):
            x_old = ff.x[:nn][ids == last_old_ids][0]
            x_new = ff.x[:nn][ids == last_old_ids + inflow.n_layer][0]
            spacing.append(x_old - x_new)

    mon.run(3.0, 0.02, after)
    print(summary(mon, t0), f"spacing at the switch {spacing[0] / dx:.6f} dx")
    mon.assert_stable(3.0, rho_bound=0.1, check_ke=False)
    ratio = max(ke / b for _, ke, b in heads if b > 0)
    print(f"max KE / head bound {ratio:.4f}")
    assert ratio < 1.1
    t = np.array([r[0] for r in rows]) - t_switch
    vol = np.array([r[1] for r in rows]) * dx * dx
    q_fit = np.polyfit(t, vol, 1)[0]
    print(f"injected rate after the switch {q_fit:.5f} m2/s")
    assert abs(q_fit / 2.0 - 1) < 0.01, q_fit
    assert np.all(np.abs(vol - 2.0 * t) <= inflow.n_layer * dx * dx + 1e-12)
    assert abs(spacing[0] / dx - 1) < 0.01, spacing      # measured 0.9976 dx: the first RK stage after the switch moves the old layer at the old U
    assert n > 0


def subcritical_channel(zone_dx):
    """6 m horizontal channel, friction bed, outflow at 6 m (a free overfall),
    full from the start: 0.6 m of water at U = q / H = 1.67 m/s, fed by the
    inflow at q = 1 m^2/s through 6 layers (Froude 0.69)."""
    from mpisph.scene import FluidBlock
    sc = short_channel(1.0, 4.0)
    sc.physics.gravity_m_s2 = [0.0, -9.81]
    sc.inflow.depth_m = 0.6
    sc.inflow.controlled_zone_dx = zone_dx
    sc.fluid = [FluidBlock(x_min_m=0.0, x_max_m=6.0, y_min_m=0.05, y_max_m=0.65, vx_m_s=1.0 / 0.6)]
    return sc


@pytest.mark.parametrize("zone_dx", [10.0, 0.0])
def test_subcritical_inflow_with_and_without_the_controlled_zone(zone_dx):
    """Hard because: in subcritical flow (Froude 0.69) waves run upstream
    from the overfall and from the inlet's own disturbance; the paper needs
    its controlled-velocity zone (~10 dx) there, or the water downstream
    pushes the freshly injected layers back.

    With the zone off (controlled_zone_dx = 0) the inlet keeps its minimum
    buffer of one kernel support (0.36 m, mpisph.effects.inflow): measured,
    that is enough for this inlet: no particle is pushed upstream of the inlet,
    |drho/rho0| peaks at 3.6 % in both, and the discharge in the first metre
    is 1.000 (zone on) and 0.99 (off) m^2/s at t = 4 s.  What the zone buys is
    a discharge at the inlet fixed by construction.  Asserted for both: the
    four stability checks (energy bound not applicable: the zone does work),
    no backflow past the inlet, and depth and discharge over the first metre
    within 3 % of the inflow's."""
    t0 = time.perf_counter()
    sc = subcritical_channel(zone_dx)
    sim = new_sim(sc)
    mon = Monitor(sim)
    dx = sc.particles.dx_m
    back = []

    def after(m, row):
        f = m.sim.fluid
        back.append(int(np.count_nonzero(f.x[:f.n_owned] < sc.inflow.x_m - 0.5 * dx)))

    mon.run(4.0, 0.05, after)
    print(summary(mon, t0))
    mon.assert_stable(4.0, rho_bound=0.05, check_ke=False)
    assert max(back) == 0
    f = sim.fluid
    n = f.n_owned
    first = (f.x[:n] >= 0.0) & (f.x[:n] < 1.0)
    vol = f.mass[:n][first] / f.rho[:n][first]
    depth, q = vol.sum(), (vol * f.vx[:n][first]).sum()
    print(f"zone {zone_dx} dx: first metre depth {depth:.4f} m, q {q:.4f} m2/s")
    assert abs(depth / 0.6 - 1) < 0.03 and abs(q / 1.0 - 1) < 0.03, (depth, q)
