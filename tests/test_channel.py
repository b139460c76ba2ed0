"""Open channel pieces: inflow discharge, exact mass balance with outflow,
friction (E17) against Lennard-Jones walls alone."""
import numpy as np
import pytest

from mpisph.scene import load
from conftest import CASES

Q = 1.0


@pytest.fixture(scope="module")
def channel():
    """cases/channel_small.toml cut to 12 m and 8 s; records who passed x = 4 m."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sc = load(CASES / "channel_small.toml")
    sc.outflow.x_m = 12.0
    sc.domain.x_max_m = 12.5
    sc.walls.segments = [[-0.5, 0.0, 12.5, 0.0]]
    comm = world()
    sim = Simulation(sc, lambda *a: SlabDecomposition(comm, *a), None, log=None)
    f = sim.fluid
    passed = {}
    balance = []
    while sim.stepper.t < 8.0 - 1e-9:
        sim.run(t_end=min(8.0, sim.stepper.t + 0.05), write=False)
        n = f.n_owned
        for i in f.id[:n][f.x[:n] >= 4.0]:
            passed.setdefault(int(i), sim.stepper.t)
        c = sim.counters()
        balance.append((c["injected"], n, c["left"], c["injected_mass_kg"], f.mass[:n].sum(), c["left_mass_kg"]))
    return sc, sim, passed, balance


def test_discharge_through_a_section_matches_q(channel):
    sc, sim, passed, _ = channel
    dx = sc.particles.dx_m
    times = np.array(sorted(passed.values()))
    t0, t1 = 3.0, 8.0                    # the front passed x = 4 m at about 1.6 s
    k = np.count_nonzero((times > t0) & (times <= t1))
    q_sim = k * dx * dx / (t1 - t0)
    assert abs(q_sim / Q - 1) < 0.02, q_sim


def test_injected_discharge_is_the_target(channel):
    sc, sim, _, _ = channel
    inflow = next(e for e in sim.effects if e.name == "inflow")
    assert inflow.discharge_m2s() == pytest.approx(Q, rel=1e-12)
    c = sim.counters()
    dx = sc.particles.dx_m
    # layer k is due at k dx / U and injected at the first step starting at or after it
    layers = c["injected"] / inflow.n_layer
    assert layers == int(layers) and abs(layers - 8.0 * inflow.u / dx) <= 1
    # volume injected over the time it covers: q within 1 %
    q_inj = c["injected"] * dx * dx / (layers * inflow.period)
    assert abs(q_inj / Q - 1) < 0.01


def test_mass_balance_is_exact(channel):
    _, sim, _, balance = channel
    for inj, inside, left, m_inj, m_in, m_left in balance:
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
        sim = Simulation(sc, lambda *a: SlabDecomposition(comm, *a), None, log=None)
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
