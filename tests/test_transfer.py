"""The transfer of n from a fed channel to a periodic reach (issue 33).

A 20 m channel does not develop a channel's state, so the test starts a
reach from a committed piece of a long channel's water instead:
tests/data/m5l_water_200m.h5, the 8 m at 200-208 m of the 300 m Manning
channel M5 of docs/log/channels.md (q 1.43 m^2/s, n 0.022, S0 0.01, dx 0.1 m),
which flowed at n = 0.02189 over 150-290 m over its last 10 s (its own
run, 2026-12-19, a regression figure).  The reach is `mpisph design`'s
periodic Manning reach of that target at the channel's sound speed.
"""
import tempfile
import tomllib
from pathlib import Path

import h5py

from conftest import ROOT

WATER = ROOT / "tests" / "data" / "m5l_water_200m.h5"
N_CHANNEL = 0.02189          # M5 at 300 m, 150-290 m, 190-200 s (docs/log/channels.md)
N_TARGET = 0.022


def reach_n(n_in, end_s):
    """n by E8 of an 8 m periodic reach at the Manning bed's n_in, started
    from the channel's water, over the last quarter of end_s (mpisph.analysis)."""
    import numba
    from decomposition.comm import SlabDecomposition, world
    from mpisph import calibration as cal
    from mpisph import design as des
    from mpisph.analysis import analyse
    from mpisph.calibrate import start_from
    from mpisph.scene import from_dict
    from mpisph.simulation import Simulation
    d = cal.design(1.43, N_TARGET, 0.01, alpha=0.01, dx=0.1)
    d["manning_in"] = n_in
    text = des.scene_text(d, "periodic", 8.0, name="transfer", end_s=end_s, bed_model="manning")
    sc = tomllib.loads(text)
    sc["physics"]["max_speed_m_s"] = 4.647       # the channel's (its inflow's): the same c_s as the water had
    with tempfile.TemporaryDirectory() as tmp:
        sc["output"]["folder"] = tmp
        scene = from_dict(sc, str(Path(tmp) / "scene.toml"))
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            sim = Simulation(scene, SlabDecomposition.factory(world()), tmp, log=None)
            with h5py.File(WATER, "r") as h:
                start_from(sim, {k: h["particles"][k][:] for k in ("x", "y", "vx", "vy", "rho", "mass")})
            sim.run(t_end=end_s)
        finally:
            numba.set_num_threads(threads)
        return analyse(Path(tmp) / "profiles.h5")["manning_n"]


def test_a_reach_of_the_channels_water_flows_at_the_channels_n():
    """The bar of issue 33: reach and channel within 3 % at the same n_in
    (measured 2026-12-19 from this water: 0.02209 over 15-20 s, +0.9 %;
    0.02222 over 45-60 s of a 60 s run; the lattice reach 0.02224); and
    within 3 % of the target.  Negative control: the bed's n_in 15 % high
    moves the reach out (measured 0.02460, +12.4 %)."""
    n = reach_n(N_TARGET, 20.0)
    assert abs(n / N_CHANNEL - 1) < 0.03 and abs(n / N_TARGET - 1) < 0.03, n
    high = reach_n(1.15 * N_TARGET, 20.0)
    assert high / N_CHANNEL - 1 > 0.03, high
