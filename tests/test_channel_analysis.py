"""mpisph.channel on profiles of known answer: the 1D gradually-varied-flow
depth, the uniform reach, and the Manning n by E8 and by the energy line."""
import math

import numpy as np
import pytest

from mpisph import calibration as cal
from mpisph.channel import SUB_REACH_M, normal_depth_profile, reach_n, uniform_reach
from conftest import script

G = 9.81
S0 = 0.01


def table(x, depth, q, theta=math.atan(S0)):
    """A station table (the columns reach_n reads) for depths along x at discharge q."""
    v = q / depth
    bed = -x * math.sin(theta)
    wse = bed + depth / math.cos(theta)
    return dict(x_m=x, depth_m=depth, velocity_m_s=v, q_m2_s=np.full(len(x), q), egl_m=wse + v * v / (2 * G))


@pytest.mark.parametrize("q,n,start", [(2.0, 0.022, 0.82), (8.0, 0.022, 0.82), (1.0, 0.014, 1.2)])
def test_gradually_varied_flow_reaches_the_normal_depth(q, n, start):
    """Supercritical from below (S3) or above (S2) the normal depth: the depth
    moves monotonically to E8's normal depth, to 0.1 % after 25
    linearised relaxation lengths 3 H (Fr^2 - 1) / (10 S0)."""
    h_n = float(cal.normal_depth(q, n, S0))
    fr2 = q * q / (G * h_n ** 3)
    assert fr2 > 1.2
    relax = 3 * h_n * (fr2 - 1) / (10 * S0)
    x = np.linspace(0.0, 25 * relax, 2001)
    h = normal_depth_profile(q, n, S0, x, start * h_n, G)
    assert np.all(np.isfinite(h))
    steps = np.diff(h)
    assert np.all(steps >= 0) if start < 1 else np.all(steps <= 0)
    assert h[-1] == pytest.approx(h_n, rel=1e-3)
    # the first step follows dH/dx = (S0 - S_f) / (cos - Fr^2)
    h0 = start * h_n
    slope0 = (math.sin(math.atan(S0)) - n * n * q * q / h0 ** (10 / 3)) / (math.cos(math.atan(S0)) - q * q / (G * h0 ** 3))
    assert (h[1] - h[0]) / (x[1] - x[0]) == pytest.approx(slope0, rel=0.02)


def test_reach_n_reads_the_n_of_a_developing_profile_from_its_energy_line():
    """On the 1D profile of n = 0.022 from 82 % of the normal depth: over a
    reach still 3-5 % below normal depth E8 with S0 misreads n by more than
    5 %, the energy line's slope gives it to 0.5 %; far downstream the
    uniform reach is found, and there both give n to 0.3 %."""
    q, n = 2.0, 0.022
    x = np.arange(0.25, 400.0, 0.5)
    h = normal_depth_profile(q, n, S0, x, 0.82 * float(cal.normal_depth(q, n, S0)), G)
    tab = table(x, h, q)
    near = reach_n(tab, 10.0, 30.0, S0, G)
    assert abs(near["n_e8"] / n - 1) > 0.05
    assert near["n_energy"] == pytest.approx(n, rel=5e-3)
    x_a = uniform_reach(tab, 390.0, tol=0.002)
    assert x_a is not None and 60.0 < x_a < 300.0
    far = reach_n(tab, x_a, 390.0, S0, G)
    assert far["n_e8"] == pytest.approx(n, rel=3e-3) and far["n_energy"] == pytest.approx(n, rel=3e-3)
    assert far["spread"] < 0.003


def test_uniform_reach_stops_at_a_step_in_depth_and_spread_sees_a_sub_reach():
    q = 2.0
    x = np.arange(0.25, 200.0, 0.5)
    h = np.where(x < 80.0, 0.55, 0.60)
    assert uniform_reach(table(x, h, q), 190.0, tol=0.02) == pytest.approx(80.0)
    h2 = np.where((x > 120.0) & (x < 120.0 + SUB_REACH_M), 0.63, 0.60)        # one sub-reach 5 % deep
    r = reach_n(table(x, h2, q), 80.0, 190.0, S0, G)
    n_sub = 0.63 ** (2 / 3) * 0.1 / (q / 0.63)
    assert r["spread"] == pytest.approx(n_sub / r["n_e8"] - 1, rel=1e-6)


def test_layer_profile_and_row_speeds_of_a_reach(tmp_path):
    """A reach's snapshots with vx = 2 + y (y in m) in layers of dx = 0.1 m:
    each layer's mean height and speed, and the speeds of 4 inflow rows at
    0.1 .. 0.4 m read off it; ``design --inflow-profile`` writes them."""
    import json

    import h5py

    from conftest import cli
    from mpisph.channel import layer_profile, row_speeds
    rng = np.random.default_rng(0)
    path = tmp_path / "snapshots.h5"
    with h5py.File(path, "w") as h:
        h.attrs["scene_json"] = json.dumps({"particles": {"dx_m": 0.1}})
        for k in range(3):
            y = rng.uniform(0.0, 0.6, 3000)
            g = h.create_group(f"snap_{k:05d}")
            g["y"], g["vx"] = y, 2.0 + y
            g.attrs["time_s"] = float(k)              # as mpisph.output writes it
    z, u = layer_profile(path)
    assert len(z) == 6 and np.allclose(u, 2.0 + z)
    assert np.all(np.abs(z - (np.arange(6) + 0.5) * 0.1) < 0.01)
    assert row_speeds(z, u, 4, 0.1) == pytest.approx([2.1, 2.2, 2.3, 2.4], abs=1e-3)
    r = cli(["design", "--discharge", 1, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1, "--scene-kind", "channel",
             "--scene-length", 20, "--inflow-profile", tmp_path, "--write-scene", tmp_path / "c.toml"])
    assert r.returncode == 0, r.stderr
    from mpisph.scene import load
    sc = load(tmp_path / "c.toml")
    rows = round(0.82 * float(cal.normal_depth(1, 0.02, S0)) / 0.1)      # design feeds at 0.82 H by default
    assert sc.inflow.row_speeds_m_s == pytest.approx(row_speeds(z, u, rows, 0.1))
    bad = cli(["design", "--discharge", 1, "--manning", 0.02, "--slope", 0.01, "--dx", 0.1, "--scene-kind", "channel",
               "--inflow-profile", tmp_path / "none", "--write-scene", tmp_path / "d.toml"])
    assert bad.returncode == 2 and "--inflow-profile" in bad.stderr and not (tmp_path / "d.toml").exists()


def test_design_relation_as_used_and_leave_one_out():
    """scripts/channels.py's relation: a bias shared by every channel is the
    error as used and vanishes leave-one-out; one channel off alone keeps its
    error out of the fit (the mean of the others' ratios)."""
    rel = script("channels").relation
    rows = [dict(model="manning", coefficient=n, n_target=n, n_channel=1.02 * n) for n in (0.013, 0.02, 0.026)]
    used, loo = rel(rows)
    assert np.allclose(used, 0.02, rtol=1e-12) and np.allclose(loo, 0.0, atol=1e-12)
    rows[0]["n_channel"] = 1.10 * 0.013
    used, loo = rel(rows)
    assert loo[0] == pytest.approx(1.10 / 1.02 - 1, rel=1e-12)
    assert rel(rows[:2]) is None and rel([dict(r, model="paper") for r in rows]) is None


def test_pressure_push_is_the_gradient_of_the_depth_integrated_tait_pressure():
    """A depth-mean density falling linearly along a uniform depth: the push
    -dP/dx, P = c_s^2 (rho - rho0) H, over the pull rho0 g H sin(theta); a
    uniform density pushes nothing, and a file without density gives None."""
    from mpisph.channel import pressure_push
    theta, c_s, h = math.atan(S0), 40.0, 0.5
    x = np.arange(0.0, 150.0, 0.5)
    drho = -0.005                                   # kg/m^3 per m
    rho = 1002.0 + drho * x
    scene = dict(particles=dict(rho0_kg_m3=1000.0),
                 physics=dict(sound_speed_factor=10.0, max_speed_m_s=c_s / 10,
                              gravity_m_s2=[G * math.sin(theta), -G * math.cos(theta)]))
    d = dict(time=np.array([0.0, 1.0]), x=x, scene=scene, depth=np.full((2, len(x)), h),
             density=np.tile(rho, (2, 1)))
    expected = -c_s ** 2 * drho * h / (1000.0 * G * math.sin(theta) * h)
    assert pressure_push(d, (0.0, 1.0), 20.0, 140.0) == pytest.approx(expected, rel=1e-9)
    d["density"] = np.full((2, len(x)), 1001.0)
    assert abs(pressure_push(d, (0.0, 1.0), 20.0, 140.0)) < 1e-12
    del d["density"]
    assert pressure_push(d, (0.0, 1.0), 20.0, 140.0) is None


def test_momentum_release_is_the_fall_of_the_momentum_flux():
    """beta falling linearly along a uniform depth and speed: the release
    -dF/dx, F = beta (rho q) V, over the pull rho0 g H sin(theta); a constant
    beta releases nothing, and a file without beta gives None."""
    from mpisph.channel import momentum_release
    theta, h, v = math.atan(S0), 0.5, 2.86
    x = np.arange(0.0, 150.0, 0.5)
    dbeta = -2e-4                                    # per m, as in the 300 m M5 (docs/log/channels.md)
    beta = 1.08 + dbeta * x
    scene = dict(particles=dict(rho0_kg_m3=1000.0),
                 physics=dict(gravity_m_s2=[G * math.sin(theta), -G * math.cos(theta)]))
    d = dict(time=np.array([0.0, 1.0]), x=x, scene=scene, depth=np.full((2, len(x)), h),
             velocity=np.full((2, len(x)), v), momentum=np.full((2, len(x)), 1000.0 * h * v),
             beta=np.tile(beta, (2, 1)))
    expected = -dbeta * 1000.0 * h * v * v / (1000.0 * G * math.sin(theta) * h)
    assert momentum_release(d, (0.0, 1.0), 20.0, 140.0) == pytest.approx(expected, rel=1e-9)
    assert expected == pytest.approx(0.0167, rel=0.01)   # 1.7 % of the pull: about 0.8 % in n
    d["beta"] = np.full((2, len(x)), 1.03)
    assert abs(momentum_release(d, (0.0, 1.0), 20.0, 140.0)) < 1e-12
    del d["beta"]
    assert momentum_release(d, (0.0, 1.0), 20.0, 140.0) is None


def profiles_of(x, time, depth, q, beta=None):
    """Records (mpisph.channel.read's dict) of depth depth[t, x] at discharge q[t]."""
    theta = math.atan(S0)
    scene = dict(particles=dict(rho0_kg_m3=1000.0),
                 physics=dict(gravity_m_s2=[G * math.sin(theta), -G * math.cos(theta)]))
    qq = np.broadcast_to(np.asarray(q, float)[:, None], depth.shape)
    v = qq / depth
    d = dict(time=time, x=x, scene=scene, depth=depth, velocity=v, discharge=qq,
             froude=v / np.sqrt(G * depth))
    if beta is not None:
        d["beta"] = beta
    return d


def test_trend_reads_the_n_of_each_window_and_bin_means_the_n_of_each_bin():
    """A channel at normal depth for n = 0.026 whose depth is 10 % low until
    t = 20 s: the 10 s windows read n of the shallow flow (E8 on H and q/H),
    then the target's; the bins of a depth step read each side's n."""
    from mpisph.channel import bin_means, station_table, trend
    q, n = 7.26, 0.026
    h = float(cal.normal_depth(q, n, S0))
    x = np.arange(0.25, 100.0, 0.5)
    time = np.arange(0.0, 40.01, 0.5)
    depth = np.full((len(time), len(x)), h)
    depth[time < 20 - 1e-9] *= 0.9
    d = profiles_of(x, time, depth, np.full(len(time), q))
    out = trend(d, 10.0, 90.0, step_s=10.0, count=4)
    n_low = (0.9 * h) ** (5 / 3) * math.sqrt(S0) / q
    assert [t for t, _ in out] == pytest.approx([10.0, 20.0, 30.0, 40.0])
    assert out[0][1] == pytest.approx(n_low, rel=1e-12)
    assert out[2][1] == pytest.approx(n, rel=1e-9) and out[3][1] == pytest.approx(n, rel=1e-9)
    assert n_low / n - 1 == pytest.approx(0.9 ** (5 / 3) - 1, rel=1e-9)     # -16 %: a real difference
    # the window straddling 20 s mixes both: between them
    assert n_low < out[1][1] < n
    depth2 = np.full((len(time), len(x)), h)
    depth2[:, x >= 50] *= 1.1
    tab = station_table(profiles_of(x, time, depth2, np.full(len(time), q)), (30.0, 40.0))[0]
    b = bin_means(tab, np.array([0.0, 50.0, 100.0, 120.0]), S0)
    assert b["x_m"] == pytest.approx([25.0, 75.0, 110.0])
    assert b["n_e8"][:2] == pytest.approx([n, 1.1 ** (5 / 3) * n], rel=1e-9)
    assert math.isnan(b["n_e8"][2]) and math.isnan(b["depth_m"][2])


def test_channels_table_keeps_the_rows_of_runs_no_longer_on_disk(tmp_path):
    """scripts/channels.py --keep: the committed docs/channels.csv read back
    and written again is the same text (every value survives), and a run
    given again replaces its row in place while a new run is appended."""
    from conftest import ROOT
    ch = script("channels")
    kept = ch.read_csv(ROOT / "docs" / "channels.csv")
    assert len(kept) >= 5 and all(isinstance(r["n_channel"], float) for r in kept)
    ch.write_csv(kept, tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_text() == (ROOT / "docs" / "channels.csv").read_text()
    again = dict(kept[1], n_channel=0.5)
    new = dict(kept[0], run="runs/ch/NEW")
    merged = ch.merge(kept, [new, again])
    assert [r["run"] for r in merged] == [r["run"] for r in kept] + ["runs/ch/NEW"]
    assert merged[1]["n_channel"] == 0.5 and merged[0] is kept[0]


def test_channel_windows_reads_a_channel_at_normal_depth_as_its_target(tmp_path):
    """scripts/channel_windows.py end to end on a profiles.h5 of a 400 m
    channel at the target's normal depth throughout: every window and reach
    reads n, depth and q on target (+0.00 %), the drift is +0.00 %, and a file
    that is not a profiles file exits 2 with its name."""
    import json
    import h5py
    from conftest import script
    q, n = 7.26, 0.026
    h = float(cal.normal_depth(q, n, S0))
    theta = math.atan(S0)
    x = np.arange(0.25, 400.0, 0.5)
    time = np.arange(0.0, 60.01, 0.7)
    scene = dict(physics=dict(gravity_m_s2=[G * math.sin(theta), -G * math.cos(theta)]),
                 particles=dict(rho0_kg_m3=1000.0), inflow=dict(discharge_m2s=q), outflow=dict(x_m=400.0))
    with h5py.File(tmp_path / "profiles.h5", "w") as f:
        f.attrs["records"] = len(time)
        f.attrs["scene_json"] = json.dumps(scene)
        f["time"], f["x"] = time, x
        shape = (len(time), len(x))
        f["depth"], f["velocity"], f["discharge"] = np.full(shape, h), np.full(shape, q / h), np.full(shape, q)
        f["froude"] = np.full(shape, q / h / math.sqrt(G * h))
    cw = script("channel_windows")
    import contextlib
    import io
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cw.main([str(tmp_path), str(n), str(n)]) == 0
    text = out.getvalue()
    assert "| 100–370 m | +0.00 % (+0.00 %; +0.00 %; 7.260)" in text and "| 200–370 m | +0.00 % (+0.00 %;" in text
    assert "drift over the last 40 s +0.00 %" in text
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "profiles.h5").write_text("not hdf5")
    assert cw.main([str(tmp_path / "bad"), str(n)]) == 2
    # --until: a run 10 % shallow after 40 s, read up to 40 s, is on target; read whole, it is not
    with h5py.File(tmp_path / "profiles.h5", "r+") as f:
        depth = f["depth"][:]
        depth[time > 40.0] = 0.9 * h
        f["depth"][...] = depth
    for argv, on_target in (([], False), (["--until", "40"], True)):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert cw.main([str(tmp_path), str(n), str(n), *argv]) == 0
        assert ("| 100–370 m | +0.00 % (+0.00 %; +0.00 %;" in out.getvalue()) == on_target
    assert "records 0.0–39.9 s" in out.getvalue()
    assert cw.main([str(tmp_path), str(n), "--until", "-1"]) == 2
