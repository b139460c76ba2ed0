"""Tier 2: slab logic without MPI (bounds, owners, halo choice, packing)."""
import numpy as np
import pytest

from decomposition import slabs


def test_balanced_edges_split_load_evenly():
    w = np.r_[np.full(50, 10.0), np.zeros(50)]
    e = slabs.balanced_edges(w, 2)
    assert e[0] == 0 and e[-1] == 100
    assert abs(w[:e[1]].sum() - w[e[1]:].sum()) <= 10


def test_edges_without_load_split_columns_and_respect_min_cols():
    e = slabs.balanced_edges(np.zeros(12), 3, min_cols=2)
    assert list(e) == [0, 4, 8, 12]
    # all the load in one column: slabs still get at least min_cols columns
    w = np.zeros(30)
    w[0] = 100
    e = slabs.balanced_edges(w, 3, min_cols=4)
    assert np.all(np.diff(e) >= 4)


def test_channel_too_short_for_halo_is_an_error():
    with pytest.raises(ValueError, match="too short for the halo"):
        slabs.balanced_edges(np.ones(5), 3, min_cols=2)


def test_owner_of_columns_clamps_the_ends():
    e = np.array([0, 4, 10])
    own = slabs.owner_of_columns(np.array([-3, 0, 3, 4, 9, 15]), e)
    assert list(own) == [0, 0, 0, 1, 1, 1]


def test_halo_indices_pick_particles_near_faces():
    x = np.array([0.05, 0.5, 0.95, 1.0, 0.2])
    left, right = slabs.halo_indices(x, 0.0, 1.0, 0.25)
    assert list(left) == [0, 4] and list(right) == [2, 3]


def test_pack_unpack_round_trip_with_shift():
    rng = np.random.default_rng(0)
    a, b = rng.random(10), rng.random(10)
    idx = np.array([7, 1, 3])
    buf = slabs.pack([a, b], idx, shift_x=5.0)
    assert buf.flags.c_contiguous and buf.shape == (3, 2)
    a2, b2 = np.zeros(6), np.zeros(6)
    end = slabs.unpack(buf, [a2, b2], 2)
    assert end == 5
    assert np.array_equal(a2[2:5], a[idx] + 5.0) and np.array_equal(b2[2:5], b[idx])


@pytest.mark.parametrize("shift", [0.0, -4.0])
def test_compiled_pack_unpack_equal_numpy_copies(shift):
    # the halo's compiled copies (slabs.compiled_ok) against plain numpy copies, bit for bit
    rng = np.random.default_rng(1)
    fields = [rng.normal(size=50) for _ in range(6)]
    fields[0][3] = -0.0
    idx = rng.permutation(50)[:17]
    assert slabs.compiled_ok(fields) and not slabs.compiled_ok([fields[0][::2]])
    fast, slow = slabs.pack(fields, idx, shift, compiled=True), slabs.pack(fields, idx, shift, compiled=False)
    assert np.array_equal(fast, slow) and np.array_equal(np.signbit(fast), np.signbit(slow))
    out_fast, out_slow = [np.zeros(40) for _ in fields], [np.zeros(40) for _ in fields]
    assert slabs.unpack(fast, out_fast, 5, compiled=True) == slabs.unpack(fast, out_slow, 5, compiled=False) == 22
    assert all(np.array_equal(u, v) for u, v in zip(out_fast, out_slow))


def test_message_buffers_are_kept_and_grow_by_a_factor():
    bufs = slabs.Buffers()
    first = bufs.rows("sent", 10, 3)
    assert first.shape == (10, 3) and first.flags.c_contiguous
    held = bufs.nbytes()
    # smaller and equal messages reuse the store: no allocation
    for k in (4, 0, 10):
        view = bufs.rows("sent", k, 3)
        assert view.shape == (k, 3) and view.flags.c_contiguous and bufs.nbytes() == held
        assert k == 0 or np.shares_memory(view, first)
    # one row more than it holds: the store is remade GROW times larger, and kept
    grown = bufs.rows("sent", 11, 3)
    assert not np.shares_memory(grown, first)
    assert bufs.nbytes() == int(slabs.GROW * held / 8) * 8
    assert np.shares_memory(bufs.rows("sent", 15, 3), grown)
    # a message far larger than GROW times the store gets exactly its size
    assert bufs.rows("sent", 1000, 3).size == 3000 and bufs.nbytes() == 3000 * 8
    # names are separate stores
    other = bufs.rows("received", 10, 3)
    assert not np.shares_memory(other, bufs.rows("sent", 10, 3))


def test_pack_into_a_wider_buffer_fills_the_first_columns():
    # the messages' rows carry the id in a last column that pack leaves alone
    rng = np.random.default_rng(2)
    fields = [rng.normal(size=20) for _ in range(3)]
    idx = np.array([4, 0, 19, 7])
    for compiled in (True, False):
        buf = np.full((4, 4), 7.5)
        slabs.pack(fields, idx, 2.0, out=buf, compiled=compiled)
        assert np.array_equal(buf[:, :3], slabs.pack(fields, idx, 2.0)) and np.all(buf[:, 3] == 7.5)
        out = [np.zeros(6) for _ in fields]
        slabs.unpack(buf, out, 1, compiled=compiled)
        assert all(np.array_equal(o[1:5], buf[:, c]) for c, o in enumerate(out))


def test_rebalance_hysteresis():
    assert slabs.imbalance([10, 10]) == 1.0 and slabs.imbalance([0, 0]) == 1.0
    w = np.r_[np.full(10, 3.0), np.full(10, 1.0)]
    now = np.array([0, 10, 20])
    assert list(slabs.slab_loads(w, now)) == [30.0, 10.0]
    better = slabs.balanced_edges(w, 2)
    assert slabs.should_rebalance(w, now, better, 1.2)
    # below the threshold: stay
    assert not slabs.should_rebalance(w, now, better, 1.6)
    # all the load in one column: no bounds do better, so they do not move
    w1 = np.zeros(20)
    w1[3] = 100
    e = slabs.balanced_edges(w1, 2)
    assert not slabs.should_rebalance(w1, e, slabs.balanced_edges(w1, 2, min_cols=2), 1.2)


@pytest.mark.parametrize("value,mode", [("", "auto"), ("auto", "auto"), ("Spin", "spin"), (" yield ", "yield")])
def test_wait_setting_reads_the_environment(monkeypatch, value, mode):
    from decomposition.comm import WAIT_ENV, wait_setting
    monkeypatch.setenv(WAIT_ENV, value)
    assert wait_setting() == mode


def test_wait_setting_names_a_bad_value(monkeypatch):
    from decomposition.comm import WAIT_ENV, wait_setting
    monkeypatch.setenv(WAIT_ENV, "sleep")
    with pytest.raises(slabs.DecompositionError, match="MPISPH_MPI_WAIT='sleep'.*auto, spin, yield"):
        wait_setting()


def test_rebalance_setting_names_a_bad_value(monkeypatch, tmp_path):
    """MPISPH_REBALANCE_BY: count (default) or time; another value is refused
    by name and with the allowed values, and `mpisph run` exits 2 on it."""
    import subprocess
    import sys
    from conftest import CASES, ROOT
    from mpisph.simulation import rebalance_setting
    monkeypatch.delenv("MPISPH_REBALANCE_BY", raising=False)
    assert rebalance_setting() == "count"
    monkeypatch.setenv("MPISPH_REBALANCE_BY", "Time")
    assert rebalance_setting() == "time"
    monkeypatch.setenv("MPISPH_REBALANCE_BY", "speed")
    with pytest.raises(ValueError, match="MPISPH_REBALANCE_BY='speed'.*count, time"):
        rebalance_setting()
    r = subprocess.run([sys.executable, "-m", "mpisph", "run", str(CASES / "still_water.toml"), "--out",
                        str(tmp_path / "run")], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2 and "MPISPH_REBALANCE_BY='speed'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists()


def test_balance_by_cost_gives_the_slower_rank_fewer_particles():
    """balanced_edges with relative costs: a rank measured twice as costly
    per particle-step gets a third of uniform columns, equal costs the even
    split; a rank with no measure (cost 0) counts at the others' mean; and
    should_rebalance weighs the slabs' loads by the costs."""
    counts = np.full(90, 10.0)
    costs = slabs.relative_costs([2.0, 1.0])
    assert np.allclose(costs, [4 / 3, 2 / 3])
    assert list(slabs.balanced_edges(counts, 2, 1, costs)) == [0, 30, 90]
    assert list(slabs.balanced_edges(counts, 2, 1, slabs.relative_costs([3.0, 3.0]))) == [0, 45, 90]
    assert np.allclose(slabs.relative_costs([0.0, 5.0, 1.0]), [1.0, 5 / 3, 1 / 3])
    # a nearly empty slab's cost (its overhead over a few particles) is not taken for a slow core
    assert np.allclose(slabs.relative_costs([50.0, 1.0, 1.0], counts=[10, 1000, 1000]), [1.0, 1.0, 1.0])
    even = np.array([0, 45, 90])
    assert slabs.should_rebalance(counts, even, np.array([0, 30, 90]), 1.2, costs=costs)
    assert not slabs.should_rebalance(counts, even, np.array([0, 30, 90]), 1.2)
