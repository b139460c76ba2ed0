"""A periodic reach started from another run's particles instead of a lattice.

    mpiexec -n 2 .venv/bin/python -m mpi4py scripts/paper/reach_from_run.py CHECKPOINT --x0 100 [--length 8]
        [--row 0.004:2] [--sound-speed-factor 10] [--relaxations 4] [--out runs/reach_from_run]
    ... scripts/paper/reach_from_run.py CHECKPOINT --x0 100 --scene REACH.toml

The reach is scripts/paper/table1.py's for the Table 1 row (the model of
docs/log/table1.md: its walls, friction, alpha, h/dx and run length), but its
water is the particles of CHECKPOINT (a run over the same bed at y = 0, e.g.
the developing channel's) with x0 <= x < x0 + length, moved to start at
x = 0, with their velocities and densities.  A periodic reach holds its
volume, so the depth is the one the cut carries.  Prints the reach's depth,
velocity and Manning n (E8) from its profiles.h5, as table1.py does: an
experiment on whether the resistance a reach measures depends on how its
particles are arranged (docs/log/developing_channel.md).

``--scene REACH.toml`` takes the reach's scene from a file instead (e.g. the
Manning-bed reach of ``mpisph calibrate``, runs/.../iter1/scene.toml); the cut
is then the scene's periodic length, and the run its time.end_s.

CHECKPOINT ``lattice`` keeps table1.py's own lattice start; ``--jitter F``
then moves each particle by a uniform random offset in [-F dx, F dx] along
each axis (seeded by particle id, so the same on any rank count): does a
lattice that starts disordered find the channel's state or the lattice's?
"""
import argparse
import json
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from mpisph import calibration as cal  # noqa: E402
from mpisph import checkpoint, paper_reach  # noqa: E402


def pick_row(ap, key):
    """The Table 1 row C_rough:q (mpisph.paper_reach.pick); a bad key an argparse error."""
    try:
        return paper_reach.pick([key], 1)[0]
    except ValueError as exc:
        ap.error(f"--row: {exc}")


def cut(path, x0, length):
    """The checkpoint's particles with x0 <= x < x0 + length, shifted by -x0."""
    p = {k: a for k, a in checkpoint.read(path)[2].items() if k in ("x", "y", "vx", "vy", "rho", "mass")}
    sel = (p["x"] >= x0) & (p["x"] < x0 + length)
    out = {k: a[sel] for k, a in p.items()}
    out["x"] = out["x"] - x0
    out["id"] = np.arange(len(out["x"]), dtype=np.int64)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--x0", type=float, help="start of the cut in the run's x (m); required with a checkpoint")
    ap.add_argument("--length", type=float, default=8.0)
    ap.add_argument("--row", default="0.004:2", help="Table 1 row C_rough:q whose reach this is")
    ap.add_argument("--dx", type=float, default=0.1)
    ap.add_argument("--sound-speed-factor", type=float, default=10.0, help="c_s = factor x 1.3 V (table1.py)")
    ap.add_argument("--relaxations", type=float, default=4.0)
    ap.add_argument("--jitter", type=float, default=0.0, help="with CHECKPOINT lattice: offsets up to this many dx")
    ap.add_argument("--scene", help="the periodic reach's scene file (instead of --row's table1.py reach)")
    ap.add_argument("--out", default="runs/reach_from_run")
    a = ap.parse_args(argv)
    if a.checkpoint != "lattice" and a.x0 is None:
        ap.error("--x0 is required with a checkpoint")
    if a.checkpoint != "lattice" and a.jitter:
        ap.error("--jitter applies to the lattice start only (CHECKPOINT lattice)")
    from decomposition.comm import SlabDecomposition, world
    from mpisph import design, output
    from mpisph.analysis import analyse
    from mpisph.calibrate import jitter, start_from
    from mpisph.scene import from_dict
    from mpisph.simulation import Simulation
    comm = world()
    if a.scene:
        text = Path(a.scene).read_text()
        dom = tomllib.loads(text)["domain"]
        if not dom.get("periodic_x"):
            ap.error(f"--scene {a.scene}: domain.periodic_x must be true (a periodic reach)")
        a.length = dom["x_max_m"] - dom["x_min_m"]
        row = None
    else:
        row = pick_row(ap, a.row)
        text = paper_reach.reach_scene(row, a.dx, design.H_OVER_DX, a.length, a.relaxations, "reach_from_run",
                                       sound_speed_factor=a.sound_speed_factor)
    folder = Path(a.out)
    if comm.rank == 0:
        output.prepare_folder(folder, True)
        (folder / "scene.toml").write_text(text)
    comm.Barrier()
    scene = from_dict(tomllib.loads(text), str(folder / "scene.toml"))
    sim = Simulation(scene, SlabDecomposition.factory(comm), folder, log=sys.stdout)
    if a.checkpoint == "lattice":
        jitter(sim, a.jitter * a.dx)
    else:
        start_from(sim, cut(a.checkpoint, a.x0, a.length))
    count = sim.n_global
    t0 = time.perf_counter()
    sim.run(t_end=scene.time.end_s)
    wall = time.perf_counter() - t0
    if comm.rank == 0:
        res = analyse(folder / "profiles.h5")
        h_sim = float(cal.normal_depth(row["q_m2s"], res["manning_n"], paper_reach.S0)) if row else math.nan
        out = dict(checkpoint=a.checkpoint, x0=a.x0, length=a.length, jitter=a.jitter, particles=count,
                   depth=res["depth"], velocity=res["velocity"], manning_n=res["manning_n"], H_sim=h_sim,
                   a_over_u_star=(res["profile"] or {}).get("a_over_u_star", math.nan), wall_s=wall)
        (folder / "reach_from_run.json").write_text(json.dumps(out, indent=1))
        print(f"[reach_from_run] {count} particles, depth {res['depth']:.4f} m, V {res['velocity']:.4f} m/s, "
              f"n {res['manning_n']:.5f}, a/v* {out['a_over_u_star']:.3g}, {wall:.0f} s wall", flush=True)
    return 0


if __name__ == "__main__":
    from decomposition.comm import abort_on_error
    abort_on_error(main)
