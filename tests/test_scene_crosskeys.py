"""Scenes: the checks across keys that the types and bounds alone let through
(a section without its effect, an effect without its section, water above
the domain, an outlet or profile station outside the domain or past the
bed, an implausible bed coefficient), and "did you mean" for a misspelt key
or effect.  Each is a SceneError naming the key; `mpisph check` exits 2."""
import copy
import tomllib

import pytest
import tomli_w

from mpisph import scene as scn
from conftest import CASES, ROOT, cli

CHANNEL = tomllib.loads((CASES / "channel_small.toml").read_text())
STILL = tomllib.loads((CASES / "still_water.toml").read_text())


def changed(base, **changes):
    """A copy of the scene table ``base`` with ``section__key=value`` set (a
    value of None removes the key or section)."""
    d = copy.deepcopy(base)
    for dotted, value in changes.items():
        node = d
        keys = dotted.split("__")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        if value is None:
            node.pop(keys[-1], None)
        else:
            node[keys[-1]] = value
    return d


def without(effects, name):
    return [e for e in effects if e != name]


def refused(tmp_path, d, name="bad.toml"):
    """The SceneError that loading ``d`` written as a scene file raises."""
    p = tmp_path / name
    p.write_text(tomli_w.dumps(d))
    with pytest.raises(scn.SceneError) as err:
        scn.load(p)
    return err.value


def loads(tmp_path, d, name="ok.toml"):
    p = tmp_path / name
    p.write_text(tomli_w.dumps(d))
    return scn.load(p)


def test_every_case_and_test_scene_still_loads():
    for p in sorted(CASES.glob("*.toml")) + sorted((ROOT / "tests").glob("**/*.toml")):
        assert scn.load(p).effects, p


# --- 1. sections and effects ---------------------------------------------------------------------------------

def test_an_outflow_section_without_the_outflow_effect_is_refused(tmp_path):
    """The example that slipped through: [outflow] given, "outflow" not in
    effects, so the channel had no outlet."""
    d = changed(CHANNEL, effects=without(CHANNEL["effects"], "outflow"))
    err = refused(tmp_path, d)
    assert err.key == "outflow"
    assert "add 'outflow' to effects or remove [outflow]" in err.message and "no outlet" in err.message
    with pytest.raises(scn.SceneError) as code:                 # refused in from_dict too: it sees the raw keys
        scn.from_dict(d, "bad.toml")
    assert code.value.key == "outflow"


def test_any_effect_section_without_its_effect_is_refused(tmp_path):
    for section, (_, effect) in scn.EFFECT_SECTIONS.items():
        base = changed(STILL, **{section: {}})
        err = refused(tmp_path, base)
        assert err.key == section and f"add {effect!r} to effects or remove [{section}]" in err.message
    # with the effect named, the same section is fine
    ok = changed(STILL, density_filter={"k_std": 3.0}, effects=STILL["effects"] + ["density_filter"])
    assert loads(tmp_path, ok).density_filter.k_std == 3.0


def test_an_effect_whose_section_has_no_usable_defaults_needs_it_in_a_file(tmp_path):
    err = refused(tmp_path, changed(CHANNEL, outflow=None))
    assert err.key == "outflow" and "no [outflow] section" in err.message and "x_m" in err.message
    err = refused(tmp_path, changed(CHANNEL, inflow=None))
    assert err.key == "inflow" and "discharge_m2s" in err.message and "depth_m" in err.message
    err = refused(tmp_path, changed(CHANNEL, inflow__discharge_m2s=None))
    assert err.key == "inflow.discharge_m2s" and "must be given" in err.message
    err = refused(tmp_path, changed(CHANNEL, outflow={"buffer_m": 0.45}))
    assert err.key == "outflow.x_m"
    # the keys with meaningful defaults may be left out
    assert loads(tmp_path, changed(CHANNEL, inflow__bed_y_m=None, inflow__controlled_zone_dx=None)).inflow.bed_y_m == 0


def test_a_scene_built_in_code_may_keep_the_defaults():
    """mpisph warmup's scene names every effect on the defaults (no [inflow],
    no [outflow], whose x_m = 1e30 then removes nothing): from_dict takes it."""
    sc = scn.from_dict({
        "effects": without(list(scn.EFFECTS), "manning_friction"),
        "domain": {"x_min_m": -0.1, "x_max_m": 1.1, "y_min_m": -0.1, "y_max_m": 1.0},
        "particles": {"dx_m": 0.1}, "physics": {"max_speed_m_s": 2.5},
        "walls": {"segments": [[0.0, 0.0, 1.0, 0.0]], "dxc_m": 0.04},
        "fluid": [{"x_min_m": 0.0, "x_max_m": 1.0, "y_min_m": 0.05, "y_max_m": 0.45, "vx_m_s": 1.0}],
        "time": {"end_s": 0.001}}, "<warmup>")
    assert sc.outflow.x_m == scn.OUTLET_UNSET


# --- 2. water above the domain ---------------------------------------------------------------------------------

def test_an_inflow_deeper_than_the_domain_is_refused(tmp_path):
    """The example that slipped through: domain.y_max_m = 1.0 under an inflow of 2.06 m."""
    d = changed(CHANNEL, domain__y_max_m=1.0, inflow__depth_m=2.06)
    err = refused(tmp_path, d)
    assert err.key == "inflow.depth_m"
    assert "domain.y_max_m = 1" in err.message and "inflow.bed_y_m + inflow.depth_m" in err.message
    assert "2.06" in err.message
    # the bed's height counts: 0.4 m of water on a bed at 0.7 m tops 1.1 m
    err = refused(tmp_path, changed(CHANNEL, domain__y_max_m=1.0, inflow__bed_y_m=0.7))
    assert err.key == "inflow.depth_m"
    loads(tmp_path, changed(CHANNEL, domain__y_max_m=2.1, inflow__depth_m=2.06))


def test_a_fluid_block_above_the_domain_is_refused(tmp_path):
    top = STILL["domain"]["y_max_m"]
    blocks = copy.deepcopy(STILL["fluid"])
    blocks[-1]["y_max_m"] = top + 0.5
    err = refused(tmp_path, changed(STILL, fluid=blocks))
    assert err.key == f"fluid[{len(blocks) - 1}].y_max_m" and f"domain.y_max_m = {top:g}" in err.message


# --- 3. the outlet and the profile stations --------------------------------------------------------------------

def test_an_outlet_past_the_domain_and_the_bed_is_refused(tmp_path):
    """The example that slipped through: outflow.x_m = 400 in a domain and a bed ending at 301 m."""
    long = changed(CHANNEL, domain__x_max_m=301.0, walls__segments=[[-0.5, 0.0, 301.0, 0.0]],
                   profiles__x_end_m=300.0, outflow__x_m=400.0)
    err = refused(tmp_path, long)
    assert err.key == "outflow.x_m" and "domain.x_max_m" in err.message and "301" in err.message
    # inside the domain, past the bed's end
    err = refused(tmp_path, changed(long, domain__x_max_m=401.0))
    assert err.key == "outflow.x_m" and "past the end of the bed" in err.message and "walls.segments" in err.message
    # upstream of the domain (and of the inlet)
    err = refused(tmp_path, changed(CHANNEL, outflow__x_m=-3.0))
    assert err.key == "outflow.x_m" and "domain.x_min_m" in err.message
    # on the domain's and the bed's end is fine
    assert loads(tmp_path, changed(long, outflow__x_m=301.0)).outflow.x_m == 301.0


def test_an_outlet_set_to_the_code_default_in_a_file_is_still_checked(tmp_path):
    err = refused(tmp_path, changed(CHANNEL, outflow__x_m=scn.OUTLET_UNSET))
    assert err.key == "outflow.x_m"


def test_profile_stations_outside_the_domain_are_refused(tmp_path):
    for key, value in (("x_start_m", -5.0), ("x_end_m", 30.0), ("vertical_x_m", [20.0, 40.0])):
        err = refused(tmp_path, changed(CHANNEL, **{f"profiles__{key}": value}))
        assert err.key == f"profiles.{key}" and "domain.x_min_m, domain.x_max_m" in err.message
    # without profile records (interval_s = 0) the stations are not used
    loads(tmp_path, changed(CHANNEL, profiles__interval_s=0.0, profiles__x_end_m=30.0))


# --- 4. the bed's coefficients ----------------------------------------------------------------------------------

def manning_channel(n):
    effects = without(CHANNEL["effects"], "friction") + ["manning_friction"]
    return changed(CHANNEL, effects=effects, walls__c_rough=None, walls__manning_n=n)


def test_an_implausible_manning_n_is_refused(tmp_path):
    """The example: walls.manning_n = 3.0 (for 0.03)."""
    lo, hi = scn.MANNING_N_RANGE
    for n in (3.0, 0.3, 0.002):
        err = refused(tmp_path, manning_channel(n))
        assert err.key == "walls.manning_n" and f"[{lo:g}, {hi:g}]" in err.message, err.message
    for n in (lo, 0.0074, 0.0213, hi):          # 0.0074: the paper's smoothest row (cases/reference)
        assert loads(tmp_path, manning_channel(n)).walls.manning_n == n
    # a bed model the scene does not run is not held to it
    assert loads(tmp_path, changed(CHANNEL, walls__manning_n=3.0)).walls.manning_n == 3.0


def test_an_implausible_c_rough_is_refused(tmp_path):
    lo, hi = scn.C_ROUGH_RANGE
    err = refused(tmp_path, changed(CHANNEL, walls__c_rough=0.4))
    assert err.key == "walls.c_rough" and f"[{lo:g}, {hi:g}]" in err.message
    for c in (0.0, 0.0005, 0.008, 0.02, hi):     # frictionless, Table 1's extremes, the cases' largest
        assert loads(tmp_path, changed(CHANNEL, walls__c_rough=c)).walls.c_rough == c


def test_the_coefficients_in_the_repository_lie_in_the_ranges():
    import csv
    lo, hi = scn.C_ROUGH_RANGE
    rows = [r for t in ("table1", "table2") for r in csv.DictReader(open(CASES / "reference" / f"{t}_calibration.csv"))]
    assert all(lo <= float(r["c_rough"]) <= hi for r in rows)
    lo, hi = scn.MANNING_N_RANGE
    assert all(lo <= float(r["manning_n"]) <= hi for r in rows if "manning_n" in r)


# --- the command line -------------------------------------------------------------------------------------------

def test_mpisph_check_refuses_a_bad_scene_with_exit_2_and_writes_nothing(tmp_path):
    d = changed(CHANNEL, effects=without(CHANNEL["effects"], "outflow"), output__folder=str(tmp_path / "out"))
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(d))
    r = cli(["check", path])
    assert r.returncode == 2, r.stdout + r.stderr
    assert "'outflow'" in r.stderr and "add 'outflow' to effects or remove [outflow]" in r.stderr
    assert str(path) in r.stderr and "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"], "nothing may be written"


# --- 5. did you mean ----------------------------------------------------------------------------------------------

def test_did_you_mean_for_a_misspelt_key_section_or_effect(tmp_path):
    err = refused(tmp_path, changed(CHANNEL, domain__x_max=26.0))
    assert err.key == "domain.x_max" and "did you mean 'x_max_m'? allowed in [domain]:" in err.message
    d = changed(CHANNEL, domian=CHANNEL["domain"])
    err = refused(tmp_path, d)
    assert err.key == "domian" and "did you mean 'domain'?" in err.message
    err = refused(tmp_path, changed(CHANNEL, effects=without(CHANNEL["effects"], "outflow") + ["outflow_"]))
    assert err.key == "effects" and "unknown effect 'outflow_'; did you mean 'outflow'?" in err.message
    err = refused(tmp_path, changed(CHANNEL, walls__qqq=1))
    assert "did you mean" not in err.message and "allowed in [walls]" in err.message
