"""Uniform flow in a friction periodic reach: steady state, E7 stress balance,
and the exact momentum budget of the wall forces."""
import math

import numpy as np
import pytest

from mpisph.scene import load
from conftest import CASES


@pytest.fixture(scope="module")
def reach():
    """cases/uniform_reach_tiny.toml for 60 s on one rank, sampled every 0.5 s."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sc = load(CASES / "uniform_reach_tiny.toml")
    comm = world()
    sim = Simulation(sc, lambda *a: SlabDecomposition(comm, *a), None, log=None)
    f = sim.fluid
    rows = []
    n = f.n_owned
    p0 = float((f.mass[:n] * f.vx[:n]).sum())
    t = 0.0
    while t < sc.time.end_s - 1e-9:
        t = min(sc.time.end_s, t + 0.5)
        sim.run(t_end=t, write=False)
        c = sim.counters()
        n = f.n_owned
        m = f.mass[:n]
        rows.append(dict(t=sim.stepper.t, V=float((m * f.vx[:n]).sum() / m.sum()), P=float((m * f.vx[:n]).sum()),
                         H=float((m / f.rho[:n]).sum()) / (sc.domain.x_max_m - sc.domain.x_min_m),
                         I_fric=c["friction_impulse_x_N_s_m"], I_wall=c["wall_impulse_x_N_s_m"]))
    return sc, sim, p0, rows


def quarter(rows, k):
    """Rows of the k-th quarter (0..3) of the run."""
    t_end = rows[-1]["t"]
    return [r for r in rows if k * t_end / 4 < r["t"] <= (k + 1) * t_end / 4 + 1e-9]


def test_momentum_budget_is_exact(reach):
    """P(t) - P(0) = gravity's impulse + friction's + the Lennard-Jones row's:
    pressure and viscosity are pairwise antisymmetric, so nothing else acts."""
    sc, sim, p0, rows = reach
    f = sim.fluid
    g_x = sc.physics.gravity_m_s2[0]
    mass = float(f.mass[:f.n_owned].sum())
    for r in rows:
        budget = r["P"] - p0 - mass * g_x * r["t"] - r["I_fric"] - r["I_wall"]
        assert abs(budget) < 1e-9 * mass * g_x * r["t"], (r["t"], budget)


def test_reach_reaches_steady_uniform_flow(reach):
    """The mean velocity changes by under 1 % over the last quarter."""
    _, _, _, rows = reach
    v3 = np.mean([r["V"] for r in quarter(rows, 2)])
    v4 = np.mean([r["V"] for r in quarter(rows, 3)])
    assert abs(v4 / v3 - 1) < 0.01, (v3, v4)
    h4 = [r["H"] for r in quarter(rows, 3)]
    assert np.ptp(h4) < 0.01 * np.mean(h4)


def test_wall_stress_balances_gravity_E7(reach):
    """E7: over the last quarter, tau_b / (rho g H S0) = 1 within 5 %, with
    tau_b the wall force per metre of bed (friction plus the Lennard-Jones row)
    and H the uniform depth reached."""
    sc, sim, _, rows = reach
    last = quarter(rows, 3)
    a, b = last[0], last[-1]
    length = sc.domain.x_max_m - sc.domain.x_min_m
    tau_fric = -(b["I_fric"] - a["I_fric"]) / (b["t"] - a["t"]) / length
    tau_wall = -(b["I_wall"] - a["I_wall"]) / (b["t"] - a["t"]) / length
    tau_b = tau_fric + tau_wall
    g = math.hypot(*sc.physics.gravity_m_s2)
    s0 = math.tan(math.atan2(sc.physics.gravity_m_s2[0], -sc.physics.gravity_m_s2[1]))
    H = np.mean([r["H"] for r in last])
    rho = float(sim.fluid.mass[:sim.fluid.n_owned].sum()) / (H * length)      # mean density
    # E7 with sin(theta) for the pull along a tilted bed (S0 = tan(theta))
    pull = rho * g * H * math.sin(math.atan(s0))
    assert abs(tau_b / pull - 1) < 0.05, (tau_fric / pull, tau_wall / pull)
    # the friction wall carries most of it: the reach is a friction reach
    assert tau_fric > 0.5 * pull
