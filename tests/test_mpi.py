"""Tier 3: 2-rank runs under mpiexec equal the 1-rank run, particle by particle."""
import os
import time

import numpy as np
import pytest

from conftest import CASES, ROOT, mpirun, timed_run

SCRIPT = ROOT / "tests" / "mpi" / "run_state.py"
DAM = ["particles.dx_m=0.0125", "walls.dxc_m=0.005"]


def state(tmp_path, nranks, scene, steps, *opts, tag=""):
    out = tmp_path / f"state_{nranks}{tag}.npz"
    r = mpirun(nranks, [SCRIPT, scene, steps, out, *opts])
    assert r.returncode == 0, r.stdout + r.stderr
    return np.load(out)


def assert_same(a, b):
    assert np.array_equal(a["id"], b["id"])
    for k in ("x", "y", "vx", "vy", "rho", "mass", "dts"):
        assert np.array_equal(a[k], b[k]), (k, np.abs(a[k] - b[k]).max())


RANKS = (2, 3, 4)


@pytest.fixture(scope="module")
def dam(tmp_path_factory):
    """The dam break on 1 rank, and on 2, 3 and 4 ranks from skewed bounds
    (rank 0 the thinnest slab allowed) with rebalancing every 20 steps.  3 and
    4 ranks oversubscribe the 2 cores of CI: the decomposition then waits by
    yielding (decomposition.comm.wait_mode)."""
    tmp = tmp_path_factory.mktemp("dam")
    runs = {1: state(tmp, 1, CASES / "dam_break.toml", 600, *DAM)}
    for n in RANKS:
        runs[n] = state(tmp, n, CASES / "dam_break.toml", 600, *DAM, "rebalance_every=20", "skew=1")
    return runs


@pytest.mark.parametrize("n", RANKS)
def test_dam_break_n_ranks_equal_one_rank_bitwise(dam, n):
    assert_same(dam[1], dam[n])


@pytest.mark.parametrize("n", RANKS)
def test_lists_kept_and_rebuilt_at_the_same_steps(dam, n):
    """The halo and neighbour lists are kept across steps while they hold
    (mpisph.step), and built at the same steps whatever the rank count:
    the premise of the bitwise equality above."""
    one, many = dam[1]["built"], dam[n]["built"]
    assert np.array_equal(one, many)
    assert one[0] and 1 < one.sum() < len(one) / 2, one.sum()


@pytest.mark.parametrize("n", RANKS)
def test_migration_and_rebalancing_happened(dam, n):
    many = dam[n]
    counts = many["n_owned"]
    assert len(np.unique(counts[:, 0])) > 1, "no particle migrated"
    assert int(many["rebalances"]) >= 1
    assert len(np.unique(many["edges"], axis=0)) > 1, "bounds never moved"
    # every slab, interior ones included, held particles at some time
    assert np.all(counts.max(axis=0) > 0)


@pytest.mark.parametrize("n", RANKS)
def test_ranks_yield_when_they_outnumber_the_cores(dam, n):
    assert bool(dam[n]["yielding"]) == (n > len(os.sched_getaffinity(0)))


@pytest.mark.parametrize("n", RANKS)
def test_ids_count_mass_conserved(dam, n):
    one, many = dam[1], dam[n]
    assert np.array_equal(many["id"], np.arange(len(many["id"])))      # none lost, none twice
    assert np.all(many["n_owned"].sum(axis=1) == len(one["id"]))
    assert many["mass_total"] == pytest.approx(one["mass"].sum(), rel=1e-14)
    assert bool(many["halo_ok"])


def test_periodic_channel_two_ranks_equal_one_rank(tmp_path):
    one = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 300)
    two = state(tmp_path, 2, CASES / "periodic_channel_small.toml", 300, "rebalance_every=10")
    assert_same(one, two)
    # particles crossed the periodic wrap (x_max -> x_min) and positions stay in [0, 4)
    wrapped = one["x"] < one["x_init"][one["id"]] - 2.0
    assert wrapped.sum() > 0
    assert one["x"].min() >= 0.0 and one["x"].max() < 4.0


def test_wall_pressure_two_ranks_equal_one_rank(tmp_path):
    """The wall's missing pressure term reads wall particles up to 3h away,
    beyond E6's r0: across rank faces too, the same state as on one rank."""
    opts = ("add_effect=wall_pressure",)
    one = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 300, *opts)
    two = state(tmp_path, 2, CASES / "periodic_channel_small.toml", 300, "rebalance_every=10", *opts)
    assert_same(one, two)
    plain = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 300, tag="plain")
    assert not np.array_equal(one["y"], plain["y"])       # the term acted


def test_manning_bed_two_ranks_equal_one_rank(tmp_path):
    """The Manning bed reads the water column 2.7 h either side of each bed
    point, across rank faces and the periodic wrap: the same state as on one
    rank, with rebalancing; and it slows the reach the Lennard-Jones bed alone
    would let accelerate."""
    opts = ("add_effect=manning_friction", "walls.manning_n=0.03")
    one = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 300, *opts)
    two = state(tmp_path, 2, CASES / "periodic_channel_small.toml", 300, "rebalance_every=10", *opts)
    assert_same(one, two)
    plain = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 300, tag="plain")
    assert one["vx"].mean() < plain["vx"].mean() - 1e-3


def test_float32_pair_loop_two_ranks_equal_one_rank(tmp_path):
    """particles.pair_float = "float32": a row's float32 sums are taken in
    the row's order, which no decomposition changes, so 2 ranks give the
    1-rank state bitwise. The state is not the float64 one (the loop ran in
    float32) but stays near it after 300 steps: positions within 1e-7 m,
    velocities 3e-6 m/s, densities 1e-4 kg/m^3 (7e-9, 2.4e-7 and 6e-6 were
    measured)."""
    opts = ("particles.pair_float=float32",)
    one = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 300, *opts)
    two = state(tmp_path, 2, CASES / "periodic_channel_small.toml", 300, "rebalance_every=10", *opts)
    assert_same(one, two)
    wide = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 300, tag="float64")
    assert np.array_equal(one["id"], wide["id"])
    for k, tol in (("x", 1e-7), ("y", 1e-7), ("vx", 3e-6), ("vy", 3e-6), ("rho", 1e-4)):
        d = np.abs(one[k] - wide[k]).max()
        assert 0 < d < tol, (k, d)


@pytest.mark.parametrize("outlet", [(), ("outflow.x_m=1.5", "outflow.buffer_m=0.45")], ids=["plain", "buffer"])
def test_manning_channel_two_ranks_equal_one_rank(tmp_path, outlet):
    """A channel filling from its inlet with the Manning bed in place of E17:
    rank 1 starts empty and receives the water; the same state as on one rank.
    Also with the outlet at 1.5 m and its buffer (effects.outflow), which
    the water reaches and leaves through within the run."""
    scene = ROOT / "tests" / "channel_tiny.toml"
    opts = ("remove_effect=friction", "add_effect=manning_friction", "walls.manning_n=0.02", *outlet)
    one = state(tmp_path, 1, scene, 1500, *opts)
    two = state(tmp_path, 2, scene, 1500, "rebalance_every=20", *opts)
    assert two["n_owned"][-1].min() > 0
    if outlet:      # ids are given in injection order: the missing ones have left
        assert one["id"].max() + 1 - len(one["id"]) > 10
    assert_same(one, two)


def test_manning_channel_with_wendland_at_designs_settings_two_ranks_equal_one_rank(tmp_path):
    """The Manning bed with the Wendland C2 kernel at h = 2 dx, the float32
    pair loop and Courant 0.3 (a rung of the fed-channel ladder that design
    may choose): the filling channel's state on 2 ranks equals 1 rank's."""
    scene = ROOT / "tests" / "channel_tiny.toml"
    opts = ("remove_effect=friction", "add_effect=manning_friction", "walls.manning_n=0.02",
            "particles.kernel=wendland_c2", "particles.h_over_dx=2.0", "particles.pair_float=float32",
            "time.cfl=0.3")
    one = state(tmp_path, 1, scene, 1000, *opts)
    two = state(tmp_path, 2, scene, 1000, "rebalance_every=20", *opts)
    assert two["n_owned"][-1].min() > 0
    assert_same(one, two)


def test_a_river_reach_with_a_stage_a_subcritical_inlet_and_a_hydrograph_two_ranks_equal_one_rank(tmp_path):
    """The subcritical reach (tests/rivers/reach_stage.toml) fed by a rising
    hydrograph: its inlet (rank 0) follows the depth below it and its outlet
    (rank 1) holds the level, each from sums over both ranks; the state
    after 800 steps on 2 ranks equals 1 rank's, bitwise."""
    scene = ROOT / "tests" / "rivers" / "reach_stage.toml"
    opts = ("inflow.discharge_series=[[0.0,0.5],[1.0,0.7]]",)
    one = state(tmp_path, 1, scene, 800, *opts)
    two = state(tmp_path, 2, scene, 800, "rebalance_every=20", *opts)
    assert two["n_owned"][-1].min() > 0
    assert one["id"].max() + 1 - len(one["id"]) > 10       # water left through the stage
    assert_same(one, two)


def test_deferred_edits_two_ranks_equal_one_rank_with_fewer_builds(tmp_path):
    """time.defer_edits: the inflow adds and the outflow removes particles
    only at steps that rebuild the lists for another reason. With the four
    inflow rows at four speeds (so that their particles fall due at
    different steps) and water through the outlet at 1.5 m: 2 ranks give
    the 1-rank state bitwise; the lists are built at fewer than 90 % as many
    steps as without it (172 against 220 were measured, the fill front's
    own drift building most); and the injection lags by no more than one
    particle per row (4) behind the run without it."""
    scene = ROOT / "tests" / "channel_tiny.toml"
    opts = ("remove_effect=friction", "add_effect=manning_friction", "walls.manning_n=0.02", "outflow.x_m=1.5",
            "inflow.row_speeds_m_s=[1.6,2.2,2.8,3.4]")
    one = state(tmp_path, 1, scene, 1500, *opts, "time.defer_edits=true")
    two = state(tmp_path, 2, scene, 1500, "rebalance_every=20", *opts, "time.defer_edits=true")
    assert one["id"].max() + 1 - len(one["id"]) > 10         # water has left
    assert_same(one, two)
    plain = state(tmp_path, 1, scene, 1500, *opts, tag="plain")
    assert one["built"].sum() < 0.9 * plain["built"].sum(), (one["built"].sum(), plain["built"].sum())
    assert 0 <= int(plain["id"].max()) - int(one["id"].max()) <= 4


def test_balance_by_time_two_ranks_equal_one_rank(tmp_path):
    """MPISPH_REBALANCE_BY=time (the bounds weighed by each rank's measured
    cost): from skewed bounds, rebalancing every 20 steps at a threshold of
    1.02, the dam break on 2 ranks gives the 1-rank state bitwise, and the
    bounds did move."""
    one = state(tmp_path, 1, CASES / "dam_break.toml", 300, *DAM)
    two = state(tmp_path, 2, CASES / "dam_break.toml", 300, *DAM, "rebalance_every=20", "skew=1",
                "rebalance_threshold=1.02", "rebalance_by=time")
    assert_same(one, two)
    assert int(two["rebalances"]) > 0


def test_too_thin_halo_is_caught(tmp_path):
    one = state(tmp_path, 1, CASES / "dam_break.toml", 150, *DAM)
    thin = state(tmp_path, 2, CASES / "dam_break.toml", 150, *DAM, "halo_scale=0.5", tag="thin")
    assert not np.array_equal(one["vx"], thin["vx"])


def test_empty_rank(tmp_path):
    # one particle: rank 1 holds nothing for the whole run
    scene = ROOT / "tests" / "mpi" / "one_particle.toml"
    one = state(tmp_path, 1, scene, 100)
    two = state(tmp_path, 2, scene, 100)
    assert two["n_owned"][:, 1].max() == 0 or two["n_owned"][:, 0].max() == 0
    assert_same(one, two)


def test_rank_becoming_empty(tmp_path):
    # one particle thrown downstream: it starts on rank 0 and ends on rank 1
    scene = ROOT / "tests" / "mpi" / "one_particle_moving.toml"
    one = state(tmp_path, 1, scene, 300)
    two = state(tmp_path, 2, scene, 300)
    n = two["n_owned"]
    assert n[0, 0] == 1 and n[-1, 0] == 0 and n[-1, 1] == 1
    assert_same(one, two)


def test_fast_particle_crossing_a_face(tmp_path):
    # 60 m/s, 30 times the flow the scene expects: the halo-skin dt limit keeps it correct
    scene = ROOT / "tests" / "mpi" / "one_particle_moving.toml"
    one = state(tmp_path, 1, scene, 100, "fluid.vx_m_s=60.0", tag="fast")
    two = state(tmp_path, 2, scene, 100, "fluid.vx_m_s=60.0", tag="fast")
    assert two["n_owned"][-1, 1] == 1
    assert_same(one, two)


def test_exception_on_one_rank_stops_all_quickly(tmp_path):
    t0 = time.time()
    r = mpirun(2, [SCRIPT, CASES / "dam_break.toml", 1000, tmp_path / "x.npz", *DAM, "fail_at_step=5"], timeout=60)
    assert r.returncode != 0
    assert "deliberate failure on rank 1" in r.stderr + r.stdout
    assert time.time() - t0 < 45


# each rank's world size and MPI library, printed by rank 0 alone (two ranks
# writing to one pipe can interleave their lines)
WORLDS = ("from mpi4py import MPI; c = MPI.COMM_WORLD; "
          "w = c.gather(f'{c.size}:{MPI.Get_library_version().split()[0]}'); "
          "c.rank == 0 and print(*w)")


def test_the_launcher_starts_one_world():
    """The tests' launcher (mpisph.launch: the venv's MPICH launcher, written
    by the set-up) starts ranks that see each other: with another MPI's
    mpiexec each would be a world of one."""
    r = mpirun(2, ["-c", WORLDS], timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["2:MPICH", "2:MPICH"], r.stdout


def test_a_wrong_mpiexec_first_on_path_changes_nothing(tmp_path):
    """Another MPI's launcher first on PATH (OpenMPI's, once ParaView is
    installed) does not reach the tests or the README's commands: they run
    .venv/bin/mpiexec, which the set-up points at MPICH's own."""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "mpiexec").write_text("#!/bin/sh\necho 'this is not the MPI mpi4py was built against' >&2\nexit 3\n")
    (fake / "mpiexec").chmod(0o755)
    env = {"PATH": f"{fake}:{os.environ['PATH']}"}
    r = mpirun(2, ["-c", WORLDS], timeout=60, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["2:MPICH", "2:MPICH"], r.stdout


def test_a_run_reads_no_memory_it_did_not_write(tmp_path):
    """2000 steps of the tiny channel (inflow, outflow, Lennard-Jones and
    friction walls) on 1 and 2 ranks give the same state, bitwise, when every
    block malloc hands out starts as garbage (glibc's MALLOC_PERTURB_, shown
    to be in force: a fresh numpy.empty holds its byte) as when it does not:
    no result depends on uninitialised memory, so none on what the process
    ran before."""
    import subprocess
    import sys
    env = dict(os.environ, MALLOC_PERTURB_="165")
    probe = subprocess.run([sys.executable, "-c", "import numpy as np; b = np.empty(1000).view(np.uint8); "
                            "print(int(b.min()), int(b.max()))"], env=env, capture_output=True, text=True, check=True)
    assert probe.stdout.split() == ["90", "90"], probe.stdout               # 165 ^ 0xff
    scene = ROOT / "tests" / "channel_tiny.toml"
    for n in (1, 2):
        plain = state(tmp_path, n, scene, 2000)
        assert len(plain["id"]) > 100                                     # the inflow has filled part of it
        r = mpirun(n, [SCRIPT, scene, 2000, tmp_path / "perturbed.npz"], env={"MALLOC_PERTURB_": "165"})
        assert r.returncode == 0, r.stdout + r.stderr
        assert_same(plain, np.load(tmp_path / "perturbed.npz"))


def test_more_threads_than_cores_is_warned_about(tmp_path):
    """`mpisph run` warns on stderr when ranks x numba threads exceed the
    cores the process may use (here one core, two threads), and stays
    silent when they fit (one core, one thread); the run succeeds either way."""
    import sys
    one_core = min(os.sched_getaffinity(0))
    scene = ROOT / "tests" / "channel_tiny.toml"
    err = {}
    for threads in (1, 2):
        r = timed_run([sys.executable, "-m", "mpisph", "run", scene, "--out", tmp_path / f"t{threads}",
                       "--stop-after-steps", "3"], 240, f"mpisph run, {threads} thread(s) on one core", cwd=ROOT,
                      env=dict(os.environ, NUMBA_NUM_THREADS=str(threads)),
                      preexec_fn=lambda: os.sched_setaffinity(0, {one_core}))
        assert r.returncode == 0, r.stdout + r.stderr
        err[threads] = r.stderr
    assert "1 rank(s) x 2 numba thread(s) on a node with 1 core(s)" in err[2], err[2]
    assert "warning" not in err[1], err[1]


@pytest.mark.parametrize("n", [2, 4])
def test_a_nan_on_one_rank_stops_every_rank_with_the_last_good_state(tmp_path, n):
    """A velocity made NaN on the last rank after step 40 of the dam break
    (MPISPH_TEST_NAN): the next step's dt reduction carries the verdict to
    every rank, the run exits 1 within seconds (not a hang until
    MPIEXEC_TIMEOUT) naming the particle, ``run.json`` says failed and the
    last good state (the guard's check before the NaN) is written."""
    import h5py
    import json as js
    t0 = time.time()
    r = mpirun(n, ["-m", "mpisph", "run", CASES / "dam_break.toml", "--out", tmp_path / "run"], timeout=120,
               env={"MPISPH_TEST_NAN": f"40:{n - 1}"})
    took = time.time() - t0
    assert r.returncode == 1, r.stdout + r.stderr
    assert "non-finite" in r.stderr and "particle id" in r.stderr, r.stderr
    assert js.loads((tmp_path / "run" / "run.json").read_text())["status"] == "failed"
    with h5py.File(tmp_path / "run" / "blowup_last_good.h5", "r") as h:
        assert h.attrs["complete"] == 1 and 30 <= h.attrs["step"] <= 40
        vx = h["particles/vx"][:]
        assert np.all(np.isfinite(vx)) and len(vx) == len(h["particles/id"][:]) > 1000
    assert took < 60


@pytest.mark.parametrize("n", [3, 4])
def test_periodic_reach_on_three_and_four_ranks_equals_one_rank(tmp_path, n):
    """The periodic halo's branch for more than two slabs (each face's
    neighbour another rank, the wrap between the first and the last): the
    same state as on one rank, with rebalancing."""
    one = state(tmp_path, 1, CASES / "periodic_channel_small.toml", 200)
    many = state(tmp_path, n, CASES / "periodic_channel_small.toml", 200, "rebalance_every=10", tag=f"_{n}")
    assert many["n_owned"][-1].min() > 0
    assert_same(one, many)


@pytest.mark.parametrize("effect", ["density_filter", "hydrostatic_reinit", "initial_damping"])
def test_regularisation_and_damping_two_ranks_equal_one_rank(tmp_path, effect):
    """The density filter and the hydrostatic re-initialisation act on whole
    cell columns of owned particles (at the builds the stepper forces for
    them), the initial damping on each particle: the same state on 2 ranks
    as on 1, bitwise, with rebalancing; and each changed the state."""
    opts = (f"add_effect={effect}", "density_filter.period_steps=20", "hydrostatic_reinit.period_steps=50")
    one = state(tmp_path, 1, CASES / "dam_break.toml", 300, *DAM, *opts, tag=effect)
    two = state(tmp_path, 2, CASES / "dam_break.toml", 300, *DAM, "rebalance_every=20", *opts, tag=effect + "2")
    assert_same(one, two)
    plain = state(tmp_path, 1, CASES / "dam_break.toml", 300, *DAM, tag="plain")
    assert not np.array_equal(one["rho"], plain["rho"])


def test_symplectic_two_ranks_equal_one_rank(tmp_path):
    """time.integrator = "symplectic" (two evaluations a step, the second
    at the half step's halo): the dam break on 2 ranks, with rebalancing,
    is the 1-rank run bitwise, and not the RK3 run."""
    opts = (*DAM, "time.integrator=symplectic")
    one = state(tmp_path, 1, CASES / "dam_break.toml", 300, *opts, tag="sym")
    two = state(tmp_path, 2, CASES / "dam_break.toml", 300, *opts, "rebalance_every=20", tag="sym2")
    assert_same(one, two)
    rk3 = state(tmp_path, 1, CASES / "dam_break.toml", 300, *DAM, tag="rk3")
    assert not np.array_equal(one["x"], rk3["x"])
