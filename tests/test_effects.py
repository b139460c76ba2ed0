"""A scene computes only the effects it names (checked by instrumenting kernels)."""
import collections

import pytest

from mpisph import effects
from mpisph.kernels import pairs
from mpisph.kernels import walls as kwalls
from mpisph.scene import load
from conftest import CASES, run_scene

PAIR_KERNELS = {"pressure": "continuity_pressure", "artificial_viscosity": "artificial_viscosity",
                "pressure+artificial_viscosity": "pressure_viscosity"}


@pytest.fixture
def counted(monkeypatch):
    calls = collections.Counter()
    for effect, kname in PAIR_KERNELS.items():
        original = getattr(pairs, kname)

        def wrapper(*a, _orig=original, _name=kname, **k):
            calls[_name] += 1
            return _orig(*a, **k)
        monkeypatch.setattr(pairs, kname, wrapper)
    # the wall pass computes E6 and/or E17 by its flags (..., lj, friction, per_pair, ax, ay)
    original = kwalls.wall_forces

    def walls(*a, _orig=original):
        calls["lennard_jones_walls"] += bool(a[-5])
        calls["friction"] += bool(a[-4])
        return _orig(*a)
    monkeypatch.setattr(kwalls, "wall_forces", walls)
    from mpisph.effects import gravity, damping
    for mod, fname in ((gravity, "add_acceleration"), (damping, "add_damping")):
        original = getattr(mod, fname)

        def wrapper(*a, _orig=original, _name=fname, **k):
            calls[_name] += 1
            return _orig(*a, **k)
        monkeypatch.setattr(mod, fname, wrapper)
    return calls


@pytest.mark.parametrize("left_out", ["artificial_viscosity", "lennard_jones_walls", "friction", "gravity",
                                      "initial_damping"])
def test_effect_left_out_is_never_called(counted, left_out):
    scene = load(CASES / "still_water.toml")
    scene.effects = [e for e in scene.effects if e != left_out] + (["friction"] if left_out != "friction" else [])
    run_scene(scene, max_steps=3)
    names = {"gravity": "add_acceleration", "initial_damping": "add_damping", "lennard_jones_walls": "lennard_jones_walls",
             "friction": "friction"}
    kname = PAIR_KERNELS.get(left_out) or names[left_out]
    assert counted[kname] == 0
    # every named effect did run: 3 steps x 3 stages; pressure and viscosity
    # together run as the one fused loop (effects.fused), never separately
    ran = list(scene.effects)
    if "pressure" in ran and "artificial_viscosity" in ran:
        ran = [e for e in ran if e not in ("pressure", "artificial_viscosity")] + ["pressure+artificial_viscosity"]
        assert counted["continuity_pressure"] == counted["artificial_viscosity"] == 0
    for e in ran:
        assert counted[PAIR_KERNELS.get(e) or names[e]] == 9


def test_halo_fields_are_the_union_of_what_effects_read():
    scene = load(CASES / "still_water.toml")
    scene.effects = ["gravity", "lennard_jones_walls"]
    sim = run_scene(scene, max_steps=1)
    assert sim.stepper.halo_fields == ()
    assert sim.decomp.halo_fields == ("x", "y")
    scene.effects = ["pressure", "gravity"]
    sim = run_scene(scene, max_steps=1)
    assert set(sim.stepper.halo_fields) == {"x", "y", "vx", "vy", "rho", "mass"}


def test_registry_names_every_effect_once_with_its_reads_and_section():
    """Every effect module registered its class under its name (effects.registry);
    what it reads from neighbours is a halo field; an effect's section is a
    field of Scene with its dataclass as default, and a second effect of the
    same name is refused."""
    import dataclasses
    from mpisph import scene as scn
    from mpisph.effects.registry import register
    assert {"pressure", "inflow", "outflow", "density_filter", "manning_friction"} <= set(effects.EFFECTS)
    for name, cls in effects.EFFECTS.items():
        assert cls.name == name
        assert set(cls.reads) <= {"x", "y", "vx", "vy", "rho", "mass"}
    fields = {f.name for f in dataclasses.fields(scn.Scene)}
    for section, (params, name) in scn.EFFECT_SECTIONS.items():
        assert effects.EFFECTS[name].Params is params and section in fields
        assert isinstance(getattr(scn.Scene(), section), params)

    class Impostor(effects.Effect):
        name = "gravity"
    with pytest.raises(ValueError, match="two effects are named 'gravity'"):
        register(Impostor)
    assert effects.EFFECTS["gravity"] is not Impostor


@pytest.mark.parametrize("height", [0.02, 0.05, 0.09])
def test_friction_once_per_particle_or_once_per_wall_pair(height):
    """E17 on one fluid particle above a bed row (dxc = 0.04, r0 = 0.1): the
    "particle" count gives -(C_rough / r0) |v| v whatever the number of wall
    particles within r0; the "pair" count gives that times their number."""
    import numpy as np
    r0, c_rough, dxc = 0.1, 0.004, 0.04
    wx = np.arange(-10, 11) * dxc
    wy = np.zeros_like(wx)
    within = int(np.sum(wx ** 2 + height ** 2 < r0 ** 2))
    assert within >= 3
    vx, vy = np.array([3.0]), np.array([-0.5])
    speed = np.hypot(vx[0], vy[0])
    expected = -(c_rough / r0) * speed * np.array([vx[0], vy[0]])
    for per_pair, factor in ((False, 1), (True, within)):
        ax, ay = np.zeros(1), np.zeros(1)
        _, _, fx, fy, n = kwalls.wall_forces(
            np.array([0]), 1, np.array([0, wx.size]), np.arange(wx.size), np.array([0.0]), np.array([height]),
            vx, vy, wx, wy, np.zeros_like(wx), np.ones_like(wx), np.array([2.0]),
            r0, 10.0, 4.0, 2.0, 0.02 * r0, c_rough, False, True, per_pair, ax, ay)
        assert n == 1
        np.testing.assert_allclose([ax[0], ay[0]], factor * expected, rtol=1e-12)
        np.testing.assert_allclose([fx, fy], 2.0 * factor * expected, rtol=1e-12)


def test_an_effect_computes_what_it_declares_and_a_scene_needs_what_its_effects_use():
    """``computes`` is what an effect's particle_pass writes (owned and halo
    rows [lo, hi), nothing else), checked on every registered effect that
    declares it; a scene naming wall_pressure (uses p) without pressure is
    refused naming the field; a declared field that is not a particle field
    is refused at registration."""
    import types
    import numpy as np
    from mpisph.effects.registry import register
    from mpisph.params import SceneError
    from mpisph.particles import FLOAT_FIELDS, Fluid
    from mpisph.scene import from_dict
    sc = load(CASES / "dam_break.toml")
    declaring = [cls for cls in effects.EFFECTS.values() if cls.computes]
    assert {"pressure", "artificial_viscosity"} <= {cls.name for cls in declaring}
    # an effect with a particle pass of its own declares what it computes
    passing = {cls.name for cls in effects.EFFECTS.values() if cls.particle_pass is not effects.Effect.particle_pass}
    assert passing == {cls.name for cls in declaring}
    for cls in declaring:
        f = Fluid(8)
        f.n_owned = f.n_total = 8
        f.rho[:8] = 1000.0 * (1 + 0.001 * np.arange(8))
        for name in FLOAT_FIELDS:
            if name not in ("x", "y", "vx", "vy", "rho", "mass"):
                getattr(f, name)[:8] = np.nan
        cls(sc).particle_pass(types.SimpleNamespace(fluid=f), 2, 6)
        for name in FLOAT_FIELDS:
            a = getattr(f, name)[:8]
            if name in cls.computes:
                assert np.all(np.isfinite(a[2:6])) and np.all(np.isnan(a[[0, 1, 6, 7]])), (cls.name, name)
            elif name not in ("x", "y", "vx", "vy", "rho", "mass"):
                assert np.all(np.isnan(a)), (cls.name, name, "written but not declared")
    base = {"walls": {"segments": [[0, 0, 4, 0]]},
            "fluid": [{"x_min_m": 0, "x_max_m": 4, "y_min_m": 0.05, "y_max_m": 0.5}],
            "domain": {"x_max_m": 4, "y_min_m": -0.2, "y_max_m": 1.0}}
    from_dict(dict(base, effects=["pressure", "gravity", "lennard_jones_walls", "wall_pressure"]))
    with pytest.raises(SceneError, match="'wall_pressure' reads the particle field 'p'.*add 'pressure'"):
        from_dict(dict(base, effects=["gravity", "lennard_jones_walls", "wall_pressure"]))

    class Typo(effects.Effect):
        name = "typo_effect"
        uses = ("pressure",)
    with pytest.raises(ValueError, match="'pressure' in computes/uses is not a particle field"):
        register(Typo)
    assert "typo_effect" not in effects.EFFECTS
