"""Uniform flow in a friction periodic reach: steady state, E7 stress balance,
and the exact momentum budget of the wall forces.

CI runs the reach for 20 s from a spun-up state: tests/data/uniform_reach_tiny_t120.h5,
a checkpoint of cases/uniform_reach_tiny.toml after 120 s from its plug start
(made by the command in tests/mpi/uniform_reach.py; tests/data/README.md).
The whole spin-up, 90 s from the plug, is the ``slow`` variant
(``bash .ci/setup test -m slow``); its figures are in docs/log/uniform_reach.md.
"""
import json
import math

import numpy as np
import pytest

from mpisph.scene import load
from conftest import CASES, ROOT, mpirun

SCENE = CASES / "uniform_reach_tiny.toml"
SCRIPT = ROOT / "tests" / "mpi" / "uniform_reach.py"
SPUN_UP = ROOT / "tests" / "data" / "uniform_reach_tiny_t120.h5"
PLUG_SPEED = 1.6            # the scene's start (m/s)


def quarter(rows, k):
    """Rows of the k-th quarter (0..3) of a run that started at t = 0."""
    t_end = rows[-1]["t"]
    return [r for r in rows if k * t_end / 4 < r["t"] <= (k + 1) * t_end / 4 + 1e-9]


@pytest.fixture(scope="module", params=["spun_up", pytest.param("from_plug", marks=pytest.mark.slow)])
def reach(request, tmp_path_factory):
    """(scene, series, steady window) of the 8 m reach on 2 ranks, sampled every
    0.5 s: 20 s from the spun-up checkpoint (the window: all of it), or the
    scene's 90 s from the plug (the window: the last quarter)."""
    out = tmp_path_factory.mktemp("reach") / "reach.json"
    if request.param == "spun_up":
        args, timeout = ["--restart", SPUN_UP, "--end", 140], 900
    else:
        args, timeout = [], 2400
    r = mpirun(2, [SCRIPT, SCENE, out, *args], timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads(out.read_text())
    rows = data["rows"]
    window = rows if request.param == "spun_up" else quarter(rows, 3)
    return load(SCENE), data, window


def test_momentum_budget_is_exact(reach):
    """P(t) - P(t0) = gravity's impulse + friction's + the Lennard-Jones row's:
    pressure and viscosity are pairwise antisymmetric, so nothing else acts."""
    sc, data, _ = reach
    g_x = sc.physics.gravity_m_s2[0]
    mass = data["mass"]
    r0 = data["rows"][0]
    for r in data["rows"][1:]:
        dt = r["t"] - r0["t"]
        budget = r["P"] - r0["P"] - mass * g_x * dt - (r["I_fric"] - r0["I_fric"]) - (r["I_wall"] - r0["I_wall"])
        assert abs(budget) < 1e-9 * mass * g_x * dt, (r["t"], budget)


def test_friction_impulse_is_e17_of_the_sampled_flow(reach):
    """The budget above holds whatever E17's coefficient is, since the
    friction impulse is the code's own tally.  This check is independent of
    it: E17 recomputed from each sampled state with the formula of docs/method.md section 3
    (tests/mpi/uniform_reach.py, e17_force_x), averaged over the samples,
    must equal the tally's mean impulse rate over the run within 3 %.  A
    friction kernel off by 15 % (or doubled) behind the code's back fails."""
    _, data, window = reach
    a, b = window[0], window[-1]
    tallied = (b["I_fric"] - a["I_fric"]) / (b["t"] - a["t"])
    sampled = np.mean([r["F_e17"] for r in window])
    assert tallied < 0 and abs(sampled / tallied - 1) < 0.03, (sampled, tallied)


def test_reach_reaches_steady_uniform_flow(reach):
    """The issue's steady state: the linear trend of the mean velocity over
    the window (times the window's length) is under 1 % of its mean, and the
    depth is constant to 1 %.  From the plug (the slow variant) the reach
    must also have lost at least 10 % of its 1.6 m/s start, so it is not
    steady merely because nothing happened; the spun-up variant starts from
    the stored state 120 s after that plug, which has lost it already, so
    there the check would be void and is not made.

    alpha = 0.1 here: with the paper's 0.01 this shallow reach swings by
    +-4 % over ~100 s and never settles to 1 % (cases/uniform_reach_tiny.toml
    gives the measured series)."""
    _, data, window = reach
    t = np.array([r["t"] for r in window])
    v = np.array([r["V"] for r in window])
    assert t[-1] - t[0] >= 19.9
    trend = np.polyfit(t, v, 1)[0] * (t[-1] - t[0])
    assert abs(trend) < 0.01 * v.mean(), (trend, v.mean())
    if data["restart"]:
        assert data["rows"][0]["t"] >= 100.0
    else:
        assert v.mean() < 0.9 * PLUG_SPEED
    h = [r["H"] for r in window]
    assert np.ptp(h) < 0.01 * np.mean(h)


def test_wall_stress_balances_gravity_E7(reach):
    """E7: over the steady window, tau_b / (rho g H S0) = 1 within 5 %, with
    tau_b the wall force per metre of bed (friction plus the Lennard-Jones row)
    and H the uniform depth reached."""
    sc, data, window = reach
    a, b = window[0], window[-1]
    length = sc.domain.x_max_m - sc.domain.x_min_m
    tau_fric = -(b["I_fric"] - a["I_fric"]) / (b["t"] - a["t"]) / length
    tau_wall = -(b["I_wall"] - a["I_wall"]) / (b["t"] - a["t"]) / length
    tau_b = tau_fric + tau_wall
    g = math.hypot(*sc.physics.gravity_m_s2)
    s0 = math.tan(math.atan2(sc.physics.gravity_m_s2[0], -sc.physics.gravity_m_s2[1]))
    H = np.mean([r["H"] for r in window])
    rho = data["mass"] / (H * length)      # mean density
    # E7 with sin(theta) for the pull along a tilted bed (S0 = tan(theta))
    pull = rho * g * H * math.sin(math.atan(s0))
    assert abs(tau_b / pull - 1) < 0.05, (tau_fric / pull, tau_wall / pull)
    # the friction wall carries most of it: the reach is a friction reach
    assert tau_fric > 0.5 * pull
