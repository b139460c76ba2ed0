"""Uniform flow in a friction periodic reach: steady state, E7 stress balance,
and the exact momentum budget of the wall forces."""
import json
import math

import numpy as np
import pytest

from mpisph.scene import load
from conftest import CASES, ROOT, mpirun


@pytest.fixture(scope="module")
def reach(tmp_path_factory):
    """cases/uniform_reach_tiny.toml (an 8 m reach) for 60 s on 2 ranks,
    sampled every 0.5 s (tests/mpi/uniform_reach.py)."""
    out = tmp_path_factory.mktemp("reach") / "reach.json"
    r = mpirun(2, [ROOT / "tests" / "mpi" / "uniform_reach.py", CASES / "uniform_reach_tiny.toml", out], timeout=480)
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads(out.read_text())
    return load(CASES / "uniform_reach_tiny.toml"), data, data["p0"], data["rows"]


def quarter(rows, k):
    """Rows of the k-th quarter (0..3) of the run."""
    t_end = rows[-1]["t"]
    return [r for r in rows if k * t_end / 4 < r["t"] <= (k + 1) * t_end / 4 + 1e-9]


def test_momentum_budget_is_exact(reach):
    """P(t) - P(0) = gravity's impulse + friction's + the Lennard-Jones row's:
    pressure and viscosity are pairwise antisymmetric, so nothing else acts."""
    sc, data, p0, rows = reach
    g_x = sc.physics.gravity_m_s2[0]
    mass = data["mass"]
    for r in rows:
        budget = r["P"] - p0 - mass * g_x * r["t"] - r["I_fric"] - r["I_wall"]
        assert abs(budget) < 1e-9 * mass * g_x * r["t"], (r["t"], budget)


def test_reach_reaches_steady_uniform_flow(reach):
    """The mean velocity changes by under 1 % over the last quarter (its
    linear trend there, times the quarter's length).  The reach is steady in
    the mean, not still: the count of particles in the friction band (within
    r0 of the bed) flickers as the second row touches it, and the mean
    velocity of a 480-particle reach wanders by about +-2 % on a 20-40 s
    time scale, of this 960-particle one by under +-0.6 %
    (cases/uniform_reach_tiny.toml); the last two quarters' means are asked
    to agree to 3 % (measured 1.2 %: the reach still creeps up by 0.4 %)."""
    _, _, _, rows = reach
    last = quarter(rows, 3)
    t = np.array([r["t"] for r in last])
    v = np.array([r["V"] for r in last])
    trend = np.polyfit(t, v, 1)[0] * (t[-1] - t[0])
    assert abs(trend) < 0.01 * v.mean(), (trend, v.mean())
    v3 = np.mean([r["V"] for r in quarter(rows, 2)])
    v4 = np.mean([r["V"] for r in quarter(rows, 3)])
    assert abs(v4 / v3 - 1) < 0.03, (v3, v4)
    h4 = [r["H"] for r in quarter(rows, 3)]
    assert np.ptp(h4) < 0.01 * np.mean(h4)


def test_wall_stress_balances_gravity_E7(reach):
    """E7: over the last quarter, tau_b / (rho g H S0) = 1 within 5 %, with
    tau_b the wall force per metre of bed (friction plus the Lennard-Jones row)
    and H the uniform depth reached."""
    sc, data, _, rows = reach
    last = quarter(rows, 3)
    a, b = last[0], last[-1]
    length = sc.domain.x_max_m - sc.domain.x_min_m
    tau_fric = -(b["I_fric"] - a["I_fric"]) / (b["t"] - a["t"]) / length
    tau_wall = -(b["I_wall"] - a["I_wall"]) / (b["t"] - a["t"]) / length
    tau_b = tau_fric + tau_wall
    g = math.hypot(*sc.physics.gravity_m_s2)
    s0 = math.tan(math.atan2(sc.physics.gravity_m_s2[0], -sc.physics.gravity_m_s2[1]))
    H = np.mean([r["H"] for r in last])
    rho = data["mass"] / (H * length)      # mean density
    # E7 with sin(theta) for the pull along a tilted bed (S0 = tan(theta))
    pull = rho * g * H * math.sin(math.atan(s0))
    assert abs(tau_b / pull - 1) < 0.05, (tau_fric / pull, tau_wall / pull)
    # the friction wall carries most of it: the reach is a friction reach
    assert tau_fric > 0.5 * pull
