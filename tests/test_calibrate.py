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


def fake_reach(k, p):
    """A run_reach that writes a steady uniform-flow profiles file for the scene's
    C_rough: depth from the fluid block, V from n = k C^p (E8)."""
    def run(text, folder, comm, log, extensions=3):
        sc = tomllib.loads(text)
        c = sc["walls"]["c_rough"]
        b = sc["fluid"][0]
        depth = b["y_max_m"] - b["y_min_m"]
        gx, gy = sc["physics"]["gravity_m_s2"]
        s0 = gx / -gy
        n = k * c ** p
        v = depth ** (2 / 3) * math.sqrt(s0) / n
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
    # the E31 start, and every iteration is recorded
    assert r["iterations"][0]["c_rough"] == pytest.approx(r["e31"])
    saved = json.loads((tmp_path / "calibration.json").read_text())
    assert saved["converged"] and len(saved["iterations"]) == len(r["iterations"])
    # the final scene is a valid periodic reach with the calibrated C_rough
    sc = tomllib.loads(r["scene_text"])
    assert sc["walls"]["c_rough"] == pytest.approx(r["c_rough"], rel=1e-5)


def test_calibrate_stops_at_max_iter(monkeypatch, tmp_path):
    monkeypatch.setattr(calmod, "run_reach", fake_reach(0.1, 0.3))      # not the first step's n ~ C^0.5
    r = calmod.calibrate(0.02, 0.01, 0.1, 0.01, depth=1.0, tol=1e-9, max_iter=2, out=tmp_path, log=None)
    assert not r["converged"] and len(r["iterations"]) == 2


def test_calibrate_reach_depth_from_discharge():
    d = calmod.reach_design(0.02, 0.01, 0.1, 0.01, q=20.0)
    assert d["depth"] == pytest.approx(cal.normal_depth(20.0, 0.02, 0.01))
    assert d["q"] == pytest.approx(20.0)
