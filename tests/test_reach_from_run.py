"""scripts/paper/reach_from_run.py: the cut of a run's particles that starts a periodic reach."""
import sys

import h5py
import numpy as np

from conftest import ROOT

sys.path.insert(0, str(ROOT / "scripts" / "paper"))
import reach_from_run  # noqa: E402


def test_cut_selects_the_window_and_moves_it_to_zero(tmp_path):
    path = tmp_path / "checkpoint_000000001.h5"
    x = np.array([99.9, 100.0, 104.5, 107.99, 108.0, 150.0])
    with h5py.File(path, "w") as h:
        g = h.create_group("particles")
        for k in ("x", "y", "vx", "vy", "rho", "mass"):
            g[k] = x if k == "x" else np.arange(len(x), dtype=float) + {"y": 0, "vx": 10, "vy": 20,
                                                                          "rho": 1000, "mass": 30}[k]
        g["id"] = np.arange(len(x)) + 7
        h.attrs["meta_json"] = "{}"              # what mpisph.checkpoint.read reads beside the particles
        h.attrs["scene_resolved"] = "{}"
    c = reach_from_run.cut(path, 100.0, 8.0)
    assert np.allclose(c["x"], [0.0, 4.5, 7.99])           # [x0, x0 + length), shifted by -x0
    assert np.array_equal(c["vx"], [11.0, 12.0, 13.0]) and np.array_equal(c["rho"], [1001.0, 1002.0, 1003.0])
    assert np.array_equal(c["id"], [0, 1, 2])               # fresh ids for the reach


def test_jitter_is_bounded_and_follows_the_particle_id():
    """mpisph.calibrate.jitter, the start of reach_from_run.py's and
    table1.py's --jitter."""
    from types import SimpleNamespace

    from mpisph.calibrate import jitter
    rebuilt = []

    def lattice(order):
        ids = np.array(order, np.int64)
        f = SimpleNamespace(n_owned=len(ids), id=ids, x=ids * 0.1, y=np.full(len(ids), 0.1))
        return SimpleNamespace(fluid=f, n_global=6, stepper=SimpleNamespace(force_rebuild=lambda: rebuilt.append(1)))
    a, b = lattice([0, 1, 2, 3, 4, 5]), lattice([4, 2, 0])      # all particles, and one rank's share
    jitter(a, 0.025)
    jitter(b, 0.025)
    assert len(rebuilt) == 2
    dx, dy = a.fluid.x - a.fluid.id * 0.1, a.fluid.y - 0.1
    assert np.all(np.abs(dx) <= 0.025) and np.all(np.abs(dy) <= 0.025) and np.ptp(dx) > 0.01
    # the same offsets for the same ids, whichever rank holds them
    assert np.array_equal(b.fluid.x, a.fluid.x[[4, 2, 0]]) and np.array_equal(b.fluid.y, a.fluid.y[[4, 2, 0]])
    c = lattice([0, 1, 2, 3, 4, 5])
    jitter(c, 0.025, seed=1)
    assert not np.array_equal(c.fluid.x, a.fluid.x)         # another seed, other offsets
