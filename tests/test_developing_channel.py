"""The developing channel (cases/developing_channel_q2.toml) cut to 20 m and 12 s:
fed at 0.5 m, 16 % below the paper's normal depth 0.593 m (supercritical, an
S3 curve), its depth must rise and its velocity fall along the channel, and
the particles and mass must balance exactly.  The 200 m run that reaches the
uniform depth is in docs/log/developing_channel.md (not CI: about half an hour)."""
import json
import tomllib

import numpy as np
import pytest

from conftest import CASES, mpirun_scene

H_NORMAL = 0.593          # Table 1, C_rough = 0.004, q = 2


@pytest.fixture(scope="module")
def short_channel(tmp_path_factory):
    d = tomllib.loads((CASES / "developing_channel_q2.toml").read_text())
    d["domain"]["x_max_m"] = 21.0
    d["walls"]["segments"] = [[-0.5, 0.0, 21.0, 0.0]]
    d["outflow"]["x_m"] = 20.0
    d["profiles"].update(interval_s=0.5, dx_m=0.5, x_end_m=20.0, vertical_x_m=[15.0])
    d["time"]["end_s"] = 12.0
    d["checkpoint"]["interval_s"] = 0.0
    d["output"]["snapshot_interval_s"] = 6.0
    return mpirun_scene(d, tmp_path_factory.mktemp("dev"), 2, timeout=240)


def test_mass_balance_is_exact(short_channel):
    f = json.loads((short_channel / "run.json").read_text())["final"]
    assert f["injected"] > 2 * f["n"] > 0 and f["injected"] == f["n"] + f["left"]
    assert f["mass"] + f["left_mass_kg"] == pytest.approx(f["injected_mass_kg"], rel=1e-12)


def test_depth_rises_and_velocity_falls_toward_normal(short_channel):
    """Over t = 9..12 s: the mean depth 6-14 m downstream exceeds that 1-4 m
    from the inlet by more than 1 % of the depth and stays below the normal
    depth; the depth-mean velocity falls by more than 1 % between the two
    reaches (friction slope above the bed slope, as in an S3 curve; the
    figures of a run are in docs/log/developing_channel.md)."""
    import h5py
    with h5py.File(short_channel / "profiles.h5", "r") as h:
        n = int(h.attrs["records"])
        t, x = h["time"][:n], h["x"][:]
        depth, vel = h["depth"][:n], h["velocity"][:n]
    rec = t >= 9.0 - 1e-9
    inlet, down = (x > 1) & (x < 4), (x > 6) & (x < 14)
    h_in, h_down = (np.nanmean(depth[rec][:, sel]) for sel in (inlet, down))
    v_in, v_down = (np.nanmean(vel[rec][:, sel]) for sel in (inlet, down))
    assert h_in == pytest.approx(0.5, rel=0.03)
    assert 1.01 * h_in < h_down < H_NORMAL, (h_in, h_down)
    assert v_down < 0.99 * v_in, (v_in, v_down)
