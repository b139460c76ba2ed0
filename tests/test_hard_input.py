"""Hard input and the blow-up guard: each case gets a clear message naming
the file and key (or the particle, step and effect), a non-zero exit, and no
valid-looking output; random mutations of valid scenes either load or fail
with a SceneError, never with a traceback (hypothesis)."""
import copy
import json
import math
import tomllib

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mpisph import checkpoint
from mpisph.scene import SceneError, from_dict, load
from mpisph.cost import estimate
from conftest import CASES, PY, ROOT, cli, mpirun

import subprocess


def scene_text(path, **subs):
    s = path.read_text()
    for old, new in subs.items():
        assert old in s, old
        s = s.replace(old, new)
    return s


# --- the blow-up guard -----------------------------------------------------------

@pytest.mark.parametrize("what,subs,expect", [
    # c_s = 1 x max speed: the water is far too compressible, the density leaves +-20 %
    ("density", {"sound_speed_factor = 10.0": "sound_speed_factor = 1.0"}, "density out of bounds"),
    # a wall 5000 times too soft: the column sinks through the bed
    ("wall", {"d0_m2_s2 = 5.0 ": "d0_m2_s2 = 0.001 "}, "particle beyond a wall"),
])
def test_blow_up_guard_stops_every_rank(tmp_path, what, subs, expect):
    scene = tmp_path / f"{what}.toml"
    scene.write_text(scene_text(CASES / "dam_break.toml", **subs))
    out = tmp_path / "run"
    r = mpirun(2, ["-m", "mpisph", "run", scene, "--out", out])
    assert r.returncode != 0
    err = r.stderr
    assert err.count("mpisph: error: blow-up at step") == 1, err          # said once, by rank 0
    assert expect in err and "particle id" in err and "acceleration by effect" in err, err
    assert "lennard_jones_walls" in err and "Traceback" not in err, err
    marker = json.loads((out / "run.json").read_text())
    assert marker["status"] == "failed" and expect in marker["error"]
    with h5py.File(out / "blowup_last_good.h5", "r") as h:
        ids = h["particles/id"][:]
        assert len(ids) == 1250 and len(np.unique(ids)) == 1250           # the whole, last good state
        assert np.all(np.isfinite(h["particles/x"][:]))
        assert 0 < h.attrs["t"] and h.attrs["step"] % 10 == 0


def test_blow_up_found_at_the_start_is_diagnosed_not_crashed():
    """A particle placed behind the bed (0.9 r0 below it, so the start's
    clearing does not see it as too close): the guard's check at step 0 finds
    it and its diagnosis evaluates every effect on it before any stage has
    built cell lists.  That read past the pair loop's arrays (a bus error,
    measured) until the diagnosis binned the particles itself; now BlowUp
    names the particle and finite accelerations of every effect."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.guard import BlowUp
    from mpisph.simulation import Simulation
    sc = load(CASES / "still_water.toml")
    comm = world()
    sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
    f = sim.fluid
    k = int(np.argmin(f.y[:f.n_owned] + 1e-3 * f.x[:f.n_owned]))
    f.y[k] = -0.9 * sc.r0
    with pytest.raises(BlowUp) as exc:
        sim.run(max_steps=20, write=False)
    msg = str(exc.value)
    assert "blow-up at step 0" in msg and "particle beyond a wall" in msg and f"particle id {int(f.id[k])}" in msg
    for name in ("pressure+artificial_viscosity", "gravity", "lennard_jones_walls"):
        assert name + " (" in msg, msg
    assert "nan" not in msg.split("acceleration by effect")[1], msg


def test_time_step_floor_stops_a_run(tmp_path):
    out = tmp_path / "run"
    r = cli(["run", ROOT / "tests" / "hard" / "wall_hit.toml", "--out", out])
    assert r.returncode == 1
    assert "fell below time.dt_min_s" in r.stderr and "particle id 0" in r.stderr, r.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "failed"


# --- scenes that cannot run -----------------------------------------------------

def test_time_step_below_the_floor_is_refused_at_load(tmp_path):
    p = tmp_path / "fine.toml"
    # an expected speed 10^4 times too large: c_s = 313 km/s, dt = 3.5e-8 s, 1.4e8 steps for 5 s
    p.write_text(scene_text(CASES / "still_water.toml", **{"max_speed_m_s = 3.13": "max_speed_m_s = 31300.0"}))
    with pytest.raises(SceneError, match=r"time.dt_min_s.*the time step would be"):
        load(p)
    r = cli(["run", p, "--out", tmp_path / "run"])
    assert r.returncode == 2 and "time.dt_min_s" in r.stderr and not (tmp_path / "run").exists()


def test_inflow_that_cannot_be_delivered(tmp_path):
    p = tmp_path / "q.toml"
    p.write_text(scene_text(ROOT / "tests" / "restart" / "channel_restart.toml",
                            **{"discharge_m2s = 1.0": "discharge_m2s = 20.0"}))
    with pytest.raises(SceneError, match=r"inflow.discharge_m2s.*needs an inflow velocity of 50 m/s"):
        load(p)
    r = cli(["check", p])
    assert r.returncode == 2 and "physics.max_speed_m_s" in r.stderr


def test_channel_too_short_for_the_rank_count(tmp_path):
    p = tmp_path / "short.toml"
    # 0.2 m of domain: 5 cell columns, fewer than 2 slabs x 3 halo columns
    p.write_text(scene_text(CASES / "still_water.toml", **{
        "x_min_m = -0.2\nx_max_m = 2.2": "x_min_m = -0.05\nx_max_m = 0.15",
        "[2.0, 0.0, 2.0, 1.5]": "[0.1, 0.0, 0.1, 1.5]", "[0.0, 0.0, 2.0, 0.0]": "[0.0, 0.0, 0.1, 0.0]",
        "x_max_m = 1.975": "x_max_m = 0.075"}))
    load(p)                                                # fine on one rank
    r = mpirun(2, ["-m", "mpisph", "run", p, "--out", tmp_path / "run"])
    assert r.returncode == 2
    assert r.stderr.count("too short for the halo on 2 ranks") == 1, r.stderr
    assert "use at most 1 ranks" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("script,kind", [("summary.py", "profiles"), ("profiles.py", "profiles"),
                                         ("uniform_flow.py", "profiles"), ("front.py", "snapshots")])
def test_scripts_refuse_truncated_files(tmp_path, script, kind):
    """A run's HDF5 file cut in half (a full disk, a copy that died)."""
    src = tmp_path / "run"
    r = cli(["run", ROOT / "tests" / "restart" / "channel_restart.toml", "--out", src])
    assert r.returncode == 0, r.stderr
    data = (src / f"{kind}.h5").read_bytes()
    bad = tmp_path / f"{kind}.h5"
    bad.write_bytes(data[:len(data) // 2])
    for f in (bad, tmp_path / "missing.h5"):
        r = subprocess.run([PY, ROOT / "scripts" / script, f], capture_output=True, text=True, cwd=tmp_path)
        assert r.returncode == 2, (script, r.stdout, r.stderr)
        assert str(f.name) in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_checkpoint_validity_is_checked(tmp_path):
    p = tmp_path / "checkpoint_000000010.h5"
    p.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    assert not checkpoint.valid(p) and checkpoint.latest(tmp_path) is None


# --- the parser under random mutation --------------------------------------------

SCENES = [tomllib.loads(p.read_text()) for p in sorted(CASES.glob("*.toml"))]
VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 6, 10 ** 6),
                   st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                   st.lists(st.floats(-10, 10), max_size=5), st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))


def _paths(d, prefix=()):
    for k, v in d.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))
        if isinstance(v, list) and v and isinstance(v[0], dict):
            for i, item in enumerate(v):
                yield from _paths(item, prefix + (k, i))


def _parent(d, path):
    for k in path[:-1]:
        d = d[k]
    return d


@st.composite
def mutated(draw):
    d = copy.deepcopy(draw(st.sampled_from(SCENES)))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(d))
        path = draw(st.sampled_from(paths))
        parent = _parent(d, path)
        op = draw(st.sampled_from(["set", "delete", "unknown", "scale"]))
        if op == "set":
            v = draw(VALUES)
            if v is None:
                continue
            parent[path[-1]] = v
        elif op == "delete" and isinstance(parent, dict):
            parent.pop(path[-1], None)
        elif op == "unknown" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=6))] = draw(st.integers())
        elif op == "scale" and isinstance(parent[path[-1]], (int, float)) and not isinstance(parent[path[-1]], bool):
            parent[path[-1]] = parent[path[-1]] * draw(st.sampled_from([-1, 0, 1e-9, 1e9]))
    return d


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_scene_parser_under_random_mutation(data):
    try:
        scene = from_dict(data, "mutated.toml")
    except SceneError as exc:
        msg = str(exc)
        assert msg.startswith("mutated.toml"), msg
        return
    # a scene that loads can be estimated and described (what `mpisph check` does)
    e = estimate(scene)
    assert (e["n_fluid"] >= 1 or "inflow" in scene.effects) and math.isfinite(e["dt"]) and e["dt"] > 0
    scene.resolved()
    scene.to_json()


def test_warmup_compiles_every_effect():
    """The set-up's `mpisph warmup` scene (every effect) is itself a valid scene."""
    r = cli(["warmup"], timeout=600)
    assert r.returncode == 0, r.stderr
    assert "compiled and cached" in r.stdout


def test_periodic_reach_shorter_than_the_halo_is_bad_input(tmp_path):
    """A periodic reach shorter than twice the halo width (0.4 m at
    dx = 0.05 m) is refused with exit 2 and a message, not a traceback."""
    p = tmp_path / "tiny.toml"
    p.write_text(CASES.joinpath("periodic_channel_small.toml").read_text().replace("4.0", "0.3"))
    r = cli(["run", p, "--out", tmp_path / "run"])
    assert r.returncode == 2, r.stderr
    assert "shorter than twice the halo width" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "run" / "snapshots.h5").exists()


def test_diagnosis_reports_an_effect_it_could_not_evaluate():
    """The guard's diagnosis evaluates every effect on the failing particle;
    one that raises there is named with its error in the report, not dropped."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.guard import BlowUp
    from mpisph.simulation import Simulation
    sc = load(CASES / "still_water.toml")
    sim = Simulation(sc, SlabDecomposition.factory(world()), None, log=None)

    class Broken:
        name = "broken_effect"

        def rates(self, ctx):
            raise ZeroDivisionError("the test's effect fails")
    sim.stepper.rate_hooks.append(Broken().rates)
    f = sim.fluid
    f.y[0] = -0.9 * sc.r0                      # behind the bed: the check at step 0 fails
    with pytest.raises(BlowUp) as exc:
        sim.guard.check(force=True)
    assert "broken_effect could not be evaluated for the diagnosis: ZeroDivisionError" in str(exc.value)


@pytest.mark.parametrize("change,key", [
    ({"particles": {"dx_m": 10 ** 400}}, "particles.dx_m"),          # an integer no float can hold
    ({"time": {"end_s": 1e300}}, "time.end_s"),                      # more steps than any run
    ({"time": {"dt_max_s": 1e-300, "dt_min_s": 1e-301}}, "time.end_s"),
    ({"physics": {"max_speed_m_s": 1.634266486238469e307}}, "time.dt_min_s"),   # c_s + max speed = inf, a step of 0
])
def test_overflowing_values_are_bad_input(change, key):
    """Values the random mutations found to overflow in mpisph check's cost
    estimate (OverflowError) or in the Courant step (ZeroDivisionError, found
    2026-12-20) are refused at load with the key named."""
    d = copy.deepcopy(SCENES[0])
    for section, kv in change.items():
        d.setdefault(section, {}).update(kv)
    with pytest.raises(SceneError) as err:
        from_dict(d, "big.toml")
    assert err.value.key == key, str(err.value)
