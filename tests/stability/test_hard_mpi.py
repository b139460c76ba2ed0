"""Two ranks, one of them empty at first: a channel filling from its inlet.

tests/test_mpi.py already covers one particle on one rank (the other empty
throughout), a rank becoming empty, and a 60 m/s particle crossing a slab
face; what it lacks is a rank that starts empty and fills by migration while
the inflow keeps adding particles on the other rank.  This runs
tests/stability/channel_fill.toml for 2500 steps (~1.4 s: the front crosses
the face at x ~ 2 m near t = 0.8 s and reaches the outlet) with
tests/mpi/run_state.py on 1 and 2 ranks.
"""
import numpy as np
import pytest

from mpisph.geometry import crossed_walls
from mpisph.scene import load
from conftest import ROOT, mpirun

SCENE = ROOT / "tests" / "stability" / "channel_fill.toml"
SCRIPT = ROOT / "tests" / "mpi" / "run_state.py"
STEPS = 2500


@pytest.mark.parametrize("ranks", [2, 4])
def test_downstream_rank_empty_at_first_fills_and_equals_one_rank(tmp_path, ranks):
    """On 2 ranks, and on 4 (interior slabs that fill from their left
    neighbour and pass water on to their right one)."""
    states = {}
    for n in (1, ranks):
        out = tmp_path / f"fill_{n}.npz"
        r = mpirun(n, [SCRIPT, SCENE, STEPS, out])
        assert r.returncode == 0, r.stdout + r.stderr
        states[n] = np.load(out)
    one, two = states[1], states[ranks]
    owned = two["n_owned"]
    assert np.all(owned[0, 1:] == 0), "the downstream ranks were not empty at the start"
    first = int(np.argmax(owned[:, -1] > 0))
    assert first > 100 and owned[-1, -1] > 0, (first, owned[-1])
    # the 2-rank run is the 1-rank run, bit for bit
    assert np.array_equal(one["id"], two["id"])
    for k in ("x", "y", "vx", "vy", "rho", "mass", "dts"):
        assert np.array_equal(one[k], two[k]), (k, np.abs(one[k] - two[k]).max())
    # and it is stable: finite, inside, density near rho0, within the inflow's speed range
    sc = load(SCENE)
    x, y, vx, vy, rho = (two[k] for k in ("x", "y", "vx", "vy", "rho"))
    assert np.all(np.isfinite(np.r_[x, y, vx, vy, rho]))
    assert len(crossed_walls(x, y, sc.walls.segments)) == 0
    assert np.max(np.abs(rho / sc.particles.rho0_kg_m3 - 1)) < 0.03
    # Bernoulli: no particle faster than the inlet head allows, sqrt(U^2 + 2 g (eta_in + S0 x)) ~ 3.9 m/s
    assert np.hypot(vx, vy).max() < 1.1 * np.sqrt(2.5 ** 2 + 2 * 9.81 * (0.45 + 0.01 * 4.0))
