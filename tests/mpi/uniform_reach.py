"""Run a periodic reach under mpiexec; rank 0 writes its time series as JSON.

    mpiexec -n 2 python -m mpi4py tests/mpi/uniform_reach.py SCENE OUT.json [EVERY_S [END_S]]

Each row holds the time, the mean velocity V, the streamwise momentum P, the
mean depth H (volume / length) and the friction and wall impulses, all summed
over the ranks (tests/test_uniform_flow.py).
"""
import json
import sys

from decomposition.comm import SlabDecomposition, world
from mpisph.scene import load
from mpisph.simulation import Simulation


def main(scene_path, out, every=0.5, end=None):
    sc = load(scene_path)
    if end is not None:
        sc.time.end_s = end
    comm = world()
    sim = Simulation(sc, lambda *a: SlabDecomposition(comm, *a), None, log=None)
    f = sim.fluid
    length = sc.domain.x_max_m - sc.domain.x_min_m

    def sums():
        n = f.n_owned
        m = f.mass[:n]
        return [comm.allreduce(float(v)) for v in (m.sum(), (m * f.vx[:n]).sum(), (m / f.rho[:n]).sum())]

    mass, p0, _ = sums()
    rows, t = [], 0.0
    while t < sc.time.end_s - 1e-9:
        t = min(sc.time.end_s, t + every)
        sim.run(t_end=t, write=False)
        c = sim.counters()
        _, p, vol = sums()
        rows.append(dict(t=sim.stepper.t, V=p / mass, P=p, H=vol / length, I_fric=c["friction_impulse_x_N_s_m"],
                         I_wall=c["wall_impulse_x_N_s_m"], n_fric=c["friction_particles"]))
    if comm.rank == 0:
        with open(out, "w") as fh:
            json.dump(dict(mass=mass, p0=p0, length=length, ranks=comm.size, rows=rows), fh)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(float(a) for a in sys.argv[3:]))
