"""Probes and gauges (mpisph.probes, probes.h5): hydrostatic pressure and the
free surface in still water, 1 rank = 2 ranks, a restart that continues every
series without a gap or a duplicate, and bad [[probes]] / [[gauges]] refused."""
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest
import tomli_w

from conftest import CASES, ROOT, cli, mpirun
from mpisph.scene import SceneError, from_dict

G, RHO0, ETA0, DX = 9.81, 1000.0, 1.025, 0.05      # cases/still_water.toml


def scene(end_s, tmp, name="sw.toml"):
    d = tomllib.loads((CASES / "still_water.toml").read_text())
    d["time"]["end_s"] = end_s
    d["output"]["snapshot_interval_s"] = end_s
    d["probes"] = [dict(name="mid", x_m=1.0, y_m=0.5, interval_s=0.05),
                   dict(name="above", x_m=1.0, y_m=1.4, interval_s=0.05)]
    d["gauges"] = [dict(name="centre", x_m=1.0, interval_s=0.05),
                   dict(name="side", x_m=0.3, y_min_m=0.0, y_max_m=1.5, interval_s=0.1)]
    p = tmp / name
    p.write_text(tomli_w.dumps(d))
    return p


def series(folder):
    out = {}
    with h5py.File(folder / "probes.h5", "r") as h:
        for kind in ("probes", "gauges"):
            for name, g in h[kind].items():
                n = int(g.attrs["records"])
                out[f"{kind}/{name}"] = {k: g[k][:n] for k in g}
    return out


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    """Still water for 5 s on one rank (about 20 s)."""
    tmp = tmp_path_factory.mktemp("sw")
    r = cli(["run", scene(5.0, tmp), "--out", tmp / "run"], timeout=240)
    assert r.returncode == 0, r.stderr
    return tmp / "run"


def test_probe_reads_hydrostatic_pressure_and_gauge_the_surface(settled):
    """At t = 0 (hydrostatic start) the mid-depth probe reads rho0 g (eta - z)
    to 1e-9 and the gauges eta to 1e-3 dx; over t = 3..5 s, once the start's
    pressure waves have decayed, the probe's mean is within 1 % of rho0 g
    (eta - z) with eta the gauge's mean, and the gauges read the top particle
    + dx/2 of the last snapshot within dx/2; above the water the probe is NaN."""
    s = series(settled)
    mid, centre, side = s["probes/mid"], s["gauges/centre"], s["gauges/side"]
    assert len(mid["time"]) == len(centre["time"]) == 101 and len(side["time"]) == 51
    assert np.array_equal(mid["time"], centre["time"])
    assert mid["p"][0] == pytest.approx(RHO0 * G * (ETA0 - 0.5), rel=1e-9)
    assert abs(centre["eta"][0] - ETA0) < 1e-3 * DX and abs(side["eta"][0] - ETA0) < 1e-3 * DX
    late = mid["time"] > 3.0
    ref = RHO0 * G * (centre["eta"][late].mean() - 0.5)
    assert abs(mid["p"][late].mean() / ref - 1) < 0.01, mid["p"][late].mean() / ref - 1
    assert np.all(np.isfinite(mid["p"])) and np.all(mid["kernel_sum"] > 0.99)
    with h5py.File(settled / "snapshots.h5", "r") as h:
        last = sorted(k for k in h if k.startswith("snap_"))[-1]
        x, y = h[last]["x"][:], h[last]["y"][:]
    for g, xg in ((centre, 1.0), (side, 0.3)):
        top = y[np.abs(x - xg) < DX].max() + DX / 2
        assert abs(g["eta"][-1] - top) < DX / 2, (xg, g["eta"][-1], top)
    above = s["probes/above"]
    assert np.all(np.isnan(above["p"])) and np.all(above["kernel_sum"] == 0)


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """0.4 s of still water: 1 rank, 2 ranks, and 1 rank stopped after 500
    steps (a checkpoint) and restarted."""
    tmp = tmp_path_factory.mktemp("short")
    p = scene(0.4, tmp)
    out = {}
    for tag, n in (("one", 1), ("two", 2)):
        r = mpirun(n, ["-m", "mpisph", "run", p, "--out", tmp / tag], timeout=120)
        assert r.returncode == 0, r.stderr
        out[tag] = tmp / tag
    r = cli(["run", p, "--out", tmp / "split", "--stop-after-steps", "500"])
    assert r.returncode == 0 and "stopped at" in r.stdout, r.stderr
    out["stopped"] = series(tmp / "split")
    r = cli(["run", p, "--restart", tmp / "split"])
    assert r.returncode == 0 and "restarted from" in r.stdout, r.stderr
    out["split"] = tmp / "split"
    return out


def test_probes_same_on_one_and_two_ranks(short_runs):
    one, two = series(short_runs["one"]), series(short_runs["two"])
    assert set(one) == set(two) == {"probes/mid", "probes/above", "gauges/centre", "gauges/side"}
    for k in one:
        for f in one[k]:
            a, b = one[k][f], two[k][f]
            assert a.shape == b.shape and np.array_equal(np.isnan(a), np.isnan(b)), (k, f)
            ok = ~np.isnan(a)
            assert np.allclose(a[ok], b[ok], rtol=1e-10, atol=1e-12), (k, f)


def test_restart_continues_every_series_without_gap_or_duplicate(short_runs):
    whole, split, stopped = series(short_runs["one"]), series(short_runs["split"]), short_runs["stopped"]
    for k in whole:
        assert 0 < len(stopped[k]["time"]) < len(whole[k]["time"]), k      # stopped part-way
        assert np.array_equal(whole[k]["time"], split[k]["time"]), k        # no gap, no duplicate
        for f in whole[k]:
            a, b = whole[k][f], split[k][f]
            ok = ~np.isnan(a)
            assert np.array_equal(ok, ~np.isnan(b)) and np.allclose(a[ok], b[ok], rtol=1e-10, atol=1e-12), (k, f)


def test_probes_script_prints_and_draws(short_runs, tmp_path):
    png = tmp_path / "p.png"
    r = subprocess.run([sys.executable, ROOT / "scripts" / "probes.py", short_runs["one"] / "probes.h5", "--png", png],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "probes/mid" in r.stdout and "gauges/side" in r.stdout and png.stat().st_size > 10_000
    # --csv: every sample of every series, the same numbers as the file holds
    import csv
    from mpisph import readers
    table = tmp_path / "p.csv"
    r = subprocess.run([sys.executable, ROOT / "scripts" / "probes.py", short_runs["one"] / "probes.h5", "--csv",
                        table], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(table)))
    data = readers.probes(short_runs["one"] / "probes.h5")
    assert len(rows) == sum(len(s["time"]) for s in data.values())
    mid = [row for row in rows if row["series"] == "probes/mid"]
    p = data["probes/mid"]["p"]
    assert len(mid) == len(p) and all((row["p"] == "") == bool(np.isnan(v)) for row, v in zip(mid, p))
    assert all(float(row["p"]) == pytest.approx(v, rel=1e-7) for row, v in zip(mid, p) if row["p"])
    r = subprocess.run([sys.executable, ROOT / "scripts" / "probes.py", tmp_path / "missing.h5"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "missing.h5" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("entry,key,words", [
    ({"probes": [{"name": "a", "x_m": 5.0, "y_m": 0.5}]}, "probes[0].x_m", "domain's x range"),
    ({"probes": [{"name": "a b", "x_m": 1.0, "y_m": 0.5}]}, "probes[0].name", "letters, digits"),
    ({"probes": [{"name": "a", "x_m": 1.0, "y_m": 0.5, "interval_s": 0}]}, "probes[0].interval_s", "> 0"),
    ({"gauges": [{"name": "g", "x_m": 1.0}, {"name": "g", "x_m": 1.5}]}, "gauges[1].name", "names two gauges"),
    ({"gauges": [{"name": "g", "x_m": 1.0, "y_min_m": 1.0, "y_max_m": 0.5}]}, "gauges[0].y_max_m", "y_min_m < y_max_m"),
    ({"gauges": [{"name": "g", "x": 1.0}]}, "gauges[0].x", "unknown key"),
])
def test_bad_probes_and_gauges_are_refused(entry, key, words):
    d = tomllib.loads((CASES / "still_water.toml").read_text())
    d.update(entry)
    with pytest.raises(SceneError) as exc:
        from_dict(d, "still_water.toml")
    assert f"'{key}'" in str(exc.value) and words in str(exc.value), str(exc.value)


def test_probes_and_gauges_change_nothing_in_the_flow(tmp_path):
    """The dam break run with four probes and gauges sampling every 10 ms
    (to t = 0.04 s) ends in the state of the run without them, bitwise."""
    from conftest import run_scene
    base = tomllib.loads((CASES / "dam_break.toml").read_text())
    base["time"]["end_s"] = 0.04
    base["output"]["snapshot_interval_s"] = 0.04
    with_probes = dict(base, probes=[dict(name="p1", x_m=0.3, y_m=0.05, interval_s=0.01),
                                     dict(name="p2", x_m=0.1, y_m=0.2, interval_s=0.01)],
                       gauges=[dict(name="g1", x_m=0.2, interval_s=0.01), dict(name="g2", x_m=0.5, interval_s=0.01)])
    states = []
    for i, d in enumerate((base, with_probes)):
        (tmp_path / f"r{i}").mkdir()
        sim = run_scene(from_dict(d), folder=tmp_path / f"r{i}")
        states.append(sim.gather_state())
    assert (tmp_path / "r1" / "probes.h5").exists() and not (tmp_path / "r0" / "probes.h5").exists()
    for k in ("x", "y", "vx", "vy", "rho", "id"):
        assert np.array_equal(states[0][k], states[1][k]), k
