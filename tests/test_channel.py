"""Open channel pieces: inflow discharge, the mass balance with outflow (exact in counts, 1e-12 in mass),
friction (E17) against Lennard-Jones walls alone."""
import numpy as np
import pytest

from mpisph.scene import load
from conftest import CASES

Q = 1.0


def run_channel(effects=None):
    """cases/channel_small.toml cut to 12 m and 8 s; records who passed x = 4 m,
    the balance counters and the channel's mean velocity every 0.05 s, and
    the depth-mean velocity along x at the end."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sc = load(CASES / "channel_small.toml")
    if effects is not None:
        sc.effects = effects
    sc.outflow.x_m = 12.0
    sc.domain.x_max_m = 12.5
    sc.walls.segments = [[-0.5, 0.0, 12.5, 0.0]]
    comm = world()
    sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
    f = sim.fluid
    passed = {}
    balance = []
    while sim.stepper.t < 8.0 - 1e-9:
        sim.run(t_end=min(8.0, sim.stepper.t + 0.05), write=False)
        n = f.n_owned
        for i in f.id[:n][f.x[:n] >= 4.0]:
            passed.setdefault(int(i), sim.stepper.t)
        c = sim.counters()
        balance.append((c["injected"], n, c["left"], c["injected_mass_kg"], f.mass[:n].sum(), c["left_mass_kg"],
                        sim.stepper.t, int(np.count_nonzero(f.x[:n] < 4.0)),
                        float((f.mass[:n] * f.vx[:n]).sum() / f.mass[:n].sum())))
    n = f.n_owned
    k = np.floor(f.x[:n]).astype(int)                   # 1 m bins
    ok = (k >= 0) & (k < 12)
    vx_x = np.bincount(k[ok], f.mass[:n][ok] * f.vx[:n][ok], 12) / np.bincount(k[ok], f.mass[:n][ok], 12)
    depth_x = np.bincount(k[ok], f.mass[:n][ok] / f.rho[:n][ok], 12)      # volume per 1 m bin
    return sc, sim, passed, balance, (vx_x, depth_x)


@pytest.fixture(scope="module")
def channel():
    return run_channel()


@pytest.fixture(scope="module")
def lj_channel():
    return run_channel(["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls", "inflow", "outflow"])


def rate(t, count):
    """Least-squares slope of a cumulative count against time."""
    return np.polyfit(np.asarray(t, float), np.asarray(count, float), 1)[0]


def test_discharge_through_a_section_matches_q(channel):
    """Continuity for the reach upstream of x = 4 m: the discharge through the
    section plus the rate at which the reach stores water equals q (1 %)."""
    sc, sim, passed, balance, _ = channel
    dx = sc.particles.dx_m
    times = np.array(sorted(passed.values()))
    # the front passed x = 4 m at about 1.6 s; from 3 s on the flow there is steady
    grid = np.arange(3.0, 8.0 + 1e-9, 0.05)
    count = np.searchsorted(times, grid, side="right")
    q_section = rate(grid, count) * dx * dx
    rows = [r for r in balance if r[6] >= 3.0 - 1e-9]
    q_storage = rate([r[6] for r in rows], [r[7] for r in rows]) * dx * dx
    assert abs((q_section + q_storage) / Q - 1) < 0.01, (q_section, q_storage)
    # the reach is nearly full: most of q passes the section
    assert abs(q_section / Q - 1) < 0.03, q_section


def test_injected_discharge_is_the_target(channel):
    sc, sim, _, balance, _ = channel
    inflow = next(e for e in sim.effects if e.name == "inflow")
    assert inflow.discharge_m2s() == pytest.approx(Q, rel=1e-12)
    c = sim.counters()
    dx = sc.particles.dx_m
    # layer k is due at k dx / U and injected at the first step starting at or after it
    layers = c["injected"] / inflow.n_layer
    assert layers == int(layers) and abs(layers - 8.0 * inflow.u / dx) <= 1
    # the injected volume against time over the whole run: its slope is q within 1 %
    t = [row[6] for row in balance]
    volume = [row[0] * dx * dx for row in balance]
    q_inj = rate(t, volume)
    assert abs(q_inj / Q - 1) < 0.01, q_inj
    # and at every moment the volume is q t within one layer
    assert np.all(np.abs(np.array(volume) - Q * np.array(t)) <= inflow.n_layer * dx * dx + 1e-12)


def test_mass_balance_is_exact(channel):
    """Injected = inside + left, exactly, in particles; in mass within 1e-12
    relative (the sums of many masses round); no id twice."""
    _, sim, _, balance, _ = channel
    for inj, inside, left, m_inj, m_in, m_left, *_ in balance:
        assert inj == inside + left
        assert m_in + m_left == pytest.approx(m_inj, rel=1e-12)
    assert balance[-1][2] > 0, "nothing reached the outlet"
    ids = np.sort(sim.fluid.id[:sim.fluid.n_owned])
    assert len(np.unique(ids)) == len(ids)


def test_friction_slows_the_flow_lennard_jones_alone_does_not():
    """Periodic reach started at 2.5 m/s: with Lennard-Jones walls alone the
    mean velocity grows by g S0 per second (no resistance, as the paper's
    Figure 2); with the friction wall it grows less and less."""
    means = {}
    for name, effects in (("lj", ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls"]),
                          ("friction", ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls", "friction"])):
        sc = load(CASES / "periodic_channel_small.toml")
        sc.effects = effects
        sc.walls.c_rough = 0.004
        sc.fluid[0].vx_m_s = 2.5
        from decomposition.comm import SlabDecomposition, world
        from mpisph.simulation import Simulation
        comm = world()
        sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
        f = sim.fluid
        v = []
        for t in (1.0, 2.0, 3.0):
            sim.run(t_end=t, write=False)
            v.append(np.mean(f.vx[:f.n_owned]))
        means[name] = np.array(v)
    g_s0 = 0.0980951
    lj = means["lj"]
    assert np.allclose(np.diff(lj), g_s0, rtol=0.1), lj        # free acceleration
    fr = means["friction"]
    assert fr[-1] < lj[-1] - 0.1 and np.diff(fr).max() < 0.5 * g_s0, fr


def test_sloped_channel_lennard_jones_alone_accelerates_friction_levels_off(channel, lj_channel):
    """The paper's Figures 2 and 3 in small.  Energy along the channel:
    d/dx (V^2 / 2g + H cos(theta)) = S0 - S_f.  With Lennard-Jones walls alone
    S_f = 0: the water gains S0 per metre and accelerates downstream, as
    without any resistance; the friction wall takes most of that away.  The
    channel's mean velocity ends above the friction case's.  (Once the 12 m
    channel is full its mean velocity is steady in both cases: the
    acceleration shows along x, not in time. The quantitative stress balance is in
    tests/test_uniform_flow.py.)"""
    sc = channel[0]
    gx, gy = sc.physics.gravity_m_s2
    g, s0, cos = np.hypot(gx, gy), gx / -gy, -gy / np.hypot(gx, gy)
    x = np.arange(12) + 0.5
    reach = (x > 2) & (x < 11)                 # past the controlled zone, before the outlet
    slope = {}
    for name, run in (("friction", channel), ("lj", lj_channel)):
        v, depth = run[4]
        energy = v ** 2 / (2 * g) + depth * cos
        slope[name] = np.polyfit(x[reach], energy[reach], 1)[0]
    # Lennard-Jones alone: no resistance, the energy grows at least at gravity's
    # rate (measured 1.7 S0 at 8 s: the channel is still filling, and the
    # unsteady term adds to it); the friction wall takes most of that away
    # (measured 0.7 S0, the same unsteady term included).
    assert slope["lj"] > 0.8 * s0, slope
    assert slope["friction"] < 0.6 * slope["lj"], slope
    v_fric = np.array([r[8] for r in channel[3]])
    v_lj = np.array([r[8] for r in lj_channel[3]])
    assert v_lj[-1] > v_fric[-1] + 0.05


def test_a_velocity_profile_at_the_inlet_carries_q_row_by_row():
    """inflow.row_speeds_m_s (4 rows, shape 1 : 2 : 3 : 4, scaled to q = 1):
    each row enters at its own speed with its particles dx apart, the rows
    together carry q (1 %), ids are unique, and the controlled zone holds
    each row at its speed."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sc = load(CASES / "channel_small.toml")
    sc.inflow.row_speeds_m_s = [1.0, 2.0, 3.0, 4.0]
    sc.inflow.depth_m = 0.4
    sc.physics.max_speed_m_s = 5.0
    sc.time.end_s = 2.0
    sim = Simulation(sc, SlabDecomposition.factory(world()), None, log=None)
    inflow = next(e for e in sim.effects if e.name == "inflow")
    dx = sc.particles.dx_m
    u = np.array(inflow.u_rows)
    assert u == pytest.approx(np.array([1, 2, 3, 4]) * Q / (dx * 10)) and inflow.discharge_m2s() == pytest.approx(Q)
    sim.run(t_end=2.0, write=False)
    f = sim.fluid
    n = f.n_owned
    ids = f.id[:n]
    assert len(np.unique(ids)) == n
    c = sim.counters()
    assert abs(c["injected"] * dx * dx / (Q * 2.0) - 1) < 0.01 + inflow.n_layer * dx * dx / (Q * 2.0)
    # row r's k-th particle is due at k dx / u_r: by t = 2 s, 2 u_r / dx of them, within one
    assert all(abs(k - 2.0 * ur / dx) <= 1 for k, ur in zip(inflow.counts, u))
    row = (ids - inflow.first_id) % inflow.n_layer
    zone = f.x[:n] < inflow.x_zone_end
    for r in range(4):
        sel = zone & (row == r)
        assert sel.any() and np.all(f.vx[:n][sel] == u[r])
        xs = np.sort(f.x[:n][sel])
        assert np.allclose(np.diff(xs), dx, rtol=1e-9)


def test_outflow_buffer_lets_a_supercritical_channel_leave_without_drawdown():
    """Supercritical water (Fr about 1.3) cannot feel its outlet, so the depth
    and velocity just upstream of it must be those of the reach upstream.
    The outlet of cases/channel_small.toml (the Manning bed, n 0.022) at
    10 m with the outflow buffer (effects.outflow): over 17-20 s (the front
    passed 10 m at about 4 s), the last metre before the buffer holds the
    depth and speed of 3-6 m within 8 % (measured 2026-12-19 on one numba
    thread: -4.8 % and +5.2 %).  The negative control is the plain outlet
    (buffer 0), measured in docs/log/channels.md: the same channel with its
    outlet at 12 m had 0.83 of the depth of 3-6 m in its last metre and
    flowed 18 % faster there, and with its outlet at 10 m it stopped at
    4.7 s on a particle driven through the bed at the outlet."""
    import numba
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sc = load(CASES / "channel_small.toml")
    sc.effects = [e if e != "friction" else "manning_friction" for e in sc.effects]
    sc.walls.manning_n = 0.022
    sc.outflow.x_m, sc.outflow.buffer_m = 10.0, 0.45
    sc.domain.x_max_m = 10.5
    sc.walls.segments = [[-0.5, 0.0, 10.5, 0.0]]
    sim = Simulation(sc, SlabDecomposition.factory(world()), None, log=None)
    f = sim.fluid
    depth, speed = [], []
    threads = numba.get_num_threads()
    numba.set_num_threads(1)            # the realisation measured in docs/log/channels.md
    while sim.stepper.t < 20.0 - 1e-9:
        sim.run(t_end=min(20.0, sim.stepper.t + 0.1), write=False)
        if sim.stepper.t > 17.0:
            n = f.n_owned
            k = np.floor(f.x[:n]).astype(int)
            ok = (k >= 0) & (k < 10)
            vol = np.bincount(k[ok], f.mass[:n][ok] / f.rho[:n][ok], 10)
            mom = np.bincount(k[ok], f.mass[:n][ok] * f.vx[:n][ok], 10) / np.bincount(k[ok], f.mass[:n][ok], 10)
            depth.append(vol)
            speed.append(mom)
    numba.set_num_threads(threads)
    h, u = np.mean(depth, 0), np.mean(speed, 0)
    assert sim.counters()["left"] > 1500                    # water has been leaving for 15 s (q = 100 per s)
    up_h, up_u = h[3:6].mean(), u[3:6].mean()
    assert abs(h[8] / up_h - 1) < 0.08 and abs(u[8] / up_u - 1) < 0.08, (h, u)
