"""What accuracy costs in time: ladders of settings, error against a reference
and cost for each run, the Pareto front and the observed order of convergence.

    .venv/bin/python scripts/bench/accuracy_cost.py [--ladders dam_break still_water options]
                                              [--out docs/accuracy_cost] [--quick]

Ladders (each run is a fresh one-rank, one-thread process, so that its peak
memory is its own):

* ``dam_break``: cases/dam_break.toml at dx = a/10 ... a/40; error = RMS
  relative surge-front error against Martin & Moyce (1952) over their points
  with T <= 3.35 (``err_late``: T >= 2 only); ``err_self``: the RMS relative
  distance of the front from the finest run's front over the same times,
  whose observed order is the method's own (the experiment has friction
  and a gate the method does not, so the error against it levels off);
* ``still_water``: cases/still_water.toml at dx = H/10, H/20, H/30, run 3 s;
  error = mid-depth pressure against rho0 g (eta - z) (relative), and the
  largest spurious speed over sqrt(g H);
* ``options``: at one resolution, what trades accuracy for time: the kernel
  (Gaussian 3h, the paper's, against Wendland C2 2h), h/dx, the pair loops
  scalar (``MPISPH_SIMD=0``, the arithmetic before the vectorised loops:
  sums in sequence, libm's exp) against vectorised, the halo and neighbour
  lists rebuilt before every step (``MPISPH_LIST_REUSE=0``) against kept
  while they hold, and on still water the
  density filter and the hydrostatic re-initialisation with their periods;

* ``integrator``: ``time.integrator = "symplectic"`` (two force evaluations
  a step) at Courant 0.1-0.4: the dam break at a/20, still water at H/20 for
  10 s and the Manning reach of the row below, each against its own smallest
  coefficient and against the references; the RK3 rungs are the ``steps``
  ladder's;
* ``pair_float``: ``particles.pair_float = "float32"`` (the pressure +
  viscosity pair loop in float32) against float64, at the Courant 0.3 that
  ``mpisph design`` writes: the dam break at a/20 and a/40 (the float32
  front against the float64 one, ``err_self``, and both against the
  experiment), still water at H/20 for 10 s, and the reach of the row below
  with the paper's wall and with the Manning bed;
* ``reach``: the periodic uniform-flow reach of scripts/paper/table1.py for the
  Table 1 row C_rough = 0.004, q = 2 m^2/s (H = 0.593 m, n = 0.0213), 8 m
  long, 4 relaxation times, with the calibrated model (Gaussian, h = 1.5 dx)
  and with Wendland C2 at h = 2 dx (the same second moment, support 4 dx
  instead of 4.5 dx), each at dx = 0.1, 0.075, 0.06 m (D_a = 0.17, 0.13,
  0.10) with the paper's alpha = 0.01, and at dx = 0.075 with alpha from
  the similarity criterion E30 (C_alpha D_a / kappa = 1; no alpha >= 0
  meets it at D_a > kappa / 2.5 = 0.16); a complete run of the same scene
  in runs/accuracy_cost_reach/ is analysed again, not re-run; error = |H_sim / H_paper - 1|
  with H_sim the normal depth (E9) of the simulated n at the row's q, and
  n's error recorded.  These runs use 2 ranks x 1 thread (mpiexec), the
  others 1 x 1; the table says which.

Cost = wall seconds of the run loop (start-up and the numba cache load
excluded), particle-steps, peak resident memory of the process (MB, the
Python and numba baseline of about 150 MB included) and ranks x threads
(1 x 1).  Output: OUT.csv, OUT.png (error against wall time, log-log, the
Pareto front of each ladder marked) and a Markdown table on stdout.
"""
import argparse
import csv
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from mpisph.design import H_OVER_DX  # noqa: E402  (the calibrated h/dx)
G = 9.81
A = 0.25          # dam-break column width (cases/dam_break.toml)


# --- the runs -----------------------------------------------------------------

def dam_break_scene(spec):
    from mpisph.scene import load
    sc = load(ROOT / "cases" / "dam_break.toml")
    dx = A / spec["res"]
    sc.particles.dx_m = dx
    sc.particles.kernel = spec.get("kernel", "gaussian")
    sc.particles.h_over_dx = spec.get("h_over_dx", 1.2)
    sc.walls.dxc_m = 0.4 * dx
    sc.time.cfl = spec.get("cfl", sc.time.cfl)
    sc.time.integrator = spec.get("integrator", sc.time.integrator)
    sc.particles.pair_float = spec.get("pair_float", sc.particles.pair_float)
    b = sc.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = dx / 2, A + dx / 2, dx / 2, 2 * A + dx / 2
    return sc


def still_water_scene(spec):
    from mpisph.scene import load
    sc = load(ROOT / "cases" / "still_water.toml")
    dx = 1.0 / spec["res"]
    sc.particles.dx_m = dx
    sc.particles.kernel = spec.get("kernel", "gaussian")
    sc.particles.h_over_dx = spec.get("h_over_dx", 1.2)
    sc.walls.dxc_m = 0.4 * dx
    b = sc.fluid[0]
    b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m = dx / 2, 2.0 - dx / 2, dx / 2, 1.0 + dx / 2
    sc.time.end_s = spec.get("end_s", 3.0)
    sc.time.cfl = spec.get("cfl", sc.time.cfl)
    sc.time.integrator = spec.get("integrator", sc.time.integrator)
    sc.particles.pair_float = spec.get("pair_float", sc.particles.pair_float)
    for name, period in (("density_filter", spec.get("filter")), ("hydrostatic_reinit", spec.get("reinit"))):
        if period:
            sc.effects = list(sc.effects) + [name]
            getattr(sc, name).period_steps = int(period)
    return sc


def measure_dam_break(sim, sc):
    from mpisph import reference
    f = sim.fluid
    t, xf = [0.0], [float(f.x[:f.n_owned].max())]
    while sim.stepper.t < sc.time.end_s * (1 - 1e-12):
        sim.run(t_end=min(sc.time.end_s, sim.stepper.t + 0.004), write=False)
        t.append(sim.stepper.t)
        xf.append(float(f.x[:f.n_owned].max()))
    T, _, _, err = reference.surge_front(np.array(t), np.array(xf), A)
    late = T >= 2.0
    return dict(error=float(np.sqrt(np.mean(err ** 2))), err_late=float(np.sqrt(np.mean(err[late] ** 2))),
                err_max=float(np.abs(err).max()), front_t=t, front_x=xf)


def error_against_finest(rows):
    """``err_self`` of each dam-break dx-ladder run: RMS of (x_f - x_f,finest) /
    x_f,finest at the experiment's times (reference.surge_front's T <= 3.35),
    the finest run's front interpolated; the finest run itself gets none."""
    for name in {r["ladder"] for r in rows if r["ladder"].startswith("steps dam_break")}:
        # the steps ladder: against its own smallest Courant coefficient
        ladder = [r for r in rows if r["ladder"] == name]
        if len(ladder) >= 2:
            _against(ladder, min(ladder, key=lambda r: r["cfl"]))
    for name in {r["ladder"] for r in rows if r["ladder"].startswith("pair_float dam_break")}:
        # the float32 ladder: against its float64 run
        ladder = [r for r in rows if r["ladder"] == name]
        wide = [r for r in ladder if r["pair_float"] == "float64"]
        if len(ladder) >= 2 and wide:
            _against(ladder, wide[0])
    ladder = [r for r in rows if r["ladder"] == "dam_break dx"]
    if len(ladder) >= 2:
        _against(ladder, max(ladder, key=lambda r: r["res"]))


def _against(ladder, finest):
    from mpisph import reference
    T_ref, _, _, _ = reference.surge_front(np.array(finest["front_t"]), np.array(finest["front_x"]), A)
    t_of_T = T_ref / math.sqrt(2 * G / A)               # T = t sqrt(2 g / a)
    x_fine = np.interp(t_of_T, finest["front_t"], finest["front_x"])
    for r in ladder:
        if r is not finest:
            x = np.interp(t_of_T, r["front_t"], r["front_x"])
            r["err_self"] = float(np.sqrt(np.mean(((x - x_fine) / x_fine) ** 2)))


def measure_still_water(sim, sc):
    sim.run(write=False)
    f = sim.fluid
    n = f.n_owned
    x, y, rho = f.x[:n], f.y[:n], f.rho[:n]
    rho0, gamma = sc.particles.rho0_kg_m3, sc.physics.gamma
    p = sc.tait_b * ((rho / rho0) ** gamma - 1)        # E3
    dx = sc.particles.dx_m
    cols = np.floor(x / (2 * dx)).astype(int)
    eta = float(np.median([y[cols == c].max() for c in np.unique(cols)]) + dx / 2)
    mid = (np.abs(y - 0.5 * eta) < dx) & (x > 0.5) & (x < 1.5)
    p_ref = rho0 * G * (eta - y[mid])
    vmax = float(np.hypot(f.vx[:n], f.vy[:n]).max())
    return dict(error=float(abs(p[mid].mean() - p_ref.mean()) / p_ref.mean()),
                v_spurious=vmax / math.sqrt(G * 1.0), depth_m=eta)


REACH_ROW = dict(c_rough=0.004, q_m2s=2.0, depth_m=0.593, manning_n=0.0213)     # Table 1
STEP_LADDER = (0.2, 0.3, 0.4, 0.5)          # Courant coefficients of the steps ladder
SYMPLECTIC_LADDER = (0.1, 0.2, 0.3, 0.4)    # and of the symplectic integrator's (two evaluations a step)
# (kernel, h/dx) of the reach ladders: the calibrated model and Wendland C2 at the h of the same
# second moment (<r^2> = h^2 for the Gaussian, 5/9 h^2 for Wendland C2 in 2-D: 1.5 dx x 3/sqrt(5) = 2.0 dx)
REACH_MODELS = (("gaussian", H_OVER_DX), ("wendland_c2", 2.0))


def reach_scene(spec):
    from mpisph import calibration as cal
    from mpisph.scene import from_dict
    import tomllib
    from mpisph.paper_reach import reach_scene as row_reach_scene
    row = dict(REACH_ROW, alpha=spec["alpha"] if spec["alpha"] != "E30" else
               cal.alpha_for_similarity(spec["dx"] / REACH_ROW["depth_m"]))
    spec["alpha_used"] = row["alpha"]
    text = row_reach_scene(row, spec["dx"], spec["h_over_dx"], 8.0, 4.0, "accuracy_cost_reach",
                           kernel=spec["kernel"], bed_model=spec.get("bed_model", "paper"))
    settings = ([f"time.cfl={spec['cfl']}"] if "cfl" in spec else []) + (
        [f'time.integrator="{spec["integrator"]}"'] if "integrator" in spec else []) + (
        [f'particles.pair_float="{spec["pair_float"]}"'] if "pair_float" in spec else [])
    if settings:
        from mpisph.scene import with_settings
        text = with_settings(text, settings, "accuracy_cost.py")
    spec["scene_text"] = text
    return from_dict(tomllib.loads(text), "accuracy_cost_reach.toml")


def measure_reach(sim, sc, spec):
    """Runs through mpisph.calibrate.run_reach (its own Simulation, so that
    it runs on while the reach is unsteady); ``sim`` is not used.  A run
    folder that already holds a complete run of the same scene is analysed
    again, not re-run (its wall time from run.json): the reach runs take
    minutes to tens of minutes each."""
    from decomposition.comm import world
    from mpisph import calibration as cal
    from mpisph.analysis import analyse
    from mpisph.calibrate import run_reach
    from mpisph.geometry import fluid_blocks
    comm = world()
    folder = ROOT / "runs" / "accuracy_cost_reach" / spec["label"].replace(" ", "_").replace("=", "")
    text = spec.pop("scene_text")
    info = json.loads((folder / "run.json").read_text()) if (folder / "run.json").exists() else {}
    if (info.get("status") == "complete" and (folder / "scene.toml").exists()
            and (folder / "scene.toml").read_text() == text):
        wall, res, err = float(info["wall_seconds"]), analyse(folder / "profiles.h5"), None
        spec["reused"] = True
    else:
        wall, res, err = run_reach(text, folder, comm, None)
    if res is None:
        raise RuntimeError(f"reach {spec['label']}: {err}")
    # steps from run.json (written by rank 0, which alone reports)
    steps = int(json.loads((folder / "run.json").read_text()).get("steps", 0)) if comm.rank == 0 else 0
    ph = sc.physics
    n = len(fluid_blocks(sc.fluid, sc.particles.dx_m, sc.particles.rho0_kg_m3, sc.tait_b, ph.gamma,
                         ph.gravity_m_s2)["x"])
    h_sim = float(cal.normal_depth(REACH_ROW["q_m2s"], res["manning_n"], 0.01))
    return dict(error=abs(h_sim / REACH_ROW["depth_m"] - 1), H_sim=h_sim, n_sim=res["manning_n"],
                H_reach=res["depth"], V_sim=res["velocity"],
                n_err=res["manning_n"] / REACH_ROW["manning_n"] - 1, d_a=spec["dx"] / REACH_ROW["depth_m"],
                wall_in_reach_s=wall, steps=steps, particles=n)


SCENES = {"dam_break": (dam_break_scene, measure_dam_break), "still_water": (still_water_scene, measure_still_water),
          "reach": (reach_scene, measure_reach)}


def run_one(spec):
    """One run in this process; returns the spec with error and cost added."""
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    build, measure = SCENES[spec["case"]]
    sc = build(spec)
    comm = world()
    if spec["case"] == "reach":
        # run_reach builds its own Simulation (and runs on while unsteady): its
        # run loop's time, steps and particle count come back with the errors
        out = measure(None, sc, spec)
        wall = out.pop("wall_in_reach_s")
    else:
        sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
        steps = [0]
        sim.stepper.end_hooks.append(lambda st: steps.__setitem__(0, steps[0] + 1))
        t0 = time.perf_counter()
        out = measure(sim, sc)
        wall = time.perf_counter() - t0
        out.update(steps=steps[0], particles=sim.n_global)
    import numba
    return dict(spec, **out, particle_steps=out["particles"] * out["steps"], wall_s=wall,
                peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, ranks=comm.size,
                threads=numba.get_num_threads())


def ladders(names, quick):
    runs = []
    if "dam_break" in names:
        for res in ((10, 15, 20, 25) if quick else (10, 15, 20, 30, 40)):
            runs.append(dict(ladder="dam_break dx", case="dam_break", res=res, label=f"dx = a/{res}"))
    if "still_water" in names:
        for res in ((10, 20) if quick else (10, 20, 30)):
            runs.append(dict(ladder="still_water dx", case="still_water", res=res, label=f"dx = H/{res}"))
    if "options" in names:
        r = 20
        for kernel, hdx in (("gaussian", 1.0), ("gaussian", 1.2), ("gaussian", 1.5),
                            ("wendland_c2", 1.2), ("wendland_c2", 1.5), ("wendland_c2", 2.0)):
            runs.append(dict(ladder="dam_break options", case="dam_break", res=r, kernel=kernel, h_over_dx=hdx,
                             label=f"a/{r} {kernel} h = {hdx} dx"))
        runs.append(dict(ladder="dam_break options", case="dam_break", res=r, simd=False,
                         label=f"a/{r} gaussian h = 1.2 dx scalar pair loops"))
        runs.append(dict(ladder="still_water options", case="still_water", res=r, simd=False,
                         label=f"H/{r} neither, scalar pair loops"))
        runs.append(dict(ladder="dam_break options", case="dam_break", res=r, reuse=False,
                         label=f"a/{r} gaussian h = 1.2 dx lists every step"))
        runs.append(dict(ladder="still_water options", case="still_water", res=r, reuse=False,
                         label=f"H/{r} neither, lists every step"))
        for filt, reinit in ((None, None), (20, None), (5, None), (None, 200), (None, 50), (20, 200)):
            lab = " + ".join([f"filter/{filt}" for _ in [0] if filt] + [f"reinit/{reinit}" for _ in [0] if reinit]) \
                or "neither"
            runs.append(dict(ladder="still_water options", case="still_water", res=r, filter=filt, reinit=reinit,
                             label=f"H/{r} {lab}"))
    if "steps" in names:
        # the time step's Courant coefficient (issue 30): the dam break and still water at one dx,
        # the row's periodic reach with the paper's friction wall and with the Manning bed
        for cfl in STEP_LADDER:
            runs.append(dict(ladder="steps dam_break", case="dam_break", res=20, cfl=cfl, label=f"a/20 cfl {cfl}"))
            runs.append(dict(ladder="steps dam_break a/40", case="dam_break", res=40, cfl=cfl,
                             label=f"a/40 cfl {cfl}"))
            runs.append(dict(ladder="steps still_water", case="still_water", res=20, cfl=cfl, end_s=10.0,
                             label=f"H/20 10 s cfl {cfl}"))
        for model in ("manning", "paper") if not quick else ():     # --quick: the dam break and still water only
            for cfl in STEP_LADDER[:-1]:         # 0.5 costs what 0.4 does where the force condition binds
                runs.append(dict(ladder=f"steps reach {model}", case="reach", dx=0.1, alpha=0.01, res=10.0,
                                 kernel="gaussian", h_over_dx=H_OVER_DX, cfl=cfl, bed_model=model,
                                 label=f"reach {model} cfl {cfl}"))
    if "integrator" in names:
        # time.integrator = "symplectic" (issue 30): the same measures as the steps ladder, at its own Courant
        # coefficients; each ladder's error against its smallest coefficient, and the front against the experiment
        for cfl in SYMPLECTIC_LADDER:
            sym = dict(integrator="symplectic", cfl=cfl)
            runs.append(dict(sym, ladder="steps dam_break symplectic", case="dam_break", res=20,
                             label=f"a/20 symplectic cfl {cfl}"))
            runs.append(dict(sym, ladder="steps still_water symplectic", case="still_water", res=20, end_s=10.0,
                             label=f"H/20 10 s symplectic cfl {cfl}"))
            if cfl > 0.1 and not quick:         # --quick: the dam break and still water only
                runs.append(dict(sym, ladder="steps reach manning symplectic", case="reach", dx=0.1, alpha=0.01,
                                 res=10.0, kernel="gaussian", h_over_dx=H_OVER_DX, bed_model="manning",
                                 label=f"reach manning symplectic cfl {cfl}"))
    if "pair_float" in names:
        # particles.pair_float (issue 30 item 3): float32 against float64 at design's Courant 0.3
        for pf in ("float64", "float32"):
            k = dict(pair_float=pf, cfl=0.3)
            runs.append(dict(k, ladder="pair_float dam_break", case="dam_break", res=20, label=f"a/20 {pf}"))
            runs.append(dict(k, ladder="pair_float dam_break a/40", case="dam_break", res=40, label=f"a/40 {pf}"))
            runs.append(dict(k, ladder="pair_float still_water", case="still_water", res=20, end_s=10.0,
                             label=f"H/20 10 s {pf}"))
            for model in ("manning", "paper") if not quick else ():     # --quick: the dam break and still water
                runs.append(dict(k, ladder=f"pair_float reach {model}", case="reach", dx=0.1, alpha=0.01,
                                 res=10.0, kernel="gaussian", h_over_dx=H_OVER_DX, bed_model=model,
                                 label=f"reach {model} {pf}"))
    if "reach" in names:
        for kernel, hdx in REACH_MODELS:
            for dx, alpha in ((0.1, 0.01), (0.075, 0.01), (0.06, 0.01), (0.075, "E30")):
                if quick and dx < 0.07:
                    continue
                name = "" if kernel == "gaussian" else f"{kernel} "
                runs.append(dict(ladder=f"reach {name}dx, alpha = 0.01" if alpha == 0.01 else
                                 f"reach {name}dx, alpha by E30", case="reach", dx=dx, alpha=alpha,
                                 res=round(1 / dx, 6), kernel=kernel, h_over_dx=hdx,
                                 label=f"{name}h {hdx:g} dx = {dx} alpha {alpha}"))
    return runs


# --- analysis -------------------------------------------------------------------

def pareto(rows):
    """Rows not dominated in (wall_s, error): no other row is both cheaper and more accurate."""
    keep = []
    for r in rows:
        if not any(o is not r and o["wall_s"] <= r["wall_s"] and o["error"] <= r["error"]
                   and (o["wall_s"] < r["wall_s"] or o["error"] < r["error"]) for o in rows):
            keep.append(r)
    return keep


def order_of_convergence(rows):
    """Slope of log(error) against log(dx) over a dx ladder (None if < 3 runs)."""
    if len(rows) < 3:
        return None
    dx = np.array([r.get("dx", 1.0 / r["res"]) for r in rows])
    err = np.array([r["error"] for r in rows])
    return float(np.polyfit(np.log(dx), np.log(err), 1)[0])


def plot(rows, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5))
    for name in dict.fromkeys(r["ladder"] for r in rows):
        rs = [r for r in rows if r["ladder"] == name]
        line, = ax.loglog([r["wall_s"] for r in rs], [r["error"] for r in rs], "o", label=name, alpha=0.7)
        front = sorted(pareto(rs), key=lambda r: r["wall_s"])
        ax.loglog([r["wall_s"] for r in front], [r["error"] for r in front], "-", color=line.get_color())
        for r in rs:
            ax.annotate(r["label"].split(" ", 1)[-1] if "options" in name else r["label"],
                        (r["wall_s"], r["error"]), fontsize=6, xytext=(3, 3), textcoords="offset points")
    ranks = sorted({r.get("ranks", 1) for r in rows})
    ax.set_xlabel("wall time of the run (s, " + (f"{ranks[0]} rank(s)" if len(ranks) == 1 else
                  "the reach runs on " + " / ".join(map(str, ranks[1:])) + " ranks, the others on 1") + " x 1 thread)")
    ax.set_ylabel("error (relative)")
    ax.set_title("accuracy against cost (lines: Pareto front of each ladder)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def markdown(rows):
    lines = ["| ladder | run | particles | steps | wall s | particle-steps | peak MB | error | other | Pareto |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["ladder"] for r in rows):
        rs = [r for r in rows if r["ladder"] == name]
        front = pareto(rs)
        for r in rs:
            vs_fine = f", vs finest {r['err_self']:.4f}" if "err_self" in r else ""
            other = (f"late {r['err_late']:.3f}, max {r['err_max']:.3f}{vs_fine}" if r["case"] == "dam_break"
                     else f"D_a {r['d_a']:.3f}, alpha {r['alpha_used']:.4g}, n {r['n_sim']:.4g} ({100 * r['n_err']:+.1f} %), "
                          f"{r['ranks']} ranks" if r["case"] == "reach"
                     else f"v/sqrt(gH) {r['v_spurious']:.4f}")
            lines.append(f"| {name} | {r['label']} | {r['particles']} | {r['steps']} | {r['wall_s']:.1f} | "
                         f"{r['particle_steps']:.3g} | {r['peak_mb']:.0f} | {r['error']:.4f} | {other} | "
                         f"{'yes' if r in front else ''} |")
        p = order_of_convergence(rs) if name.endswith(" dx") else None
        if p is not None:
            lines.append(f"| {name} | observed order (slope of log error vs log dx) | | | | | | {p:.2f} | | |")
        own = [dict(r, error=r["err_self"]) for r in rs if "err_self" in r]
        p = order_of_convergence(own)
        if p is not None:
            lines.append(f"| {name} | observed order against the finest run (the method's own) | | | | | | "
                         f"{p:.2f} | | |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--ladders", nargs="+", default=["dam_break", "still_water", "options"],
                    choices=["dam_break", "still_water", "options", "reach", "steps", "integrator",
                             "pair_float"])
    ap.add_argument("--ranks-reach", type=int, default=2, help="ranks for the reach runs (mpiexec -n N)")
    ap.add_argument("--out", default="runs/accuracy_cost", help="prefix of OUT.csv and OUT.png")
    ap.add_argument("--quick", action="store_true", help="fewer, coarser runs (a few minutes)")
    ap.add_argument("--one", metavar="SPEC", help="run one rung in this process and print RESULT and its JSON, e.g. "
                    "'{\"case\": \"dam_break\", \"res\": 40, \"cfl\": 0.3, \"pair_float\": \"float32\"}' "
                    "(a timed run for comparing codes: docs/log/performance.md)")
    args = ap.parse_args()
    if args.one:
        r = run_one(json.loads(args.one))
        from decomposition.comm import world
        if world().rank == 0:
            print("RESULT " + json.dumps(r))
        return 0
    import numba
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")),
               platform.processor())
    print(f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numba {numba.__version__}; "
          f"each run 1 rank x 1 thread (the reach runs: {args.ranks_reach} ranks x 1 thread)", flush=True)
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    rows = []
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for spec in ladders(args.ladders, args.quick):
        cmd = [sys.executable, __file__, "--one", json.dumps(spec)]
        if spec["case"] == "reach" and args.ranks_reach > 1:
            from mpisph import launch
            cmd = [launch.mpiexec(), "-n", str(args.ranks_reach), sys.executable, "-m", "mpi4py"] + cmd[1:]
        run_env = env if spec.get("simd", True) else dict(
            env, MPISPH_SIMD="0", NUMBA_CACHE_DIR=str(ROOT / "runs" / "numba-cache-scalar"))
        if not spec.get("reuse", True):
            run_env = dict(run_env, MPISPH_LIST_REUSE="0")
        p = subprocess.run(cmd, capture_output=True, text=True, env=run_env)
        line = [l for l in p.stdout.splitlines() if l.startswith("RESULT ")]
        if p.returncode or not line:
            print(f"run {spec['label']} failed (exit {p.returncode}):\n{p.stderr[-2000:]}", file=sys.stderr)
            return 1
        r = json.loads(line[0][7:])
        rows.append(r)
        print(f"  {r['ladder']:<20s} {r['label']:<34s} error {r['error']:.4f}  {r['wall_s']:7.1f} s  "
              f"{r['particle_steps']:.3g} particle-steps  {r['peak_mb']:.0f} MB", flush=True)
    error_against_finest(rows)
    for r in rows:
        r.pop("front_t", None)
        r.pop("front_x", None)
    keys = sorted({k for r in rows for k in r})
    tmp = out.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    tmp.rename(out.with_suffix(".csv"))
    plot(rows, out.with_suffix(".png"))
    print()
    print(markdown(rows))
    print(f"\nwrote {out.with_suffix('.csv')} and {out.with_suffix('.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
