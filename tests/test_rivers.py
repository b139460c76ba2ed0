"""Rivers below critical flow: the stage boundary (effects.outflow), the
subcritical inlet and the hydrograph (effects.inflow), the slope key
(physics.slope), their bad input, and gradually varied flow integrated
upstream from a control (mpisph.channel) against its closed form."""
import math

import numpy as np
import pytest
import tomllib

from mpisph.channel import normal_depth_profile
from mpisph.params import SceneError
from mpisph.scene import G, from_dict, load
from conftest import ROOT, cli, run_scene

REACH = ROOT / "tests" / "rivers" / "reach_stage.toml"
LEVEL = 0.6


def reach_dict(**sections):
    """The reach's TOML table with ``sections`` ({"outflow": {"stage": ...}}) merged in."""
    d = tomllib.loads(REACH.read_text())
    for name, keys in sections.items():
        if keys is None:
            d.pop(name, None)
            continue
        d.setdefault(name, {}).update(keys)
    return d


# ---------------------------------------------------------------- keys and their bad input

def test_the_slope_key_gives_gravity_along_a_bed_drawn_horizontal():
    """physics.slope = S0 sets gravity to G (sin, -cos) of atan(S0)."""
    sc = load(REACH)
    theta = math.atan(0.002)
    assert sc.physics.gravity_m_s2 == [G * math.sin(theta), -G * math.cos(theta)]
    assert sc.physics.gravity_m_s2[0] / -sc.physics.gravity_m_s2[1] == pytest.approx(0.002, rel=1e-14)


@pytest.mark.parametrize("sections, key", [
    ({"physics": {"gravity_m_s2": [0.0, -9.81]}}, "physics.slope"),
    ({"physics": {"slope": 1.5}}, "physics.slope"),
    ({"outflow": {"level_m": -0.1}}, "outflow.level_m"),                      # a stage below the bed
    ({"outflow": {"level_m": 0.0}}, "outflow.level_m"),                       # at the bed
    ({"outflow": {"stage": "weir"}}, "outflow.stage"),
    ({"outflow": {"buffer_m": 0.0}}, "outflow.buffer_m"),                     # no zone to hold it in
    ({"outflow": {"stage": "rating", "rating_curve": [[0.1, 0.5], [0.5, 0.4]]}}, "outflow.rating_curve"),
    ({"outflow": {"stage": "rating", "rating_curve": [[0.5, 0.5], [0.1, 0.6]]}}, "outflow.rating_curve"),
    ({"outflow": {"stage": "rating", "rating_curve": [[0.1, -0.2], [0.5, 0.6]]}}, "outflow.rating_curve"),
    ({"outflow": {"stage": "rating", "rating_curve": [[0.1, 0.5]]}}, "outflow.rating_curve"),
    ({"outflow": {"rating_curve": [[0.1, 0.5], [0.5, 0.6]]}}, "outflow.rating_curve"),   # stage is 'level'
    ({"inflow": {"discharge_series": [[0.0, 0.5], [10.0, 0.8], [5.0, 0.6]]}}, "inflow.discharge_series"),
    ({"inflow": {"discharge_series": [[0.0, 0.5], [10.0, -0.1]]}}, "inflow.discharge_series"),
    ({"inflow": {"discharge_series": [[0.0, 0.5], [10.0]]}}, "inflow.discharge_series"),
    ({"inflow": {"control": "critical"}}, "inflow.control"),
    ({"inflow": {"row_speeds_m_s": [1.0] * 7}}, "inflow.row_speeds_m_s"),     # one speed, subcritical
    ({"inflow": {"max_depth_m": 0.2}}, "inflow.max_depth_m"),
])
def test_bad_river_input_is_refused_naming_its_key(sections, key):
    with pytest.raises(SceneError) as e:
        from_dict(reach_dict(**sections), "reach.toml")
    assert e.value.key == key, str(e.value)


def test_a_normal_stage_needs_the_manning_bed_and_a_falling_bed():
    d = reach_dict(outflow={"stage": "normal"})
    from_dict(d, "reach.toml")                                          # the reach itself may
    d["effects"] = [e if e != "manning_friction" else "friction" for e in d["effects"]]
    d["walls"]["c_rough"] = 0.004
    with pytest.raises(SceneError, match="manning_friction"):
        from_dict(d, "reach.toml")
    with pytest.raises(SceneError, match="S0 > 0"):
        from_dict(reach_dict(outflow={"stage": "normal"}, physics={"slope": 0.0}), "reach.toml")


def test_a_stage_with_no_outflow_effect_and_two_discharges_are_refused(tmp_path):
    """[outflow] holding a stage is refused where 'outflow' is not in effects;
    q given twice (discharge_m2s and a hydrograph) too; `mpisph run` then
    exits 2 and writes nothing."""
    import tomli_w
    d = reach_dict()
    d["effects"].remove("outflow")
    with pytest.raises(SceneError) as e:
        from_dict(d, "reach.toml")
    assert e.value.key == "outflow"
    both = reach_dict(inflow={"discharge_series": [[0.0, 0.5], [10.0, 0.8]]})
    (tmp_path / "both.toml").write_text(tomli_w.dumps(both))
    with pytest.raises(SceneError) as e:
        load(tmp_path / "both.toml")
    assert e.value.key == "inflow.discharge_series"
    (tmp_path / "bad.toml").write_text(tomli_w.dumps(reach_dict(outflow={"level_m": -0.1})))
    r = cli(["run", tmp_path / "bad.toml", "--out", tmp_path / "run"])
    assert r.returncode == 2 and "outflow.level_m" in r.stderr and not (tmp_path / "run").exists()


def test_a_hydrograph_alone_gives_the_inlet_its_q():
    d = reach_dict(inflow={"discharge_series": [[0.0, 0.4], [10.0, 0.8]]})
    del d["inflow"]["discharge_m2s"]
    sc = from_dict(d, "reach.toml")
    assert sc.inflow.discharge_m2s == 0.4


# ---------------------------------------------------------------- the reach, run

@pytest.fixture(scope="module")
def reach():
    """The 20 m reach from 0.45 m to 18 s against its stage of 0.6 m, on one
    rank: counters and the depth in 1 m bins every 0.5 s."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sc = load(REACH)
    sim = Simulation(sc, SlabDecomposition.factory(world()), None, log=None)
    f = sim.fluid
    rows = []
    while sim.stepper.t < sc.time.end_s - 1e-9:
        sim.run(t_end=min(sc.time.end_s, sim.stepper.t + 0.5), write=False)
        n = f.n_owned
        k = np.floor(f.x[:n]).astype(int)
        ok = (k >= 0) & (k < 20)
        depth = np.bincount(k[ok], minlength=20) * sc.particles.dx_m ** 2        # volume per 1 m bin
        rows.append(dict(t=sim.stepper.t, depth=depth, n=n, mass=float(f.mass[:n].sum()), **sim.counters()))
    return sc, rows


def test_the_stage_holds_its_level_in_a_subcritical_reach(reach):
    """The water just upstream of the buffer (15-19 m) stands within 2 % of
    the level held, as a mean over 16-18 s, having started 25 % below it (a
    free outlet draws it down instead, towards critical depth 0.29 m).  Over
    25-45 s the mean is 5.7 % low (docs/rivers.md, against a weir)."""
    sc, rows = reach
    assert np.mean(rows[0]["depth"][15:19]) < 0.47
    last = [r for r in rows if r["t"] > sc.time.end_s - 2.0 - 1e-9]
    near = np.mean([r["depth"][15:19] for r in last])
    assert abs(near / LEVEL - 1) < 0.02, near
    assert all(r["outlet_level_m"] == LEVEL for r in rows)
    assert rows[-1]["left"] > 0, "nothing left through the stage"


def test_mass_is_exact_through_the_stage_and_the_subcritical_inlet(reach):
    """Initial + injected = inside + left at every record, exactly in
    particles, in mass within 1e-12 relative (sums of many masses round)."""
    _, rows = reach
    n0, m0 = rows[0]["n"] + rows[0]["left"] - rows[0]["injected"], None
    for r in rows:
        assert r["n"] + r["left"] - r["injected"] == n0
    first = rows[0]
    m0 = first["mass"] + first["left_mass_kg"] - first["injected_mass_kg"]
    for r in rows:
        assert r["mass"] + r["left_mass_kg"] - r["injected_mass_kg"] == pytest.approx(m0, rel=1e-12)


def test_the_subcritical_inlet_carries_q_and_follows_the_depth_below_it(reach):
    """The inlet's q stays the scene's while it feeds more rows as the
    backwater arrives (it started at 7 rows, 0.42 m)."""
    sc, rows = reach
    assert all(r["inlet_q_m2s"] == pytest.approx(sc.inflow.discharge_m2s, rel=1e-12) for r in rows)
    assert rows[-1]["inlet_rows"] > 7, [r["inlet_rows"] for r in rows]


# ---------------------------------------------------------------- the hydrograph

def test_the_hydrograph_injects_the_integral_of_its_q():
    """A rising hydrograph (0.3 to 0.6 m^2/s over 2 s, then held) through the
    supercritical inlet of the 12 m channel: the volume injected follows
    the integral of q(t) within one particle per row."""
    sc = load(ROOT / "tests" / "channel_tiny.toml")
    sc.inflow.discharge_series = [[0.0, 0.3], [2.0, 0.6]]
    sc.inflow.discharge_m2s = 0.3
    sc.physics.max_speed_m_s = 4.0
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    sim = Simulation(sc, SlabDecomposition.factory(world()), None, log=None)
    inflow = next(e for e in sim.effects if e.name == "inflow")
    dx = sc.particles.dx_m
    out = []
    while sim.stepper.t < 2.5 - 1e-9:
        sim.run(t_end=min(2.5, sim.stepper.t + 0.1), write=False)
        c = sim.counters()
        out.append((sim.stepper.t, c["injected"] * dx * dx, c["inlet_q_m2s"]))
    t, vol, q = (np.array(v) for v in zip(*out))
    expect = np.where(t < 2.0, 0.3 * t + 0.075 * t * t, 0.9 + 0.6 * (t - 2.0))
    assert np.all(np.abs(vol - expect) <= inflow.n_layer * dx * dx + 1e-12), np.abs(vol - expect).max()
    assert q[-1] == pytest.approx(0.6, rel=1e-12)


# ---------------------------------------------------------------- gradually varied flow from a control

def horizontal_bed_x(h, q, n, g=9.81):
    """The closed form of gradually varied flow over a horizontal bed with
    Manning friction (H2, H3): dh/dx = -(n^2 q^2 / h^(10/3)) / (1 - q^2 / (g h^3))
    integrates to n^2 q^2 x = -(3/13) h^(13/3) + (3 q^2 / (4 g)) h^(4/3) + const."""
    return (-(3.0 / 13.0) * h ** (13.0 / 3.0) + 0.75 * q * q / g * h ** (4.0 / 3.0)) / (n * n * q * q)


@pytest.mark.parametrize("h_control", [1.5, 2.5])
def test_gradually_varied_flow_integrated_upstream_from_a_control_matches_the_closed_form(h_control):
    """The H2 curve (subcritical, drawing down towards a fall) integrated
    upstream, x decreasing, from the depth at the control: within 1e-6 of the
    closed form's x at every station."""
    q, n = 3.0, 0.03
    x = np.linspace(200.0, 0.0, 201)            # upstream from the control at 200 m
    h = normal_depth_profile(q, n, 0.0, x, h_control)
    ok = np.isfinite(h)
    assert ok.all() and np.all(np.diff(h) > 0)   # deeper upstream
    x_closed = 200.0 - (horizontal_bed_x(h_control, q, n) - horizontal_bed_x(h, q, n))
    assert np.abs(x_closed - x).max() < 1e-6


def test_the_wall_guard_sees_a_weir_block_from_both_sides():
    """A weir block (three segments on the bed): water upstream and
    downstream of it is not beyond a wall, a particle inside it under the
    crest is (mpisph.geometry.crossed_walls: the nearest segment decides)."""
    from mpisph.geometry import crossed_walls
    segments = [[-0.5, 0.0, 21.0, 0.0], [19.5, 0.0, 19.5, 0.227], [19.5, 0.227, 19.7, 0.227],
                [19.7, 0.227, 19.7, 0.0]]
    x = np.array([1.0, 19.3, 19.45, 19.9, 20.3, 19.6])
    y = np.array([0.1, 0.15, 0.05, 0.1, 0.02, 0.18])
    assert list(crossed_walls(x, y, segments, tol=0.03)) == [5]
