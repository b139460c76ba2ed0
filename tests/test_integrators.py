"""time.integrator: the paper's RK3 and the symplectic predictor-corrector (an option).

Both are checked where the answer is known: free particles under a linear
drag a = -v / tau, whose speed decays as exp(-t / tau), at two time steps
(their observed orders), and a constant acceleration, which both integrate
exactly."""
import math

import numpy as np
import pytest

from conftest import run_scene
from mpisph import scene as scn
from mpisph.cost import estimate

TAU = 0.05


def drag_scene(integrator, dt, extra=()):
    """Four particles 1 m apart (no pair effect reaches them), moving at 1 m/s
    along x, under the initial damping (a = -(1 - t/t_d) v / tau, t_d = 1e9 s),
    at the step dt (time.dt_max_s binds: the Courant step is 0.045 s)."""
    return scn.from_dict({
        "effects": ["initial_damping", *extra],
        "domain": {"x_min_m": -1.0, "x_max_m": 9.0, "y_min_m": -1.0, "y_max_m": 3.0},
        "particles": {"dx_m": 1.0, "h_over_dx": 1.0},
        "walls": {"dxc_m": 0.4},
        "physics": {"gravity_m_s2": [0.0, 0.0], "max_speed_m_s": 1.0, "damping_time_s": 1e9, "damping_tau_s": TAU},
        "fluid": [{"x_min_m": 0.0, "x_max_m": 2.0, "y_min_m": 0.0, "y_max_m": 2.0, "vx_m_s": 1.0}],
        "time": {"cfl": 0.5, "dt_max_s": dt, "integrator": integrator},
        **({"body_force": {"a_m_s2": [0.0, -2.0]}} if "body_force" in extra else {}),
    })


def drag_error(integrator, dt, t_end=4 * TAU):
    sim = run_scene(drag_scene(integrator, dt), t_end=t_end)
    f = sim.fluid
    n = f.n_owned
    exact = math.exp(-t_end / TAU)
    assert sim.stepper.t == pytest.approx(t_end, rel=1e-12) and n == 4
    return float(np.max(np.abs(f.vx[:n] / exact - 1))), t_end / sim.stepper.step_count


@pytest.mark.parametrize("integrator,order", [("rk3", 3.0), ("symplectic", 2.0)])
def test_observed_order_on_a_linear_drag(integrator, order):
    """At dt / tau = 0.1 and 0.05 the error of v(4 tau) falls by 2^order
    (within 0.3 of the order), and is below 1e-2 at the coarser step."""
    e1, dt1 = drag_error(integrator, 0.1 * TAU)
    e2, dt2 = drag_error(integrator, 0.05 * TAU)
    observed = math.log(e1 / e2) / math.log(dt1 / dt2)
    print(f"{integrator}: dt/tau {dt1 / TAU:.3f} / {dt2 / TAU:.3f}, errors {e1:.3e} / {e2:.3e}, order {observed:.2f}")
    assert abs(observed - order) < 0.3 and e1 < 1e-2


@pytest.mark.parametrize("integrator", ["rk3", "symplectic"])
def test_a_constant_acceleration_is_integrated_exactly(integrator):
    """With the drag off (tau 1e12 s) and a body force of -2 m/s^2 in y, the
    lattice rows at y0 = 0.5 and 1.5 m fall as y0 - t^2 with vy = -2 t, and
    x = x0 + t: to 1e-12, whatever the integrator."""
    sc = drag_scene(integrator, 0.01, extra=("body_force",))
    sc.physics.damping_tau_s = 1e12
    sim = run_scene(sc, t_end=0.3)
    f, t = sim.fluid, sim.stepper.t
    order = np.argsort(f.id[:4])
    y, x = f.y[:4][order], f.x[:4][order]
    assert t == pytest.approx(0.3, rel=1e-12) and sim.stepper.step_count > 20
    assert np.allclose(np.sort(y), np.array([0.5, 0.5, 1.5, 1.5]) - t * t, rtol=0, atol=1e-12)
    assert np.allclose(np.sort(x), np.array([0.5, 0.5, 1.5, 1.5]) + t, rtol=0, atol=1e-12)
    assert np.allclose(f.vy[:4], -2.0 * t, rtol=0, atol=1e-12)


def test_unknown_integrator_is_refused_and_the_cost_follows_the_evaluations():
    with pytest.raises(scn.SceneError) as err:
        drag_scene("leapfrog", 0.01)
    assert err.value.key == "time.integrator" and "rk3, symplectic" in str(err.value)
    rk3, sym = estimate(drag_scene("rk3", 0.01)), estimate(drag_scene("symplectic", 0.01))
    assert sym["steps"] == rk3["steps"]
    assert sym["est_seconds_1core"] == pytest.approx(rk3["est_seconds_1core"] * 2 / 3, rel=1e-12)
