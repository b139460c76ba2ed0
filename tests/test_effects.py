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
    # the wall pass computes E6 and/or E17 by its flags (..., lj, friction, ax, ay)
    original = kwalls.wall_forces

    def walls(*a, _orig=original):
        calls["lennard_jones_walls"] += bool(a[-4])
        calls["friction"] += bool(a[-3])
        return _orig(*a)
    monkeypatch.setattr(kwalls, "wall_forces", walls)
    from mpisph.effects import gravity, damping
    for mod, fname in ((gravity, "add_gravity"), (damping, "add_damping")):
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
    names = {"gravity": "add_gravity", "initial_damping": "add_damping", "lennard_jones_walls": "lennard_jones_walls",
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


def test_registry_declares_reads_and_writes():
    for name, cls in effects.EFFECTS.items():
        assert cls.name == name and cls.writes
        assert set(cls.reads) <= {"x", "y", "vx", "vy", "rho", "mass"}
