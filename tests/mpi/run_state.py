"""Run a scene for a number of steps on COMM_WORLD and save the final state.

Usage: mpiexec -n N python -m mpi4py tests/mpi/run_state.py SCENE STEPS OUT.npz [key=value ...]

key=value overrides scene parameters (section.key=value, a list as JSON; "periodic" sets
domain.periodic_x; add_effect=NAME appends an effect, remove_effect=NAME drops one).  Rank 0 writes the particles sorted by global id, the
time, dt history and the slab edges seen, for comparison between rank counts.
"""
import json
import sys

import numpy as np

from decomposition.comm import SlabDecomposition, abort_on_error, world
from mpisph.cli import ensure_warm
from mpisph.scene import load
from mpisph.particles import STATE_FIELDS
from mpisph.simulation import Simulation


def main():
    path, steps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    scene = load(path)
    opts = {}
    for kv in sys.argv[4:]:
        k, v = kv.split("=")
        if k in ("rebalance_every", "rebalance_threshold", "halo_scale", "fail_at_step", "skew"):
            opts[k] = float(v)
            continue
        if k == "rebalance_by":
            opts[k] = v
            continue
        if k == "add_effect":
            scene.effects.append(v)
            continue
        if k == "remove_effect":
            scene.effects.remove(v)
            continue
        sec, key = k.split(".")
        targets = scene.fluid if sec == "fluid" else [getattr(scene, sec)]
        for obj in targets:
            cur = getattr(obj, key)
            setattr(obj, key, (v.lower() == "true") if isinstance(cur, bool)
                    else json.loads(v) if isinstance(cur, list) else type(cur)(v))
    comm = world()
    ensure_warm(comm)                 # every rank loads the kernels, as under `mpisph run`
    if "halo_scale" in opts:          # a deliberately wrong halo width, to show the tests catch it
        import mpisph.simulation as ms
        ms.HALO_SKIN = opts["halo_scale"] - 1.0
    sim = Simulation(scene, SlabDecomposition.factory(comm), None, log=None)
    if "halo_scale" in opts:
        sim.stepper.radius = 0.0      # and switch off the skin guard that would stop it first
    if opts.get("skew") and comm.size > 1:
        # start from bad bounds (rank 0 gets the fewest columns allowed) for the rebalancer to fix
        d = sim.decomp
        edges = np.linspace(d.min_cols, d.ncols, comm.size).astype(np.int64)
        d.set_edges(np.r_[0, edges])
        d.redistribute(sim.fluid, STATE_FIELDS)
        sim.stepper.set_bounds()
    sim.rebalance_every = int(opts.get("rebalance_every", 0))
    sim.rebalance_threshold = opts.get("rebalance_threshold", 1.2)
    sim.rebalance_by = opts.get("rebalance_by", sim.rebalance_by)
    fail_at = int(opts.get("fail_at_step", -1))
    dts, edges, n_owned, built = [], [], [], []
    x_init = np.zeros(sim.n_global)
    st0 = sim.gather_state()
    if comm.rank == 0:
        x_init[st0["id"]] = st0["x"]
    halo_ok = True
    for k in range(steps):
        if k == fail_at and comm.rank == 1:
            raise RuntimeError("deliberate failure on rank 1")
        builds0 = sim.stepper.rebuilds
        sim.stepper.prepare()
        built.append(sim.stepper.rebuilds > builds0)
        # every halo particle lies within the halo width of this slab's faces,
        # plus the skin it may drift while the lists are kept (mpisph.step: a
        # scene with walls, as every one run here, moves no particle further)
        f, d = sim.fluid, sim.decomp
        hx = f.x[f.n_owned:f.n_total]
        slack = sim.stepper.skin
        lo, hi = d.x_lo - d.width - slack, d.x_hi + d.width + slack
        halo_ok &= bool(np.all((hx >= lo) & (hx < hi)))
        sim.stepper.step(prepared=True)      # (rebalancing, if due, before a rebuild of the lists)
        dts.append(sim.stepper.dt)
        edges.append(tuple(sim.decomp.edges))
        n_owned.append(sim.decomp.loads(sim.fluid.n_owned))
    halo_ok = d.all_true(halo_ok)
    state = sim.gather_state()
    diag = sim.diagnostics()
    if comm.rank == 0:
        np.savez(out, dts=np.array(dts), t=sim.stepper.t, edges=np.array(edges), n_owned=np.array(n_owned),
                 mass_total=diag["mass"], ke=diag["ke"], halo_ok=halo_ok, x_init=x_init,
                 rebalances=sim.rebalances, built=np.array(built), yielding=sim.decomp.yielding, **state)


abort_on_error(main)
