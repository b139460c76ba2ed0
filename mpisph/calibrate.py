"""``mpisph calibrate``: the C_rough that gives a target Manning n, found by
short periodic-reach runs.

E31 alone does not recover the paper's own C_rough (docs/log/calibrate.md,
"E31's first guess against the paper's own C_rough"), so this iterates: run
a periodic reach at the target depth with a trial C_rough, measure its
uniform flow (mpisph.analysis: the last quarter of the run must be steady),
take n_sim = H^(2/3) S0^(1/2) / V (E8), and update C_rough, until
|n_sim / n_target - 1| <= tol.  The start is the calibrated model's own
relation (mpisph.calibration.c_rough_balance; E31 where it gives none).  The
steps of the first two runs keep the run's measured band deficit V - v_b
(mpisph.calibration.balance_step: the E17 friction on the band balances the
pull, E7); from the third run on, a least-squares line of log n on log C
through all runs (a small reach measures n only to a few per cent, and n may
saturate as C_rough grows: docs/log/calibrate.md, "Why a line through all runs").

Every rank runs the loop (launch it under mpiexec like ``run``): each reach
is a collective simulation; rank 0 analyses the profiles and broadcasts.
"""
import json
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from . import calibration as cal
from . import design as des


def reach_design(n, slope, dx, alpha, q=None, depth=None):
    """The design dict of the trial reaches: the target depth (given, or the
    normal depth of q) and its Manning velocity."""
    if depth is None:
        depth = float(cal.normal_depth(q, n, slope))
    v = float(cal.manning_n(depth, 1.0, slope) / n)
    d = cal.design(depth * v, n, slope, alpha=alpha, dx=dx)
    return d


def jitter(sim, amplitude, seed=0):
    """Move the owned particles by offsets uniform in [-amplitude, amplitude]
    per axis, drawn for every global id (the same offsets on any rank count),
    and have the next step rebuild the halo and lists."""
    f, n = sim.fluid, sim.fluid.n_owned
    offsets = np.random.default_rng(seed).uniform(-amplitude, amplitude, (sim.n_global, 2))
    ids = f.id[:n].astype(np.int64)
    f.x[:n] += offsets[ids, 0]
    f.y[:n] += offsets[ids, 1]
    sim.stepper.force_rebuild()


def start_from(sim, water):
    """Replace the simulation's particles by ``water`` (x, y, vx, vy, rho,
    mass arrays, the same on every rank; ids, if not given, in order): each
    rank keeps what its slab owns, and the next step rebuilds the halo and lists."""
    if "id" not in water:
        water = dict(water, id=np.arange(len(water["x"]), dtype=np.int64))
    mine = sim.decomp.owns(water["x"])
    sim.fluid.set_owned({k: v[mine] for k, v in water.items()})
    sim.n_global = len(water["x"])
    sim.stepper.force_rebuild()


def run_reach(scene_text, folder, comm, log, extensions=3, prepare=None):
    """Run a trial reach and analyse it (rank 0); while it is not yet steady,
    run on by half the planned time, at most ``extensions`` times.
    ``prepare(sim)``, when given, acts on the simulation before its first step.
    Returns (wall seconds, analysis dict or None, error or None)."""
    from decomposition.comm import SlabDecomposition
    from . import output
    from .scene import from_dict
    from .simulation import Simulation
    from .launch import warn_crowding
    scene = from_dict(tomllib.loads(scene_text), str(folder / "scene.toml"))
    warn_crowding(comm)
    if comm.rank == 0:
        output.prepare_folder(folder, True)
        (folder / "scene.toml").write_text(scene_text)
        output.write_marker(folder, "running", scene=str(folder / "scene.toml"), ranks=comm.size)
    comm.Barrier()
    sim = Simulation(scene, SlabDecomposition.factory(comm), folder, log=log)
    if prepare is not None:
        prepare(sim)
    t0 = time.perf_counter()
    t_end = scene.time.end_s
    for ext in range(extensions + 1):
        sim.run(t_end=t_end)
        res, err = None, None
        if comm.rank == 0:
            from .analysis import AnalysisError, analyse
            try:
                res = analyse(folder / "profiles.h5")
            except AnalysisError as exc:
                err = str(exc)
        res, err = comm.bcast((res, err), root=0)
        if res is not None or "not steady" not in (err or "") or ext == extensions:
            break
        t_end += 0.5 * scene.time.end_s
    wall = time.perf_counter() - t0
    if comm.rank == 0:
        output.write_marker(folder, "complete", scene=str(folder / "scene.toml"), ranks=comm.size,
                            wall_seconds=wall, steps=sim.stepper.step_count, t_end=sim.stepper.t)
    return wall, res, err


def next_c_rough(c, res, n_target, slope):
    """The step of the first runs: keep the band's measured deficit V - v_b
    (mpisph.calibration.balance_step) and ask for the target's velocity at
    the reach's depth; where the band would stop, n ~ C^(1/2) (V ~ C^(-1/2))."""
    depth = res["depth"]
    target_v = float(cal.manning_n(depth, 1.0, slope)) / n_target          # E8 at the reach's depth
    c_new = cal.balance_step(c, res["velocity"], target_v, depth, slope)
    if not c_new > 0:
        c_new = c * (n_target / res["manning_n"]) ** 2
    return min(max(c_new, 0.25 * c), 4.0 * c)


def fitted_c_rough(ok, n_target, say, d_a):
    """From the third run on: least squares of ln n on ln C over every run so
    far (a reach of a few hundred particles measures n to a few %, and a step
    from the last run alone chases that noise).  None if all runs had one C."""
    lc = np.log([h["c_rough"] for h in ok])
    ln = np.log([h["n"] for h in ok])
    if not np.ptp(lc) > 0:
        return None
    p, a0 = np.polyfit(lc, ln, 1)
    if p < 0.1:
        scatter = float(np.std(ln - (a0 + p * lc)))
        say(f"[calibrate] n hardly depends on C_rough here (ln n ~ {p:.2f} ln C, scatter "
            f"{100 * scatter:.1f} %): the target may be out of reach at D_a = {d_a:.3g}")
    p = min(max(p, 0.1), 2.0)
    c_fit = math.exp((math.log(n_target) - a0) / p)
    return min(max(c_fit, 0.25 * min(h["c_rough"] for h in ok)), 4.0 * max(h["c_rough"] for h in ok))


def calibrate(n_target, slope, dx, alpha=0.01, q=None, depth=None, tol=0.02, max_iter=8, length=None,
              end_s=None, out="runs/calibrate", comm=None, log=sys.stdout, c0=None, model="paper"):
    """Iterate periodic reaches; returns dict(c_rough, n, iterations=[...], converged, scene_text).

    ``model`` "manning": the Manning bed (mpisph.effects.manning), whose
    coefficient is its own n: it starts at the design's (the target's) and
    steps by n_target / n_sim, the ratio its stress scales n by; ``c_rough``
    in the result and the iterations is then that n."""
    if model == "manning":
        return calibrate_manning(n_target, slope, dx, alpha, q, depth, tol, max_iter, length, end_s, out, comm,
                                 log, c0)
    from decomposition.comm import world
    comm = comm or world()
    out = Path(out)
    d = reach_design(n_target, slope, dx, alpha, q=q, depth=depth)
    c = d["c_rough"] if c0 is None else c0
    if not c > 0:
        raise ValueError(f"neither the band balance nor E31 gives a positive C_rough here (got {c}); "
                         f"pass a start value")
    say = _say(comm, log)
    say(f"[calibrate] target n = {n_target:g} at H = {d['depth']:.4g} m, S0 = {slope:g}, dx = {dx:g} m, "
        f"alpha = {d['alpha']:g}; start C_rough = {c:.5g} "
        f"({'given' if c0 is not None else d['c_rough_from']}; E31 gives {d['c_rough_e31']:.5g})")

    def next_c(c, res, history):
        ok = [h for h in history if h["n"] == h["n"]]
        c_fit = fitted_c_rough(ok, n_target, say, dx / d["depth"]) if len(ok) >= 3 else None
        return c_fit if c_fit is not None else next_c_rough(c, res, n_target, slope)

    history = _iterate(d, c, "c_rough", "paper", next_c, n_target, tol, max_iter, length, end_s, out, comm, say)
    return _result(d, history, "paper", n_target, slope, dx, tol, length, end_s, out, comm, say,
                   dict(e31_c_rough=d["c_rough_e31"], balance_c_rough=d["c_rough_balance"]),
                   f"(the start was {history[0]['c_rough']:.5g}; E31 gives {d['c_rough_e31']:.5g})")


def _say(comm, log):
    """A line to the log, on rank 0 only."""
    return (lambda s: (log.write(s + "\n"), log.flush())) if (comm.rank == 0 and log) else (lambda s: None)


COEFFICIENT = {"paper": ("c_rough", "C_rough"), "manning": ("manning_in", "n_in")}   # design key, printed name


def _iterate(d, c, key, bed, next_c, n_target, tol, max_iter, length, end_s, out, comm, say):
    """Reaches from coefficient ``c`` (the design's ``key``) until n is within
    ``tol`` of the target, at most ``max_iter``; ``next_c(c, res, history)``
    gives the next coefficient.  Returns the runs (``c_rough`` holds the
    coefficient, whichever it is)."""
    name = COEFFICIENT[bed][1]
    history = []
    for it in range(1, max_iter + 1):
        text = des.scene_text(dict(d, **{key: c}), "periodic", length, name=f"calibrate_{it}", end_s=end_s,
                              bed_model=bed)
        folder = out / f"iter{it}"
        wall, res, err = run_reach(text, folder, comm, None)
        if err:
            say(f"[calibrate] iteration {it}: {name} = {c:.5g}: {err}")
            history.append(dict(iteration=it, c_rough=c, n=math.nan, wall_s=wall, error=err))
            break
        n_sim = res["manning_n"]
        history.append(dict(iteration=it, c_rough=c, n=n_sim, depth=res["depth"], velocity=res["velocity"],
                            wall_s=wall, folder=str(folder)))
        say(f"[calibrate] iteration {it}: {name} = {c:.5g} -> n = {n_sim:.5g} ({100 * (n_sim / n_target - 1):+.2f} %), "
            f"H = {res['depth']:.4g} m, V = {res['velocity']:.4g} m/s, {wall:.0f} s wall")
        if abs(n_sim / n_target - 1) <= tol:
            break
        c = next_c(c, res, history)
    return history


def _result(d, history, bed, n_target, slope, dx, tol, length, end_s, out, comm, say, record, start_note):
    """The calibration's outcome: printed, written to OUT/calibration.json
    (with ``record``'s entries) and returned."""
    key, name = COEFFICIENT[bed]
    last = history[-1]
    converged = last["n"] == last["n"] and abs(last["n"] / n_target - 1) <= tol
    final = des.scene_text(dict(d, **{key: last["c_rough"]}), "periodic", length, name="calibrated", end_s=end_s,
                           bed_model=bed)
    total = sum(h["wall_s"] for h in history)
    say(f"[calibrate] {'converged' if converged else 'NOT converged'} after {len(history)} runs "
        f"({total:.0f} s wall): {name} = {last['c_rough']:.5g}, n = {last['n']:.5g}"
        + (f" {start_note}" if start_note else ""))
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        (out / "calibration.json").write_text(json.dumps(dict(
            record, target_n=n_target, slope=slope, dx=dx, alpha=d["alpha"], depth=d["depth"],
            converged=converged, iterations=history, wall_s=total), indent=1))
    result = dict(c_rough=last["c_rough"], n=last["n"], converged=converged, iterations=history, scene_text=final,
                e31=d["c_rough_e31"], start=history[0]["c_rough"], wall_s=total)
    return result if bed == "paper" else dict(result, model=bed)


def calibrate_manning(n_target, slope, dx, alpha, q, depth, tol, max_iter, length, end_s, out, comm, log, c0):
    """:func:`calibrate` for the Manning bed: n_in <- n_in n_target / n_sim."""
    from decomposition.comm import world
    comm = comm or world()
    out = Path(out)
    d = reach_design(n_target, slope, dx, alpha, q=q, depth=depth)
    c = d["manning_in"] if c0 is None else c0
    say = _say(comm, log)
    say(f"[calibrate] target n = {n_target:g} at H = {d['depth']:.4g} m, S0 = {slope:g}, dx = {dx:g} m, "
        f"alpha = {d['alpha']:g}; the Manning bed from n_in = {c:.5g}")

    def next_c(c, res, history):
        return c * min(max(n_target / res["manning_n"], 0.5), 2.0)

    history = _iterate(d, c, "manning_in", "manning", next_c, n_target, tol, max_iter, length, end_s, out, comm, say)
    return _result(d, history, "manning", n_target, slope, dx, tol, length, end_s, out, comm, say,
                   dict(model="manning"), "")
