"""scripts/uniform_flow.py and mpisph.analysis on synthetic profiles files with
known answers: a uniform reach with noise between non-uniform ones, and a
known log-law vertical profile."""
import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

from mpisph import analysis
from mpisph import calibration as cal
from conftest import ROOT

S0 = 0.01
G = 9.81
H, Q = 2.0, 16.0                     # uniform depth (m) and q (m^2/s)
X0, X1 = 30.0, 80.0                  # the uniform reach (m)
A, DX = 1.3, 0.1                     # E19 slope a (m/s), particle size


def scene():
    th = math.atan(S0)
    return {"physics": {"gravity_m_s2": [G * math.sin(th), -G * math.cos(th)], "alpha": 0.01},
            "particles": {"dx_m": DX}, "walls": {"c_rough": 0.004, "r0_over_dx": 1.0}}


def write_profiles(path, noise=0.002, growth=0.0, u_noise=0.001, seed=1, bed=0.0):
    """100 m of stations every 0.5 m, 40 records; depth H on [X0, X1) with
    relative noise, decreasing upstream and drifting downstream.  The water's
    volume bed lies ``bed`` m above the wall row (profiles' z and surface are
    measured from the wall row; the log law holds from the volume bed)."""
    rng = np.random.default_rng(seed)
    x = np.arange(0.25, 100.0, 0.5)
    t = np.arange(40) * 1.0
    depth = np.empty((len(t), len(x)))
    for r in range(len(t)):
        h = np.where(x < X0, H * (1.05 + 0.2 * (X0 - x) / X0), H)
        h = np.where(x >= X1, H * (1 + 0.01 * (x - X1 + 0.5) * (1 + 0.05 * r)), h)
        depth[r] = h * (1 + noise * rng.standard_normal(len(x))) * (1 + growth * r)
    disch = np.full_like(depth, Q)
    vel = disch / depth
    n = cal.manning_n(H, Q / H, S0)
    ks = cal.ks_from_n(n, H)
    b = cal.log_law_b(Q / H, A, H, ks)
    zc = (np.arange(25) + 0.5) * DX
    zm = np.where(zc < H, zc, np.nan)
    u = np.where(zc < H, A * np.log(np.where(zc < H, zc, 1) / ks) + b, np.nan)
    with h5py.File(path, "w") as h:
        h.attrs["records"] = len(t)
        h.attrs["scene_json"] = json.dumps(scene())
        h["x"], h["time"] = x, t
        for k, v in (("depth", depth), ("velocity", vel), ("discharge", disch), ("momentum", 1000 * disch),
                     ("density", np.full_like(depth, 1000.4)), ("surface", depth + bed),
                     ("froude", vel / np.sqrt(G * depth))):
            h[k] = v
        g = h.create_group("vertical/0")
        g.attrs["x_m"] = 50.0
        g["z"] = zc + bed
        g["u"] = np.tile(u * (1 + u_noise * rng.standard_normal(len(u))), (len(t), 1))
        g["z_mean"] = np.tile(zm + bed, (len(t), 1))
    return dict(n=n, ks=ks, b=b)


def test_uniform_reach_found_with_its_figures(tmp_path):
    truth = write_profiles(tmp_path / "p.h5")
    r = analysis.analyse(tmp_path / "p.h5")
    assert r["x0"] == pytest.approx(X0, abs=1.0) and r["x1"] == pytest.approx(X1, abs=1.0)
    assert r["depth"] == pytest.approx(H, rel=2e-3)
    assert r["velocity"] == pytest.approx(Q / H, rel=2e-3)
    assert r["q"] == pytest.approx(Q, rel=1e-12)
    assert r["manning_n"] == pytest.approx(truth["n"], rel=3e-3)
    assert r["u_star"] == pytest.approx(math.sqrt(G * H * S0), rel=2e-3)
    assert r["d_a"] == pytest.approx(DX / H, rel=2e-3)
    assert r["density"] == pytest.approx(1000.4)


def test_log_law_fit_recovers_a_and_b(tmp_path):
    truth = write_profiles(tmp_path / "p.h5", noise=0.0, u_noise=0.0)
    r = analysis.analyse(tmp_path / "p.h5")
    p = r["profile"]
    assert p["a"] == pytest.approx(A, rel=5e-3)
    assert p["b"] == pytest.approx(truth["b"], rel=5e-3)
    # E24 C_e from those a, b: the root is a stress balance
    d_e = p["c_e"] * DX
    assert G * (H - d_e) * S0 == pytest.approx(0.004 * (A * math.log(d_e / truth["ks"]) + truth["b"]) ** 2, rel=1e-2)
    # the measured eddy viscosity of a log profile is E22's parabola
    # (central differences: second-order error (dz/z)^2 / 3 near the bed)
    z = np.array(p["z"])[3:-1]
    assert np.allclose(np.array(p["nu_measured"])[3:-1], cal.eddy_viscosity(z, H, S0, A), rtol=0.03)


def test_log_law_datum_is_the_volume_bed(tmp_path):
    # the profile is a log law from the bottom of the water column whose depth
    # is H, 0.05 m above the wall row: the volume datum finds that bed and
    # recovers a; the wall datum reads the same layers 0.05 m too high and
    # does not (a/v* off by more than 10 %), so the datum is not a no-op
    truth = write_profiles(tmp_path / "p.h5", noise=0.0, u_noise=0.0, bed=0.05)
    p = analysis.analyse(tmp_path / "p.h5")["profile"]
    assert p["datum"] == "volume" and p["z_bed"] == pytest.approx(0.05, abs=1e-9)
    assert p["a"] == pytest.approx(A, rel=5e-3) and p["b"] == pytest.approx(truth["b"], rel=5e-3)
    u_star = math.sqrt(G * H * S0)
    assert abs(p["a_over_u_star_other"] / (A / u_star) - 1) > 0.1
    w = analysis.analyse(tmp_path / "p.h5", datum="wall")["profile"]
    assert w["a_over_u_star"] == pytest.approx(p["a_over_u_star_other"], rel=1e-12)
    assert w["a_over_u_star_other"] == pytest.approx(p["a_over_u_star"], rel=1e-12)
    with pytest.raises(ValueError, match="datum"):
        analysis.analyse(tmp_path / "p.h5", datum="bed")


def test_tolerances_decide_the_reach(tmp_path):
    write_profiles(tmp_path / "p.h5", noise=0.01)
    # 1 % noise: ranges of about 3 % over the 10 records of the window, so the
    # default 2 % keeps only scattered stations; 8 % takes the whole reach
    r = analysis.analyse(tmp_path / "p.h5")
    assert r["stations"] < 10
    r = analysis.analyse(tmp_path / "p.h5", tol_time=0.08, tol_x=0.08)
    assert r["x0"] <= X0 + 1 and r["x1"] >= X1 - 1          # now it may reach into the gradual ends
    assert r["depth"] == pytest.approx(H, rel=0.02)
    # a flow still rising by 0.5 % per record everywhere has no uniform reach
    write_profiles(tmp_path / "q.h5", growth=0.005)
    with pytest.raises(analysis.AnalysisError, match="no station is steady"):
        analysis.analyse(tmp_path / "q.h5")


def test_script_cli_and_bad_files(tmp_path):
    write_profiles(tmp_path / "p.h5")
    cmd = [sys.executable, str(ROOT / "scripts" / "uniform_flow.py")]
    r = subprocess.run(cmd + [str(tmp_path / "p.h5"), "--png", str(tmp_path / "f.png"), "--json", str(tmp_path / "r.json")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "uniform reach" in r.stdout and "log law E19" in r.stdout
    assert (tmp_path / "f.png").stat().st_size > 10000
    assert json.loads((tmp_path / "r.json").read_text())["depth"] == pytest.approx(H, rel=2e-3)
    (tmp_path / "bad.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)      # truncated
    r = subprocess.run(cmd + [str(tmp_path / "bad.h5")], capture_output=True, text=True)
    assert r.returncode == 2 and "not a readable mpisph profiles file" in r.stderr
    assert "Traceback" not in r.stderr


def write_periodic(path, trend, noise=0.02, seed=2):
    """A periodic reach: 8 stations, 40 records of V = 2 m/s with +-noise
    (relative, the fluctuation of a reach of a few hundred particles) and a
    relative ``trend`` per record, depth 0.3 m."""
    rng = np.random.default_rng(seed)
    t = np.arange(40) * 1.0
    v = 2.0 * (1 + trend * t)[:, None] * (1 + noise * rng.standard_normal((40, 8)))
    depth = np.full((40, 8), 0.3)
    sc = dict(scene(), domain={"periodic_x": True})
    with h5py.File(path, "w") as h:
        h.attrs["records"] = 40
        h.attrs["scene_json"] = json.dumps(sc)
        h["x"], h["time"] = np.arange(8) * 0.5 + 0.25, t
        for k, a in (("depth", depth), ("velocity", v), ("discharge", depth * v), ("density", np.full_like(depth, 1000.0))):
            h[k] = a


def test_periodic_reach_is_one_station_steady_by_its_trend(tmp_path):
    """Per-station fluctuations of +-2 % would fail the station test; a
    periodic reach is judged on its mean velocity's trend instead."""
    write_periodic(tmp_path / "steady.h5", trend=0.0)
    r = analysis.analyse(tmp_path / "steady.h5")
    assert r["stations"] == 8 and r["velocity"] == pytest.approx(2.0, rel=0.01)
    assert r["manning_n"] == pytest.approx(cal.manning_n(0.3, 2.0, S0), rel=0.01)
    write_periodic(tmp_path / "rising.h5", trend=0.005)          # +4.5 % over the last 10 records
    with pytest.raises(analysis.AnalysisError, match="not steady"):
        analysis.analyse(tmp_path / "rising.h5")


def test_viscous_regime_of_a_laminar_profile(tmp_path):
    """A laminar profile under E20's stress, u = (g S0 / nu)(H z - z^2 / 2) + u0,
    with nu = alpha c_s h / 16: the measured mid-depth eddy viscosity is that
    nu (central differences are exact on a parabola), so the ratio is 1;
    with nu doubled it is 2; a scene without the sound speed gives NaN."""
    write_profiles(tmp_path / "p.h5", noise=0.0, u_noise=0.0)
    sc = dict(scene(), particles={"dx_m": DX, "h_over_dx": 1.5})
    sc["physics"].update(sound_speed_factor=10.0, max_speed_m_s=12.0)
    nu_art = 0.01 * 120.0 * 0.15 / 16
    for factor in (1.0, 2.0):
        with h5py.File(tmp_path / "p.h5", "r+") as h:
            h.attrs["scene_json"] = json.dumps(sc)
            z = h["vertical/0/z"][:]
            u = np.where(z < H, G * S0 / (factor * nu_art) * (H * z - z * z / 2) + 5.0, np.nan)
            h["vertical/0/u"][...] = np.tile(u, (h.attrs["records"], 1))
        p = analysis.analyse(tmp_path / "p.h5")["profile"]
        assert p["nu_artificial"] == pytest.approx(nu_art, rel=1e-12)
        assert p["nu_ratio"] == pytest.approx(factor, rel=1e-9)
    assert "x alpha c_s h / 16" in analysis.text(analysis.analyse(tmp_path / "p.h5"))
    write_profiles(tmp_path / "q.h5", noise=0.0, u_noise=0.0)
    assert math.isnan(analysis.analyse(tmp_path / "q.h5")["profile"]["nu_ratio"])
