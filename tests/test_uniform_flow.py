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
    """cases/uniform_reach_tiny.toml (an 8 m reach) for 90 s on 2 ranks,
    sampled every 0.5 s (tests/mpi/uniform_reach.py)."""
    out = tmp_path_factory.mktemp("reach") / "reach.json"
    r = mpirun(2, [ROOT / "tests" / "mpi" / "uniform_reach.py", CASES / "uniform_reach_tiny.toml", out], timeout=600)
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
    """The issue's steady state: the linear trend of the mean velocity over
    the last quarter of the run (times the quarter's length) is under 1 % of
    its mean, and the depth is constant to 1 %.  The reach started as a plug
    at 1.6 m/s, so it had to lose about 20 % of its speed to get there
    (asserted too: it is not steady merely because nothing happened).

    alpha = 0.1 here: with the paper's 0.01 this shallow reach swings by
    +-4 % over ~100 s and never settles to 1 % (cases/uniform_reach_tiny.toml
    gives the measured series)."""
    _, _, _, rows = reach
    last = quarter(rows, 3)
    t = np.array([r["t"] for r in last])
    v = np.array([r["V"] for r in last])
    trend = np.polyfit(t, v, 1)[0] * (t[-1] - t[0])
    assert abs(trend) < 0.01 * v.mean(), (trend, v.mean())
    assert v.mean() < 0.9 * 1.6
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
