"""Benchmark: particle-steps per second on the dam break (not a test).

    .venv/bin/python scripts/bench.py [--sizes 10000 100000] [--steps 20]

For each size it runs the dam break of cases/dam_break.toml rescaled to about
that many particles, for a few steps after a warm-up: 1 rank x 1 thread,
1 rank x 2 threads, and 2 ranks x 1 thread (under mpiexec).  It prints the
machine, particle-steps/s, neighbour pairs evaluated per second (pairs with
r < support, counted once per pair loop and per stage), the time of each
effect, of the neighbour search, of the halo exchange and migration, and the
bytes sent per step.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def dam_scene(n_target, kernel="gaussian"):
    from mpisph.scene import load
    sc = load(ROOT / "cases" / "dam_break.toml")
    a = 0.25
    dx = a * np.sqrt(2.0 / n_target)
    sc.particles.dx_m = dx
    sc.particles.kernel = kernel
    sc.walls.dxc_m = 0.4 * dx
    b = sc.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = dx / 2, a + dx / 2, dx / 2, 2 * a + dx / 2
    return sc


def channel_scene(n_target, kernel="gaussian"):
    """A periodic reach of the paper's channel (dx = 0.1 m, depth 2.4 m,
    friction bed, 1 % slope), as long as it takes to hold n_target particles."""
    from mpisph.scene import load
    sc = load(ROOT / "cases" / "periodic_channel_small.toml")
    dx, depth = 0.1, 2.4
    length = round(n_target / (depth / dx)) * dx
    sc.effects = ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls", "friction"]
    sc.particles.dx_m, sc.particles.kernel = dx, kernel
    sc.walls.dxc_m, sc.walls.c_rough = 0.04, 0.008
    sc.walls.segments = [[0.0, 0.0, length, 0.0]]
    sc.domain.x_max_m, sc.domain.y_max_m = length, 6.0
    sc.physics.max_speed_m_s = 8.0
    b = sc.fluid[0]
    b.x_max_m, b.y_min_m, b.y_max_m, b.vx_m_s = length, dx / 2, depth + dx / 2, 6.0
    return sc


CASES = {"dam_break": dam_scene, "channel": channel_scene}


def pair_count(sim):
    """Pairs (i, j), i owned, with r < support, at the current positions."""
    from mpisph.kernels.smoothing import KERNELS, SUPPORT_OVER_H
    f = sim.fluid
    sc = sim.scene
    support = SUPPORT_OVER_H[KERNELS[sc.particles.kernel]] * sc.h
    g = sim.stepper.grid
    order = np.zeros(f.n_total, np.int64)
    g.bin(f.x, f.y, f.id, f.n_total, order)
    from mpisph.kernels.grid import cell_codes
    cells = cell_codes(f.x, f.y, f.n_owned, g.x0, g.y0, g.inv_cs, g.col0, g.nx, g.ny)
    total = 0
    cs = g.cell_start
    for i in range(f.n_owned):
        ix, iy = divmod(int(cells[i]), g.ny)
        for jx in range(max(ix - 1, 0), min(ix + 2, g.nx)):
            lo = jx * g.ny + max(iy - 1, 0)
            hi = jx * g.ny + min(iy + 1, g.ny - 1)
            j = order[cs[lo]:cs[hi + 1]]
            d2 = (f.x[j] - f.x[i]) ** 2 + (f.y[j] - f.y[i]) ** 2
            total += int(np.count_nonzero(d2 < support * support)) - 1
    return total


PAIR_LOOPS = ("pressure", "artificial_viscosity", "pressure+artificial_viscosity")


def run_case(n_target, steps, kernel, comm=None, case="dam_break", fuse=True):
    import numba
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = comm or world()
    sc = CASES[case](n_target, kernel)
    sim = Simulation(sc, lambda *a: SlabDecomposition(comm, *a), None, log=None, fuse=fuse)
    sim.rebalance_every = 0
    for _ in range(3):                        # warm-up (compiled already by the cache)
        sim.stepper.step()
    sim.timers.clear()
    sim.decomp.bytes_sent = 0
    pairs_local = pair_count(sim)
    comm.Barrier()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.stepper.step()
    comm.Barrier()
    wall = time.perf_counter() - t0
    pairs = comm.allreduce(pairs_local)
    n = sim.n_global
    # pair evaluations: each (i, j) within the support, once per fluid pair
    # loop that visits it (1 when fused, 2 when not) and per RK stage
    loops = sum(1 for e in sim.effects if e.name in PAIR_LOOPS)
    timers = {k: comm.allreduce(v) / comm.size / steps for k, v in sim.timers.items()}
    return dict(case=case, fused=loops == 1, n=n, ranks=comm.size, threads=numba.get_num_threads(), kernel=kernel, steps=steps, wall=wall,
                psteps=n * steps / wall, pairs_per_s=pairs * 3 * loops * steps / wall,
                pairs_per_particle=pairs / n, timers_ms={k: 1e3 * v for k, v in timers.items()},
                bytes_per_step=comm.allreduce(sim.decomp.bytes_sent) / steps)


def memory(n_target, kernel):
    """Peak resident memory per particle of the channel case at n_target particles
    (one rank), after two steps: total, and above the interpreter's baseline."""
    import resource
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    comm = world()
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    sc = channel_scene(n_target, kernel)
    t0 = time.perf_counter()
    sim = Simulation(sc, lambda *a: SlabDecomposition(comm, *a), None, log=None)
    for _ in range(2):
        sim.stepper.step()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    n = sim.n_global
    print(f"  memory: channel {n} particles ({kernel}), 1 rank: peak RSS {peak / 1e6:.0f} MB = "
          f"{peak / n:.0f} B/particle; above the {base / 1e6:.0f} MB baseline: {(peak - base) / n:.0f} B/particle "
          f"({time.perf_counter() - t0:.0f} s for set-up and 2 steps)")


def show(r):
    t = r["timers_ms"]
    comm_ms = t.get("halo", 0) + t.get("migrate", 0)
    step_ms = 1e3 * r["wall"] / r["steps"]
    parts = "  ".join(f"{k} {v:.1f}" for k, v in sorted(t.items(), key=lambda kv: -kv[1]))
    print(f"  {r['case']:<9s} {r['n']:>7d} particles  {r['ranks']} rank x {r['threads']} thread  {r['kernel']:<11s} "
          f"{'fused' if r.get('fused') else 'split':5s} "
          f"{r['psteps'] / 1e6:6.3f} M particle-steps/s  {r['pairs_per_s'] / 1e6:6.1f} M pairs/s "
          f"({r['pairs_per_particle']:.0f} neighbours)  step {step_ms:.1f} ms, comm {100 * comm_ms / step_ms:.1f} %  "
          f"{r['bytes_per_step'] / 1e3:.1f} kB sent/step")
    print(f"      ms per step: {parts}")
    sys.stdout.flush()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10000, 100000])
    ap.add_argument("--steps", type=int, default=0, help="steps per run (default: ~2e6 particle-steps)")
    ap.add_argument("--kernels", nargs="+", default=["gaussian"])
    ap.add_argument("--cases", nargs="+", default=["dam_break"], choices=list(CASES))
    ap.add_argument("--split", action="store_true",
                    help="also time pressure and viscosity as two pair loops (the unfused reference)")
    ap.add_argument("--memory", type=int, metavar="N", help="only measure peak memory per particle at N particles")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--json", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        from decomposition.comm import world
        r = run_case(args.sizes[0], args.steps, args.kernels[0], case=args.cases[0])
        if world().rank == 0:
            Path(args.json).write_text(json.dumps(r))
        return 0
    if args.memory:
        memory(args.memory, args.kernels[0])
        return 0
    import numba
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
    print(f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numba {numba.__version__}")
    for case, n, kernel in ((c, n, k) for c in args.cases for n in args.sizes for k in args.kernels):
            steps = args.steps or max(3, int(2e6 / n))
            base = None
            if args.split:
                numba.set_num_threads(1)
                r = run_case(n, steps, kernel, case=case, fuse=False)
                show(r)
                split = r["wall"]
            for threads in (1, 2):
                numba.set_num_threads(threads)
                r = run_case(n, steps, kernel, case=case)
                show(r)
                base = base or r["wall"]
                if threads == 1 and args.split:
                    print(f"      fused vs split pair loops, 1 x 1: {split / r['wall']:.2f}x")
                if threads == 2:
                    print(f"      speed-up 1 rank x 2 threads vs 1 x 1: {base / r['wall']:.2f}")
            numba.set_num_threads(1)
            out = Path(f"/tmp/mpisph-bench-{os.getpid()}.json")
            env = dict(os.environ, NUMBA_NUM_THREADS="1")
            env.setdefault("UCX_TLS", "tcp,sm,self")
            env.setdefault("HYDRA_LAUNCHER", "fork")
            subprocess.run(["mpiexec", "-n", "2", sys.executable, "-m", "mpi4py", __file__, "--worker",
                            "--sizes", str(n), "--steps", str(steps), "--kernels", kernel, "--cases", case,
                            "--json", str(out)], check=True, env=env)
            r = json.loads(out.read_text())
            show(r)
            print(f"      speed-up 2 ranks x 1 thread vs 1 x 1: {base / r['wall']:.2f} "
                  f"(efficiency {50 * base / r['wall']:.0f} %)")
            out.unlink()
    return 0


if __name__ == "__main__":
    sys.exit(main())
