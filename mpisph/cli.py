"""Command line: ``mpisph run | check | design | calibrate | warmup | --version``.

Launch in parallel with ``mpisph run --ranks N SCENE`` on one machine, or
``mpiexec -n N python -m mpi4py -m mpisph run SCENE`` under a cluster's
launcher (``-m mpi4py`` makes an uncaught error on one rank abort every
rank; the driver also aborts all ranks itself when one fails).

Exit codes: 0 success (also a run stopped by --stop-after-steps, with a
checkpoint), 2 bad input (scene, options, output folder, restart folder),
1 a failure during the run, 143 stopped by SIGTERM or SIGINT after writing a
checkpoint (go on with ``--restart``).
"""
import argparse
import os
import shutil
import sys
import time

from . import __version__
from .launch import warn_crowding
from .scene import SceneError, load


def _parser():
    ap = argparse.ArgumentParser(prog="mpisph", description=__doc__.splitlines()[0])
    ap.add_argument("--version", action="version", version=f"mpisph {__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True)
    _run_parser(sub)
    c = sub.add_parser("check", help="print particle count, h, c_s, dt, memory and cost without running")
    c.add_argument("scene")
    sub.add_parser("warmup", help="compile the numba kernels once (serially) into the cache")
    _design_parser(sub)
    _calibrate_parser(sub)
    return ap


def _run_parser(sub):
    r = sub.add_parser("run", help="run a scene")
    r.add_argument("scene", help="scene TOML file (see cases/)")
    r.add_argument("--out", help="run folder (default: the scene's output.folder)")
    r.add_argument("--force", action="store_true", help="replace an existing run folder")
    r.add_argument("--ranks", type=int, metavar="N",
                   help="start N MPI ranks on this machine (MPICH's mpiexec, NUMBA_NUM_THREADS = cores / N) "
                        "and say what was started; under mpiexec or a queue system leave it out")
    r.add_argument("--restart", metavar="RUN_DIR",
                   help="continue the run in RUN_DIR from its newest valid checkpoint (any rank count); "
                        "the scene may change only time.end_s, [output] and [checkpoint]")
    r.add_argument("--checkpoint-every", type=float, metavar="S",
                   help="simulated seconds between checkpoints (overrides checkpoint.interval_s)")
    r.add_argument("--checkpoint-wall", type=float, metavar="S",
                   help="wall-clock seconds between checkpoints (overrides checkpoint.wall_interval_s)")
    r.add_argument("--checkpoint-steps", type=int, metavar="N", help="also a checkpoint every N steps")
    r.add_argument("--stop-after-steps", type=int, metavar="N",
                   help="stop after N steps with a checkpoint (to split a run into jobs; go on with --restart)")


def _design_parser(sub):
    ap = sub.add_parser("design", help="SPH settings (dx, kernel, the bed's n) and cost for a channel's q, n and "
                                       "slope, and a ready scene")
    ap.add_argument("--discharge", type=float, required=True, metavar="Q", help="unit discharge q (m^2/s)")
    ap.add_argument("--manning", type=float, required=True, metavar="N", help="Manning n of the channel (s/m^(1/3))")
    ap.add_argument("--slope", type=float, required=True, metavar="S0", help="bed slope (m/m)")
    ap.add_argument("--tolerance", type=float, default=3.0, metavar="PCT",
                   help="the error in n you accept, in per cent: design picks the cheapest dx and kernel the "
                        "fed-channel ladder measured within it (default 3, mpisph.design.DEFAULT_TOLERANCE_PCT)")
    ap.add_argument("--alpha", type=float, help="artificial viscosity alpha (default 0.01, where the fed "
                   "channels were validated)")
    ap.add_argument("--dx", type=float, help="particle size (m) (default: from the ladder for --tolerance)")
    ap.add_argument("--lengths", type=float, nargs="+", default=[400.0, 1500.0], metavar="L",
                   help="channel lengths to cost (m)")
    ap.add_argument("--write-scene", metavar="FILE", help="also write a ready scene file")
    ap.add_argument("--scene-kind", choices=("periodic", "channel"), default="periodic",
                   help="the scene to write: a periodic reach (default) or a channel with inflow and outflow")
    ap.add_argument("--scene-length", type=float, metavar="L", help="length of the written scene (m)")
    ap.add_argument("--model", choices=("manning", "paper"), default="manning",
                   help="the bed of the written scene: the Manning bed at the target's n (default; "
                        "mpisph.effects.manning), or the paper's E17 friction wall at the printed C_rough")
    ap.add_argument("--inflow-depth-ratio", type=float, default=0.82, metavar="R",
                   help="a channel scene is fed at R times the normal depth (default 0.82, as the fed channels "
                        "were: the channel finds its own depth)")
    ap.add_argument("--scene-end", type=float, metavar="S", help="simulated time of the written scene (s)")
    ap.add_argument("--inflow-profile", metavar="REACH_RUN",
                   help="feed a channel scene with the velocity profile of this periodic reach's run "
                        "(its last snapshots, layers of dx), scaled to carry q, instead of a uniform one")
    ap.add_argument("--reinit-every", type=float, default=0.0, metavar="S",
                   help="add the hydrostatic re-initialisation (literal surface) every S seconds of simulated "
                        "time to the written scene (default 0: none; docs/log/channels.md measured 2 s)")
    ap.add_argument("--kernel", choices=("gaussian", "wendland_c2"),
                   help="smoothing kernel (default: the ladder's choice; with --dx, gaussian, the paper's)")
    ap.add_argument("--h-over-dx", type=float, metavar="R",
                   help="smoothing length h / dx (default: the ladder rung's; 1.5 Gaussian, 2 Wendland C2)")
    ap.add_argument("--verbose", action="store_true",
                   help="also print the calibration chain with its equation numbers (docs/method.md)")
    ap.add_argument("--outflow-buffer", type=float, metavar="M",
                   help="length of a channel scene's outlet buffer (m; effects.outflow; 0: none; default: "
                        "mpisph.design.OUTFLOW_BUFFER_SUPPORTS kernel supports)")


def _calibrate_parser(sub):
    k = sub.add_parser("calibrate", help="adjust the bed's coefficient (the Manning bed's n_in, or the paper "
                                         "wall's C_rough) until short periodic reaches flow at the target n")
    k.add_argument("--manning", type=float, required=True, metavar="N", help="target Manning n")
    k.add_argument("--slope", type=float, required=True, metavar="S0", help="bed slope (m/m)")
    k.add_argument("--dx", type=float, required=True, help="particle size (m)")
    k.add_argument("--alpha", type=float, default=0.01, help="artificial viscosity alpha (default 0.01)")
    g = k.add_mutually_exclusive_group(required=True)
    g.add_argument("--discharge", type=float, metavar="Q", help="unit discharge q (m^2/s): depth = normal depth")
    g.add_argument("--depth", type=float, metavar="H", help="depth of the reach (m)")
    k.add_argument("--tol", type=float, default=0.02, help="relative tolerance on n (default 0.02)")
    k.add_argument("--max-iter", type=int, default=8, help="most reach runs (default 8)")
    k.add_argument("--length", type=float, help="reach length (m; default max(10 m, 4 H))")
    k.add_argument("--end-s", type=float, help="simulated time of each run (default 4 V / (2 g S0))")
    k.add_argument("--start", type=float, metavar="C",
                   help="first coefficient: C_rough (paper; default the calibrated model's band balance, E31 "
                        "where it gives none) or n_in (manning; default the target n)")
    k.add_argument("--model", choices=("manning", "paper"), default="manning",
                   help="the bed: the Manning bed (default; its coefficient is an n) or the paper's E17 (C_rough)")
    k.add_argument("--out", default="runs/calibrate", help="folder for the runs (default runs/calibrate)")
    k.add_argument("--write-scene", metavar="FILE", help="write the calibrated periodic reach scene here")


def _fail(msg, code=2):
    # under mpiexec every rank reaches the same verdict; rank 0 says it
    if os.environ.get("PMI_RANK", os.environ.get("OMPI_COMM_WORLD_RANK", "0")) == "0":
        sys.stderr.write(f"mpisph: error: {msg}\n")
    return code


def main(argv=None):
    args = _parser().parse_args(argv)
    if args.cmd == "warmup":
        return warmup()
    if args.cmd == "design":
        return design(args)
    if args.cmd == "calibrate":
        return calibrate(args)
    try:
        scene = load(args.scene)
    except SceneError as exc:
        return _fail(str(exc))
    if args.cmd == "check":
        return check(scene)
    if args.ranks is not None:
        return start_ranks(args.ranks, argv)
    return run(scene, args)


def start_ranks(ranks, argv):
    """``mpisph run --ranks N``: this command again, without ``--ranks``, under
    MPICH's launcher (:func:`mpisph.launch.launch_command`)."""
    from .launch import in_mpi_job, launch_command, without_ranks
    if ranks < 1:
        return _fail(f"--ranks must be >= 1 (got {ranks})")
    if in_mpi_job():
        return _fail("--ranks starts its own MPI job: under mpiexec (or a queue system's launcher) leave it out")
    cmd, env = launch_command(ranks, without_ranks(sys.argv[1:] if argv is None else [str(a) for a in argv]))
    exe = shutil.which(cmd[0])
    if exe is None:
        return _fail(f"no MPI launcher found ({cmd[0]}): run `bash .ci/setup`, which installs MPICH and writes "
                     f".venv/bin/mpiexec", 1)
    sys.stderr.write(f"[mpisph] starting: NUMBA_NUM_THREADS={env['NUMBA_NUM_THREADS']} {' '.join(cmd)}\n")
    sys.stderr.flush()
    os.execve(exe, cmd, env)


def _duration(seconds):
    """Seconds as a readable duration (s, min, h or days)."""
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def check(scene):
    from .cost import FED_RATES_MEASURED, PAIR_FLOAT_SPEEDUP, RATES_MEASURED, estimate
    e = estimate(scene)
    print(f"scene            {scene.name} ({scene.path})")
    print(f"effects          {', '.join(scene.effects)}")
    full = " (the channel full, at the inflow depth)" if "inflow" in scene.effects else ""
    print(f"fluid particles  {e['n_fluid']}{full}")
    print(f"wall particles   {e['n_wall']}")
    print(f"dx, h            {e['dx']:.4g} m, {e['h']:.4g} m (h/dx = {scene.particles.h_over_dx}, {scene.particles.kernel})")
    if scene.particles.pair_float != "float64":
        print(f"pair arithmetic  {scene.particles.pair_float} (beyond the paper; priced at its measured "
              f"{PAIR_FLOAT_SPEEDUP[scene.particles.pair_float]:g}x float64's rate)")
    print(f"sound speed      {e['c_s']:.4g} m/s")
    print(f"first dt         {e['dt']:.3e} s (Courant), about {e['steps']} steps to {scene.time.end_s} s")
    print(f"memory           about {e['memory_mb']:.1f} MB")
    how = (f"a channel filling from empty, then full: the fed-channel ladder's rates, {FED_RATES_MEASURED}"
           if e["model"].startswith("fed") else
           f"{e['rate_1core'] / 1e6:.3g} M particle-steps/s per core, measured {RATES_MEASURED}")
    print(f"cost             {e['particle_steps']:.3e} particle-steps, about {_duration(e['est_seconds_1core'])} on "
          f"one core, {_duration(e['est_seconds_2ranks'])} on 2 ranks ({how})")
    return 0


def design(args):
    from . import design as des
    try:
        return des.command(args)
    except des.DesignError as exc:
        return _fail(str(exc))
    except RuntimeError as exc:
        return _fail(str(exc), 1)


def calibrate(args):
    from decomposition.comm import abort_on_error, world
    from .calibrate import calibrate as iterate
    checks = [("manning", args.manning), ("slope", args.slope), ("dx", args.dx), ("tol", args.tol),
              ("discharge" if args.discharge is not None else "depth",
               args.discharge if args.discharge is not None else args.depth)]
    for name, v in checks:
        if not v > 0:
            return _fail(f"--{name.replace('_', '-')} must be > 0 (got {v})")
    if args.alpha < 0:
        return _fail(f"--alpha must be >= 0 (got {args.alpha})")
    if args.max_iter < 1:
        return _fail(f"--max-iter must be >= 1 (got {args.max_iter})")
    comm = world()

    def go():
        r = iterate(args.manning, args.slope, args.dx, args.alpha, q=args.discharge, depth=args.depth, tol=args.tol,
                    max_iter=args.max_iter, length=args.length, end_s=args.end_s, out=args.out, comm=comm,
                    c0=args.start, model=args.model)
        if comm.rank == 0 and args.write_scene:
            if r["converged"]:
                from pathlib import Path
                Path(args.write_scene).write_text(r["scene_text"])
                print(f"[calibrate] scene written: {args.write_scene}")
            else:
                print(f"[calibrate] not converged: {args.write_scene} not written (runs and "
                      f"calibration.json are under {args.out})")
        return 0 if r["converged"] else 1

    return abort_on_error(go, comm=comm)


def run(scene, args):
    from decomposition.comm import abort_on_error, world

    comm = world()
    abort_on_error(ensure_warm, comm, comm=comm)
    err = _run_options_error(args)
    folder, ck_path = (None, None) if err else _run_folder(comm, scene, args)
    if err or folder is None:
        return (_fail(err) if err else 2) if comm.rank == 0 else 2
    return abort_on_error(lambda: _run_in(comm, scene, args, folder, ck_path), comm=comm)


def ensure_warm(comm):
    """Every rank loads the kernels from numba's cache, none compiles them:
    when the cache folder of these sources has not been warmed
    (:func:`mpisph.jit.is_warm`), rank 0 runs ``mpisph warmup`` in a
    subprocess while the others wait.  A kernel compiled in a process gives
    other last bits than the same kernel loaded from the cache, so a run
    whose ranks mixed the two would not repeat bitwise (docs/log/testing.md)."""
    import subprocess
    from .jit import NOJIT, is_warm
    if NOJIT:
        return
    if comm.rank == 0 and not is_warm():
        sys.stderr.write("[mpisph] compiling the numba kernels into the cache first (mpisph warmup; once "
                         "for these sources)\n")
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        for k in [k for k in env if k.startswith(("PMI_", "PMIX_", "OMPI_", "HYDRA_", "MPIR_"))]:
            del env[k]                                  # a plain process, not a rank of this job
        subprocess.run([sys.executable, "-m", "mpisph", "warmup"], env=env, check=True,
                       stdout=subprocess.DEVNULL)
    comm.Barrier()


def _run_options_error(args):
    """The first bad setting of `mpisph run`'s own options, or None."""
    from decomposition.comm import wait_setting
    from decomposition.slabs import DecompositionError
    from .simulation import rebalance_setting
    try:
        wait_setting()                 # the same environment on every rank, so the same verdict
        rebalance_setting()
    except (DecompositionError, ValueError) as exc:
        return str(exc)
    for name in ("checkpoint_every", "checkpoint_wall", "checkpoint_steps", "stop_after_steps"):
        v = getattr(args, name)
        if v is not None and not v >= (1 if name in ("checkpoint_steps", "stop_after_steps") else 0):
            return f"--{name.replace('_', '-')} must be >= {1 if 'steps' in name else 0} (got {v})"
    return None


def _run_folder(comm, scene, args):
    """(folder, checkpoint to restart from or None), decided on rank 0 and
    broadcast; (None, None) on every rank after rank 0 printed why not."""
    from . import checkpoint, output
    restart = args.restart
    folder = restart or args.out or scene.output.folder
    err, ck_path = None, None
    if comm.rank == 0:
        try:
            if restart:
                if args.out and args.out != restart:
                    raise output.OutputError("--restart continues in its own folder; leave out --out")
                ck_path = checkpoint.find(restart, scene)
            else:
                output.prepare_folder(folder, args.force)
        except (output.OutputError, checkpoint.CheckpointError) as exc:
            err = str(exc)
    err, ck_path = comm.bcast((err, ck_path), root=0)
    if err:
        if comm.rank == 0:
            _fail(err)
        return None, None
    return folder, ck_path


def _run_in(comm, scene, args, folder, ck_path):
    """Build the simulation (from ck_path if given), run it, write the marker."""
    from decomposition.comm import SlabDecomposition
    from decomposition.slabs import DecompositionError
    from . import output
    from .guard import BlowUp
    from .simulation import Simulation
    try:
        sim = Simulation(scene, SlabDecomposition.factory(comm), folder)
    except DecompositionError as exc:       # the same verdict on every rank
        return _fail(f"{scene.path}: domain {scene.domain.x_min_m} to {scene.domain.x_max_m} m: {exc}")
    _configure_run(sim, args)
    meta = sim.restore(ck_path) if ck_path else None
    n_fluid = int(sim.decomp.sum([float(sim.fluid.n_owned)])[0])    # now: a restart's, not the scene's start
    if comm.rank == 0:
        _announce_run(comm, scene, sim, folder, ck_path, meta, n_fluid)
    warn_crowding(comm)
    try:
        last = sim.run()
    except BlowUp as exc:
        # every rank is here (the guard's verdict is collective): no abort needed
        if comm.rank == 0:
            output.write_marker(folder, "failed", scene=scene.path, error=str(exc))
            sys.stderr.write(f"mpisph: error: {exc}\n")
            sys.stderr.flush()
        return 1
    except BaseException:
        if comm.rank == 0:
            output.write_marker(folder, "failed", scene=scene.path)
        raise
    if comm.rank == 0:
        _report_run_end(comm, scene, sim, folder, last)
    return 143 if sim.stopped == "signal" else 0


def _configure_run(sim, args):
    """The command line's checkpoint and stop settings, and the signal handlers."""
    import signal
    if args.checkpoint_every is not None:
        sim.checkpoint_every_s = args.checkpoint_every
    if args.checkpoint_wall is not None:
        sim.checkpoint_every_wall_s = args.checkpoint_wall
    if args.checkpoint_steps:
        sim.checkpoint_every_steps = args.checkpoint_steps
    sim.stop_after_steps = args.stop_after_steps

    def on_signal(signum, frame):
        sim.stop_requested = True        # checkpoint and stop at the end of this step
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, on_signal)


def _announce_run(comm, scene, sim, folder, ck_path, meta, n_fluid):
    """Rank 0: the "running" marker and the first line of the log (``n_fluid``: the fluid particles now)."""
    from . import output
    info = dict(scene=scene.path, ranks=comm.size, numba_threads=_threads(), particles=n_fluid)
    if ck_path:
        info.update(restarted_from=str(ck_path), restart_t=meta["t"], restart_step=meta["step"])
    output.write_marker(folder, "running", **info)
    how = f", restarted from {ck_path} (t = {meta['t']:.6g} s, step {meta['step']})" if ck_path else ""
    print(f"[mpisph] {scene.name}: {n_fluid} fluid + {sim.walls_global.n} wall particles, "
          f"{comm.size} rank(s) x {_threads()} thread(s), effects: {', '.join(scene.effects)}{how}",
          flush=True)


def _report_run_end(comm, scene, sim, folder, last):
    """Rank 0: the marker of a run that ended without error, stopped or complete."""
    from . import output
    st = sim.stepper
    # this call's cost (a restart's segment), with rank 0's phases
    cost = dict(wall_seconds=sim.wall_seconds, timers=sim.timers,
                particle_steps_per_second=sim.particle_steps / max(sim.wall_seconds, 1e-9))
    if sim.stopped:
        output.write_marker(folder, "interrupted" if sim.stopped == "signal" else "stopped",
                            scene=scene.path, t=st.t, step=st.step_count, checkpoint=str(sim.last_checkpoint), **cost)
        print(f"[mpisph] stopped at t = {st.t:.6g} s, step {st.step_count}; "
              f"continue with: mpisph run {scene.path} --restart {folder}", flush=True)
        return
    output.write_marker(folder, "complete", scene=scene.path, ranks=comm.size, numba_threads=_threads(),
                        particles=sim.n_global, steps=st.step_count, t_end=st.t, final=last, **cost)


def _threads():
    import numba
    return numba.get_num_threads()


def warmup():
    """Run a tiny scene so every kernel is compiled into numba's cache."""
    from .scene import from_dict
    from .simulation import Simulation
    from decomposition.comm import SlabDecomposition, world
    from .effects import EFFECTS
    t0 = time.perf_counter()
    paper = [e for e in EFFECTS if e != "manning_friction"]         # one bed model at a time
    manning = [e for e in EFFECTS if e != "friction"]
    combos = [(kernel, effects, pair_float, "rk3") for kernel in ("gaussian", "wendland_c2")
              for effects in (paper, manning) for pair_float in ("float64", "float32")]
    # the pair loops a scene without the fused pressure + viscosity loop runs, and the other integrator
    unfused = [e for e in paper if e != "artificial_viscosity"]
    combos += [(kernel, unfused, "float64", "rk3") for kernel in ("gaussian", "wendland_c2")]
    combos += [("gaussian", manning, "float64", "symplectic"), ("gaussian", manning, "float32", "symplectic")]
    for kernel, effects, pair_float, integrator in combos:
        scene = from_dict({
            "effects": effects,
            "domain": {"x_min_m": -0.1, "x_max_m": 1.1, "y_min_m": -0.1, "y_max_m": 1.0},
            "particles": {"dx_m": 0.1, "kernel": kernel, "pair_float": pair_float},
            "physics": {"max_speed_m_s": 2.5},          # the default inflow (q = 1 through 0.5 m) runs at 2 m/s
            "walls": {"segments": [[0.0, 0.0, 1.0, 0.0]], "dxc_m": 0.04, "manning_n": 0.02},
            "fluid": [{"x_min_m": 0.0, "x_max_m": 1.0, "y_min_m": 0.05, "y_max_m": 0.45, "vx_m_s": 1.0}],
            "time": {"end_s": 0.001, "integrator": integrator},
        }, "<warmup>")
        comm = world()
        sim = Simulation(scene, SlabDecomposition.factory(comm), None, log=None)
        sim.run(max_steps=2, write=False)
    import numpy as np
    from .kernels.sample import kernel_sums           # probes and gauges (outputs: not in the run above)
    z = np.zeros(1)
    kernel_sums(z, z, z, z, z, np.zeros((3, 1)), 1.0, 0, 3.0, np.zeros((1, 4)))
    from .effects.outflow import hold_buffer, zone_speeds     # the outlet's buffer and stage
    hold_buffer(1, 0.0, 1.0, 0.5, z, z, z, z, z, z, z, 1000.0, 9.81, 1.0e5, 7.0)
    zone_speeds(1, 0.0, 1.0, z, z)
    from .jit import mark_warm
    mark_warm()
    print(f"[mpisph] numba kernels compiled and cached in {time.perf_counter() - t0:.1f} s")
    return 0
