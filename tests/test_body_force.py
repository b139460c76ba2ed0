"""The body force: an effect added in one file (docs/architecture.md walks through it)."""
import numpy as np
import pytest

from conftest import run_scene
from mpisph import scene as scn


def free_block(a):
    """A periodic strip of water with no walls and no gravity, pushed by a."""
    return scn.from_dict({
        "effects": ["pressure", "artificial_viscosity", "body_force"],
        "domain": {"x_min_m": 0.0, "x_max_m": 1.0, "y_min_m": -0.5, "y_max_m": 1.0, "periodic_x": True},
        "particles": {"dx_m": 0.05},
        "physics": {"gravity_m_s2": [0.0, 0.0], "max_speed_m_s": 1.0},
        "fluid": [{"x_min_m": 0.0, "x_max_m": 1.0, "y_min_m": 0.0, "y_max_m": 0.3}],
        "body_force": {"a_m_s2": a},
    })


def test_a_body_force_adds_its_impulse_and_nothing_else():
    """After 40 steps the mean velocity is a t (pair forces cancel in pairs):
    within 1e-9 m/s in x and y, for a force along x and one slanted."""
    for a in ([0.2, 0.0], [0.1, -0.05]):
        sim = run_scene(free_block(a), max_steps=40)
        f = sim.fluid
        n = f.n_owned
        t = sim.stepper.t
        m = f.mass[:n]
        assert t > 0 and n == 20 * 6
        assert np.sum(m * f.vx[:n]) / m.sum() == pytest.approx(a[0] * t, abs=1e-9)
        assert np.sum(m * f.vy[:n]) / m.sum() == pytest.approx(a[1] * t, abs=1e-9)


def test_a_body_force_needs_two_numbers():
    with pytest.raises(scn.SceneError) as err:
        free_block([0.2])
    assert err.value.key == "body_force.a_m_s2" and "list of 2" in str(err.value)
