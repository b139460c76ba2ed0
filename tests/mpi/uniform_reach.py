"""Run a periodic reach under mpiexec; rank 0 writes its time series as JSON.

    mpiexec -n 2 python -m mpi4py tests/mpi/uniform_reach.py SCENE OUT.json
        [--every 0.5] [--end T] [--restart CHECKPOINT.h5] [--save-checkpoint DIR]

Row 0 is the starting state (t = 0, or the checkpoint's time); each later row,
every ``--every`` simulated seconds, holds the time, the mean velocity V, the
streamwise momentum P, the mean depth H (volume / length) and the friction
and wall impulses since t = 0, and E17's force recomputed from the
particles (not from the friction effect's tally), all summed over the ranks
(tests/test_uniform_flow.py).  ``--restart`` continues from a checkpoint of
the same scene (one that differs in anything but the end time, output and
checkpoint settings is refused); ``--save-checkpoint`` writes one at the end.

The spun-up state the CI test starts from (tests/data/README.md) is made by

    mpiexec -n 2 python -m mpi4py tests/mpi/uniform_reach.py cases/uniform_reach_tiny.toml \\
        runs/reach_spinup.json --end 120 --save-checkpoint runs/reach_spinup
"""
import argparse
import json
import os

import numpy as np

from decomposition.comm import SlabDecomposition, abort_on_error, world
from mpisph import checkpoint
from mpisph.cli import ensure_warm
from mpisph.scene import load
from mpisph.simulation import Simulation


def start(args, sc, comm):
    ensure_warm(comm)                 # every rank loads the kernels, as under `mpisph run`
    sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
    if args.restart:
        _, resolved, _ = checkpoint.read(args.restart)
        diff = checkpoint.incompatible(resolved, sc)
        if diff:
            raise SystemExit(f"{args.restart} is from another scene than {args.scene} ({diff[:4]}...): "
                             f"make it again with the command in tests/mpi/uniform_reach.py")
        sim.restore(args.restart)
    return sim


def e17_force_x(sc, f, walls, length):
    """E17 summed over this rank's fluid, recomputed here from the particles'
    state and the formula of docs/method.md section 3, not read from the friction effect: each
    fluid particle with a wall particle within r0 (periodic in x) gets
    m a = -m (C_rough / r0) |v| v, once (walls.friction_count "particle").
    Streamwise force per metre of channel (N/m)."""
    n, r0 = f.n_owned, sc.r0
    near = np.flatnonzero(f.y[:n] < walls.y.max() + r0)
    ddx = f.x[near, None] - walls.x[None, :]
    ddx -= length * np.round(ddx / length)
    touching = near[(ddx ** 2 + (f.y[near, None] - walls.y[None, :]) ** 2 < r0 * r0).any(axis=1)]
    vx, vy = f.vx[touching], f.vy[touching]
    return float(-(f.mass[touching] * sc.walls.c_rough / r0 * np.hypot(vx, vy) * vx).sum())


def main(args):
    sc = load(args.scene)
    if args.end is not None:
        sc.time.end_s = args.end
    comm = world()
    sim = start(args, sc, comm)
    f, d = sim.fluid, sim.decomp
    length = sc.domain.x_max_m - sc.domain.x_min_m

    def row():
        n = f.n_owned
        m = f.mass[:n]
        e17 = e17_force_x(sc, f, sim.walls_global, length)
        mass, p, vol, e17 = d.sum([m.sum(), (m * f.vx[:n]).sum(), (m / f.rho[:n]).sum(), e17])
        c = sim.counters()
        return mass, dict(t=sim.stepper.t, V=p / mass, P=p, H=vol / length, I_fric=c["friction_impulse_x_N_s_m"],
                          I_wall=c["wall_impulse_x_N_s_m"], n_fric=c["friction_particles"], F_e17=e17)

    mass, first = row()
    rows, t = [first], sim.stepper.t
    while t < sc.time.end_s - 1e-9:
        t = min(sc.time.end_s, t + args.every)
        sim.run(t_end=t, write=False)
        rows.append(row()[1])
    if args.save_checkpoint:
        if comm.rank == 0:
            os.makedirs(args.save_checkpoint, exist_ok=True)
        d.barrier()
        checkpoint.write(sim, args.save_checkpoint)
    if comm.rank == 0:
        with open(args.out, "w") as fh:
            json.dump(dict(mass=mass, length=length, ranks=comm.size, restart=args.restart, rows=rows), fh)


def parse():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--every", type=float, default=0.5, help="seconds of simulated time between rows")
    ap.add_argument("--end", type=float, help="end time (s); default the scene's time.end_s")
    ap.add_argument("--restart", help="continue from this checkpoint file")
    ap.add_argument("--save-checkpoint", help="write a checkpoint into this folder at the end")
    return ap.parse_args()


if __name__ == "__main__":
    abort_on_error(main, parse())
