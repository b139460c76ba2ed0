"""Scenes: parsing, defaults, and bad input (message, exit code 2, nothing written)."""
import copy
import tomllib

import pytest
import tomli_w

from mpisph import scene as scn
from conftest import CASES, cli

BASE = tomllib.loads((CASES / "still_water.toml").read_text())


def write(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def mutate(**changes):
    d = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        node = d
        keys = dotted.split(".")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        node[keys[-1]] = value
    return d


def to_toml(d):
    import tomli_w
    return tomli_w.dumps(d)


def test_cases_load():
    for p in sorted(CASES.glob("*.toml")):
        s = scn.load(p)
        assert s.effects and s.particles.dx_m > 0


def test_defaults_are_typed():
    s = scn.Scene()
    assert isinstance(s.particles.dx_m, float) and isinstance(s.domain.periodic_x, bool)


BAD = [
    ("malformed", "effects = [\n", None, "malformed TOML"),
    ("unknown_key", dict(banana=1), "banana", "unknown key"),
    ("unknown_section_key", {"particles.dxx_m": 0.1}, "particles.dxx_m", "unknown key"),
    ("unknown_effect", dict(effects=["pressure", "warp_drive"]), "effects", "unknown effect 'warp_drive'"),
    ("dx_zero", {"particles.dx_m": 0.0}, "particles.dx_m", "must be > 0"),
    ("dx_negative", {"particles.dx_m": -0.1}, "particles.dx_m", "must be > 0"),
    ("dxc_ge_dx", {"walls.dxc_m": 0.05}, "walls.dxc_m", "0.05 dx <= dxc_m < dx"),
    ("h_over_dx_low", {"particles.h_over_dx": 0.3}, "particles.h_over_dx", "must lie in [0.8, 2.5]"),
    ("h_over_dx_high", {"particles.h_over_dx": 4.0}, "particles.h_over_dx", "must lie in [0.8, 2.5]"),
    ("kernel", {"particles.kernel": "cubic"}, "particles.kernel", "allowed: gaussian, wendland_c2"),
    ("type", {"physics.alpha": "lots"}, "physics.alpha", "must be a number"),
    ("gravity", {"physics.gravity_m_s2": [0.0]}, "physics.gravity_m_s2", "list of 2"),
    ("friction_count", {"walls.friction_count": "wall"}, "walls.friction_count", "allowed: particle, pair"),
    ("pair_float", {"particles.pair_float": "float16"}, "particles.pair_float", "allowed: float64, float32"),
    ("pair_float_no_viscosity", {"particles.pair_float": "float32", "effects": ["pressure", "gravity"]},
     "particles.pair_float", "needs both \"pressure\" and \"artificial_viscosity\""),
    ("start_gap", {"walls.start_gap_over_r0": 1.5}, "walls.start_gap_over_r0", "must lie in [0, 1]"),
    ("level_weight", {"hydrostatic_reinit.level_weight": -0.1, "effects": BASE["effects"] + ["hydrostatic_reinit"]},
     "hydrostatic_reinit.level_weight", "must lie in [0, 1]"),
]


@pytest.mark.parametrize("name,change,key,words", BAD, ids=[b[0] for b in BAD])
def test_bad_scene_gives_message_and_exit_2(tmp_path, name, change, key, words):
    text = change if isinstance(change, str) else to_toml(mutate(**change))
    path = write(tmp_path, text)
    out = tmp_path / "run"
    r = cli(["run", path, "--out", out])
    assert r.returncode == 2, r.stderr
    assert str(path) in r.stderr and words in r.stderr
    if key:
        assert f"'{key}'" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists(), "nothing may be written for a bad scene"
    with pytest.raises(scn.SceneError):
        scn.load(path)


def test_output_folder_that_cannot_be_made(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = cli(["run", CASES / "still_water.toml", "--out", blocker / "sub"])
    assert r.returncode == 2 and "cannot create the output folder" in r.stderr and "Traceback" not in r.stderr


def test_existing_run_folder_needs_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    r = cli(["run", CASES / "still_water.toml", "--out", out])
    assert r.returncode == 2 and "--force" in r.stderr
    # --force refuses a folder that is not an mpisph run folder
    r = cli(["run", CASES / "still_water.toml", "--out", out, "--force"])
    assert r.returncode == 2 and (out / "keep.txt").read_text() == "precious"


def test_missing_scene_file(tmp_path):
    r = cli(["check", tmp_path / "nope.toml"])
    assert r.returncode == 2 and "nope.toml" in r.stderr and "Traceback" not in r.stderr


def test_version_and_check():
    r = cli(["--version"])
    assert r.returncode == 0 and r.stdout.startswith("mpisph ")
    r = cli(["check", CASES / "dam_break.toml"])
    assert r.returncode == 0
    assert "fluid particles  1250" in r.stdout and "sound speed      44.3 m/s" in r.stdout


def _every_section_checked():
    """channel_small with every effect that owns a section named, so that each section's bounds are checked."""
    base = scn.load(CASES / "channel_small.toml")
    base.effects += [e for _, e in scn.EFFECT_SECTIONS.values() if e not in base.effects]
    return base


def _bounded_keys():
    import dataclasses
    base = _every_section_checked()
    for section in scn.SECTIONS:
        for f in dataclasses.fields(getattr(base, section)):
            if "bounds" in f.metadata:
                yield section, f.name, f.metadata["bounds"]


@pytest.mark.parametrize("section,key,bounds", list(_bounded_keys()), ids=lambda v: v if isinstance(v, str) else "")
def test_every_declared_bound_is_enforced(section, key, bounds):
    """Each key declared with bounds (scene.bounded) is refused just outside
    them and at NaN, with a message naming the key; at its bound it passes
    (a closed end) or is refused (an open one)."""
    lo, hi, open_lo, open_hi, _ = bounds
    base = _every_section_checked()
    scn.validate(base, "ok.toml")
    for bad in [v for v in (lo - 1 if lo is not None else None, hi + 1 if hi is not None else None,
                            float("nan")) if v is not None]:
        sc = copy.deepcopy(base)
        setattr(getattr(sc, section), key, bad)
        with pytest.raises(scn.SceneError) as err:
            scn.validate(sc, "bad.toml")
        assert err.value.key == f"{section}.{key}", (bad, str(err.value))
    for end, is_open in ((lo, open_lo), (hi, open_hi)):
        if end is None:
            continue
        sc = copy.deepcopy(base)
        setattr(getattr(sc, section), key, end)
        if is_open:
            with pytest.raises(scn.SceneError) as err:
                scn.validate(sc, "edge.toml")
            assert err.value.key == f"{section}.{key}"
        else:
            scn.validate(sc, "edge.toml")


def test_an_effect_section_is_checked_only_where_the_scene_names_the_effect():
    """[density_filter] belongs to the density filter (effects.registry): a
    bad key there is refused in a scene that runs the filter, and a scene
    that does not is not held up by it."""
    base = scn.load(CASES / "channel_small.toml")
    assert "density_filter" not in base.effects and scn.EFFECT_SECTIONS["density_filter"][1] == "density_filter"
    base.density_filter.k_std = -1.0
    scn.validate(base, "without.toml")
    base.effects.append("density_filter")
    with pytest.raises(scn.SceneError) as err:
        scn.validate(base, "with.toml")
    assert err.value.key == "density_filter.k_std"


def test_an_outflow_buffer_over_the_inlet_is_refused(tmp_path):
    d = tomllib.loads((CASES / "channel_small.toml").read_text())
    d["outflow"]["buffer_m"] = 25.0                  # [0, 25) m: back to the inlet at x = 0
    path = write(tmp_path, tomli_w.dumps(d))
    with pytest.raises(scn.SceneError) as err:
        scn.load(path)
    assert "'outflow.buffer_m'" in str(err.value) and "downstream of inflow.x_m" in str(err.value)
    d["outflow"]["buffer_m"] = 0.45
    scn.load(write(tmp_path, tomli_w.dumps(d)))
