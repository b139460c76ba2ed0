"""``mpisph calibrate``'s iteration on a stand-in reach whose friction law is
known (n = k C_rough^p), so the test checks the search, not the SPH."""
import json
import math
import tomllib

import h5py
import numpy as np
import pytest

from mpisph import calibrate as calmod
from mpisph import calibration as cal


def power_law(k, p):
    """n = k C^p: V of a reach from E8."""
    return lambda c, depth, s0: depth ** (2 / 3) * math.sqrt(s0) / (k * c ** p)


def band_law(deficit):
    """The band balance with a fixed deficit: V = v_b(C) + deficit."""
    return lambda c, depth, s0: cal.band_speed(c, depth, s0) + deficit


def fake_reach(k, p=None):
    """A run_reach that writes a steady uniform-flow profiles file for the scene's
    C_rough: depth from the fluid block, V from n = k C^p (E8), or from the
    law ``k`` (a function of C, depth and S0) when p is None."""
    law = power_law(k, p) if p is not None else k

    def run(text, folder, comm, log, extensions=3):
        sc = tomllib.loads(text)
        c = sc["walls"]["c_rough"]
        b = sc["fluid"][0]
        depth = b["y_max_m"] - b["y_min_m"]
        gx, gy = sc["physics"]["gravity_m_s2"]
        s0 = gx / -gy
        v = law(c, depth, s0)
        folder.mkdir(parents=True, exist_ok=True)
        rec, ns = 20, 4
        with h5py.File(folder / "profiles.h5", "w") as h:
            h.attrs["records"] = rec
            h.attrs["scene_json"] = json.dumps(sc)
            h["x"] = np.arange(ns) + 0.5
            h["time"] = np.arange(rec, dtype=float)
            for name, val in (("depth", depth), ("velocity", v), ("discharge", depth * v), ("density", 1000.0)):
                h[name] = np.full((rec, ns), val)
        from mpisph.analysis import analyse
        return 1.0, analyse(folder / "profiles.h5"), None
    return run


@pytest.mark.parametrize("p", [0.5, 0.35])
def test_calibrate_converges_to_the_target(monkeypatch, tmp_path, p):
    k = 0.02 / 0.004 ** p                     # n = 0.02 at C_rough = 0.004
    monkeypatch.setattr(calmod, "run_reach", fake_reach(k, p))
    target = 0.025
    r = calmod.calibrate(target, 0.01, 0.1, 0.01, depth=1.0, tol=0.02, out=tmp_path, log=None)
    assert r["converged"]
    assert r["n"] == pytest.approx(target, rel=0.02)
    exact = (target / k) ** (1 / p)
    assert r["c_rough"] == pytest.approx(exact, rel=0.02 / p + 1e-9)
    assert len(r["iterations"]) <= 4
    # the start is the band balance (E31 recorded beside it), and every iteration is recorded
    d = calmod.reach_design(target, 0.01, 0.1, 0.01, depth=1.0)
    assert r["iterations"][0]["c_rough"] == r["start"] == pytest.approx(d["c_rough_balance"], rel=1e-12)
    assert r["e31"] == pytest.approx(cal.c_rough_for_n(target, 1.0, 0.01, 0.1, 0.01), rel=1e-12)
    saved = json.loads((tmp_path / "calibration.json").read_text())
    assert saved["converged"] and len(saved["iterations"]) == len(r["iterations"])
    # the final scene is a valid periodic reach with the calibrated C_rough
    sc = tomllib.loads(r["scene_text"])
    assert sc["walls"]["c_rough"] == pytest.approx(r["c_rough"], rel=1e-5)


def test_calibrate_lands_in_two_runs_where_the_band_deficit_holds(monkeypatch, tmp_path):
    """A stand-in reach that obeys the band balance with a deficit other than
    the relation's: the start misses by more than the tolerance, and the
    balance step from that run lands on the target."""
    d = calmod.reach_design(0.025, 0.01, 0.1, 0.01, depth=1.0)
    deficit = 1.5 * cal.band_deficit(d["d_a"]) * d["u_star"]
    monkeypatch.setattr(calmod, "run_reach", fake_reach(band_law(deficit)))
    r = calmod.calibrate(0.025, 0.01, 0.1, 0.01, depth=1.0, tol=1e-5, out=tmp_path, log=None)
    first, second = r["iterations"][:2]
    assert abs(first["n"] / 0.025 - 1) > 0.01
    assert r["converged"] and len(r["iterations"]) == 2
    assert second["n"] == pytest.approx(0.025, rel=1e-5)     # the scene writes C_rough to 6 figures


def test_calibrate_stops_at_max_iter(monkeypatch, tmp_path):
    monkeypatch.setattr(calmod, "run_reach", fake_reach(0.1, 0.3))      # not the first step's n ~ C^0.5
    r = calmod.calibrate(0.02, 0.01, 0.1, 0.01, depth=1.0, tol=1e-9, max_iter=2, out=tmp_path, log=None)
    assert not r["converged"] and len(r["iterations"]) == 2


def test_calibrate_reach_depth_from_discharge():
    d = calmod.reach_design(0.02, 0.01, 0.1, 0.01, q=20.0)
    assert d["depth"] == pytest.approx(cal.normal_depth(20.0, 0.02, 0.01))
    assert d["q"] == pytest.approx(20.0)


def test_calibrate_end_to_end_with_real_reaches(tmp_path):
    """``mpisph calibrate --model manning`` on a 2 m reach of 3 rows (real
    runs, 4 s each): with a loose tolerance it converges in one run and
    writes the scene; asked for 1e-6 in two runs it stops at --max-iter,
    exits 1 and writes no scene; a non-positive --manning exits 2."""
    from conftest import cli
    common = ["calibrate", "--model", "manning", "--manning", "0.022", "--depth", "0.3", "--slope", "0.01",
              "--dx", "0.1", "--length", "2", "--end-s", "4"]
    ok = cli(common + ["--tol", "0.05", "--out", tmp_path / "ok", "--write-scene", tmp_path / "ok.toml"], timeout=600)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    info = json.loads((tmp_path / "ok" / "calibration.json").read_text())
    assert info["converged"] and len(info["iterations"]) == 1 and info["model"] == "manning"
    sc = tomllib.loads((tmp_path / "ok.toml").read_text())
    assert "manning_friction" in sc["effects"] and sc["walls"]["manning_n"] == pytest.approx(0.022)
    assert abs(info["iterations"][0]["n"] / 0.022 - 1) < 0.05
    tight = cli(common + ["--tol", "1e-6", "--max-iter", "2", "--out", tmp_path / "tight",
                          "--write-scene", tmp_path / "tight.toml"], timeout=600)
    assert tight.returncode == 1 and "not converged" in tight.stdout, tight.stdout + tight.stderr
    assert not (tmp_path / "tight.toml").exists()
    steps = json.loads((tmp_path / "tight" / "calibration.json").read_text())["iterations"]
    assert len(steps) == 2 and steps[1]["c_rough"] == pytest.approx(steps[0]["c_rough"] * 0.022 / steps[0]["n"])
    bad = cli(common[:4] + ["0", "--depth", "0.3", "--slope", "0.01", "--dx", "0.1"])
    assert bad.returncode == 2 and "--manning must be > 0" in bad.stderr
