"""Inflow made hard: the discharge quadrupled in mid-run."""
import time

import numpy as np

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
