"""Load imbalance of a channel that fills from its inlet (benchmark, not a test).

    NUMBA_NUM_THREADS=1 mpiexec -n 2 .venv/bin/python -m mpi4py scripts/bench/bench_fill.py \\
        cases/channel_small.toml [--t-end 10] [--every 1.0] [--no-rebalance]

Runs the scene (no output files) and prints, at intervals of simulated time,
each rank's particle count, the imbalance max/mean of the counts and of the
measured compute time since the last line, the slab edges, and at the end the
time-averaged imbalance and the number of rebalances.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from decomposition import slabs  # noqa: E402
from decomposition.comm import SlabDecomposition, abort_on_error, world  # noqa: E402
from mpisph.scene import load  # noqa: E402
from mpisph.simulation import Simulation  # noqa: E402

# the stepper's timers that include waiting for other ranks; every other timer is this rank's compute
WAITING = ("halo", "migrate", "dt")


def busy_seconds(timers):
    """Compute time so far: every timer (each effect, fused ones included, the
    neighbour search, the integration...) but those that wait for messages."""
    return sum(v for k, v in timers.items() if k not in WAITING)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--every", type=float, default=1.0)
    ap.add_argument("--no-rebalance", action="store_true")
    a = ap.parse_args()
    comm = world()
    sc = load(a.scene)
    sim = Simulation(sc, lambda *x: SlabDecomposition(comm, *x), None, log=None)
    if a.no_rebalance:
        sim.rebalance_every = 0
    t_end = a.t_end or sc.time.end_s
    rows = []
    wall0 = time.perf_counter()
    if comm.rank == 0:
        print(f"{'t (s)':>6} {'counts':>14} {'imb(count)':>10} {'imb(time)':>9}  edges", flush=True)
    while sim.stepper.t < t_end * (1 - 1e-12):
        before = busy_seconds(sim.timers)
        sim.run(t_end=min(t_end, sim.stepper.t + a.every), write=False)
        busy = busy_seconds(sim.timers) - before
        counts = sim.decomp.loads(sim.fluid.n_owned)
        busy_all = sim.decomp.loads(busy)
        rows.append((slabs.imbalance(counts), slabs.imbalance(busy_all)))
        if comm.rank == 0:
            print(f"{sim.stepper.t:6.2f} {str(counts.astype(int).tolist()):>14} {rows[-1][0]:10.2f} {rows[-1][1]:9.2f}  "
                  f"{sim.decomp.edges.tolist()}", flush=True)
    counters = sim.counters()           # collective: every rank calls it
    if comm.rank == 0:
        r = np.array(rows)
        print(f"mean imbalance: count {r[:, 0].mean():.2f}, compute time {r[:, 1].mean():.2f}; "
              f"rebalances {sim.rebalances}; wall {time.perf_counter() - wall0:.1f} s; counters {counters}")


abort_on_error(main)
