"""The halo and neighbour lists kept across steps (mpisph.step, "Keeping the lists").

A kept list must hold every pair that comes within the interaction radius
at any Runge-Kutta stage until the next build, or a pair force is silently
lost.  Checked at every stage of a dam break (the surge's fastest particles
move ~10x faster than the mean), of a channel with inflow, outflow and
the friction bed (the wall lists; particles come and go) and of two
blocks colliding with no walls (the fluid pairs' bound alone), against
lists built fresh for the stage's positions with no skin.
"""
import dataclasses

import numpy as np
import pytest

from mpisph.lists import NeighbourLists
from mpisph.scene import load
from conftest import CASES

A = 0.25


def dam_break():
    scene = load(CASES / "dam_break.toml")
    dx = A / 20
    scene.particles.dx_m, scene.walls.dxc_m = dx, 0.4 * dx
    b = scene.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = dx / 2, A + dx / 2, dx / 2, 2 * A + dx / 2
    return scene


def channel():
    return load(CASES.parent / "tests" / "channel_tiny.toml")


def colliding_blocks():
    """Two blocks of water, no walls and no gravity, meeting head-on at 3 m/s
    while drifting at 0.5 m/s: only the fluid pairs' bound (the box of the
    displacements, mpisph.step) decides when the lists are built again."""
    scene = dam_break()
    scene.effects = ["pressure", "artificial_viscosity"]
    scene.physics.gravity_m_s2 = [0.0, 0.0]
    left, right = scene.fluid[0], dataclasses.replace(scene.fluid[0])
    left.x_min_m, left.x_max_m, left.y_min_m, left.y_max_m, left.vx_m_s = 0.3, 0.5, 0.3, 0.5, 2.0
    right.x_min_m, right.x_max_m, right.y_min_m, right.y_max_m, right.vx_m_s = 0.53, 0.73, 0.3, 0.5, -1.0
    scene.fluid = [left, right]
    return scene


def simulation(scene, reuse):
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = world()
    sim = Simulation(scene, SlabDecomposition.factory(comm), None, log=None)
    sim.stepper.reuse = reuse
    return sim


def pair_codes(nbr, count, n, n_ids, ids):
    """Each listed pair (i, j) of the first n rows as one integer, by global ids."""
    rows = np.repeat(np.arange(n), count[:n].astype(np.int64))
    cols = nbr[:n][np.arange(nbr.shape[1])[None, :] < count[:n, None]]
    return ids[rows] * n_ids + ids[cols.astype(np.int64)]


def wall_codes(lists, n_walls, wall_ids, ids):
    rows = np.repeat(lists.near.astype(np.int64), np.diff(lists.wall_start))
    return ids[rows] * n_walls + wall_ids[lists.wall_nbr[:lists.wall_start[-1]].astype(np.int64)]


def check_every_stage(sim, steps):
    """Run ``steps`` steps; before every stage assert that the kept lists hold
    every pair a fresh list (no skin) finds.  Returns (stages checked, builds)."""
    st, f = sim.stepper, sim.fluid
    kept = st.lists
    skin = st.decomp.width - st.radius
    fresh = NeighbourLists(kept.fluid_radius and kept.fluid_radius - skin,
                           kept.wall_radius and kept.wall_radius - skin)
    evaluate, stages = st.evaluate, [0]

    def checked(stage=0):
        n, ids = f.n_owned, f.id[:f.n_total].astype(np.int64)
        order = np.zeros(f.n_total, np.int64)
        st.list_grid.bin(f.x, f.y, f.id, f.n_total, order)
        fresh.build(f, st.list_grid, order, st.walls, st.wall_start, st.wall_order)
        big = int(ids.max()) + 1
        if kept.fluid_radius:
            need = pair_codes(fresh.nbr, fresh.count, n, big, ids)
            have = pair_codes(kept.nbr, kept.count, n, big, ids)
            assert np.isin(need, have).all(), f"step {st.step_count} stage {stage}: a fluid pair is not listed"
        if kept.wall_radius:
            wids, nw = st.walls.id.astype(np.int64), int(st.walls.id.max()) + 1
            need, have = wall_codes(fresh, nw, wids, ids), wall_codes(kept, nw, wids, ids)
            assert np.isin(need, have).all(), f"step {st.step_count} stage {stage}: a wall pair is not listed"
        stages[0] += 1
        return evaluate(stage)

    st.evaluate = checked
    builds0 = st.rebuilds
    for _ in range(steps):
        st.step()
    return stages[0], st.rebuilds - builds0


@pytest.mark.parametrize("make, t_warm, steps", [(dam_break, 0.4, 300), (channel, 0.0, 150),
                                                 (colliding_blocks, 0.0, 300)],
                         ids=["dam_break_surge", "channel", "colliding_blocks"])
def test_kept_lists_hold_every_pair_at_every_stage(make, t_warm, steps):
    """``t_warm``: run unchecked to that time first (the dam break's surge,
    the fastest flow of the tests, from about 0.3 s)."""
    sim = simulation(make(), reuse=True)
    while sim.stepper.t < t_warm:
        sim.stepper.step()
    stages, builds = check_every_stage(sim, steps)
    assert stages == 3 * steps
    # the lists were kept: far fewer builds than steps, yet more than the first
    assert 1 < builds < steps / 3, builds


def test_kept_lists_change_the_results_only_by_roundoff():
    """The same dam break with the lists kept and rebuilt before every step:
    the sums differ only in their order (the rows follow the build's cells)."""
    a, b = simulation(dam_break(), reuse=True), simulation(dam_break(), reuse=False)
    for sim in (a, b):
        for _ in range(400):
            sim.stepper.step()
    assert b.stepper.rebuilds == 400 and a.stepper.rebuilds < 100
    sa, sb = a.gather_state(), b.gather_state()
    assert np.array_equal(sa["id"], sb["id"])
    for k, scale in (("x", A), ("y", A), ("vx", 1.0), ("vy", 1.0), ("rho", 1000.0)):
        err = np.abs(sa[k] - sb[k]).max() / scale
        assert err < 1e-11, (k, err)
