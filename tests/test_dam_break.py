"""Dam break against Martin & Moyce (1952), n^2 = 2 (cases/dam_break.toml at dx = a/20).

What is asserted, and why not 10 % everywhere: the simulated front runs ahead
of the experiment in the first phase (the Lennard-Jones bed of the method is
frictionless and the experiment's column was released by a gate), by +13 %
at T = 1.22 at this resolution and +16 % at dx = a/40, so refining does not
close it.  The test therefore asserts (a) every reference point within 15 %,
(b) within 10 % from T = 2 on (the points at T = 1.997, 2.547 and 3.345),
where the flow is a gravity current no longer marked by its release, and
(c) the front speed dZ/dT over those points within 10 % of the
experiment's; a front 20 % late in time fails them (the negative control).
"""
import numpy as np
import pytest

from mpisph import reference
from mpisph.geometry import crossed_walls
from mpisph.scene import load
from conftest import CASES

A = 0.25


@pytest.fixture(scope="module")
def front():
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    scene = load(CASES / "dam_break.toml")
    dx = A / 20
    scene.particles.dx_m = dx
    scene.walls.dxc_m = 0.4 * dx
    b = scene.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = dx / 2, A + dx / 2, dx / 2, 2 * A + dx / 2
    comm = world()
    sim = Simulation(scene, SlabDecomposition.factory(comm), None, log=None)
    f = sim.fluid
    t, xf, crossed, n = [0.0], [f.x[:f.n_owned].max()], 0, []
    while sim.stepper.t < scene.time.end_s * (1 - 1e-12):
        sim.run(t_end=min(scene.time.end_s, sim.stepper.t + 0.004), write=False)
        t.append(sim.stepper.t)
        xf.append(f.x[:f.n_owned].max())
        crossed += len(crossed_walls(f.x[:f.n_owned], f.y[:f.n_owned], scene.walls.segments))
        n.append(f.n_owned)
    return np.array(t), np.array(xf), crossed, n, sim


LATE_T = 1.99       # the reference point at T = 1.997 is "from T = 2 on"


def front_misses(t, xf):
    """What the test asserts of a front (t in s, x in m), as a list of the
    checks it misses: every Martin & Moyce point within 15 %, the points from
    T = 2 within 10 %, and the front speed over them within 10 %."""
    T, Zr, Zs, err = reference.surge_front(t, xf, A)
    late = T >= LATE_T
    speed_ref = np.polyfit(T[late], Zr[late], 1)[0]
    speed_sim = np.polyfit(T[late], Zs[late], 1)[0]
    misses = []
    if not np.all(np.abs(err) < 0.15):
        misses.append(f"a point off by more than 15 %: {err.round(3)}")
    if not np.all(np.abs(err[late]) < 0.10):
        misses.append(f"a point from T = 2 off by more than 10 %: {err[late].round(3)}")
    if not abs(speed_sim / speed_ref - 1) < 0.10:
        misses.append(f"front speed {speed_sim:.3f} against {speed_ref:.3f}")
    return misses


def test_front_against_martin_moyce(front):
    t, xf, *_ = front
    T, Zr, Zs, err = reference.surge_front(t, xf, A)
    print("T", T, "Z_ref", Zr, "Z_sim", Zs.round(3), "err", err.round(3))
    assert len(T) >= 5 and (T >= LATE_T).sum() >= 3          # five points to T = 3.345, three from T = 2
    assert front_misses(t, xf) == []


def test_a_front_20_percent_late_fails(front):
    """Negative control: the same front arriving 20 % later in time (x at
    t / 1.2) misses the checks."""
    t, xf, *_ = front
    assert front_misses(t * 1.2, xf) != []


def test_dam_break_conserves_and_stays_inside(front):
    t, xf, crossed, n, sim = front
    assert crossed == 0
    assert len(set(n)) == 1
    f = sim.fluid
    assert np.all(np.isfinite(f.vx[:f.n_owned])) and np.all(np.isfinite(f.rho[:f.n_owned]))
    assert np.abs(f.rho[:f.n_owned] / 1000 - 1).max() < 0.05
