"""Reproduce rows of the paper's Table 1 (and Table 2) with periodic reaches.

    .venv/bin/python scripts/paper/table1.py --rows 0.004:2 0.008:20 ... [--table 1|2]
        [--dx 0.1] [--h-over-dx H] [--length L] [--relaxations R] [--out runs/table1]
        [--csv docs/table1.csv] [--md docs/log/table1.md] [--png docs/table1.png] [--analyse-only]
    mpiexec -n 2 .venv/bin/python -m mpi4py scripts/paper/table1.py ...     (each reach on 2 ranks)

Each row (C_rough:q, as in cases/reference/table1_calibration.csv; for
Table 2 alpha:C_rough:q) runs a streamwise-periodic reach with the row's
C_rough and alpha (0.01 for Table 1), dx, and the same model parameters for
every row (h/dx, d0, c_s rule: set once here, never per row), filled to the
paper's depth H (to a whole number of particle rows: the reach depth H_reach
is within dx/2 of H) and started at q / H.  A periodic reach holds its
volume, so its depth is imposed; what it measures is the friction law: the
uniform velocity V_sim, hence n_sim = H_reach^(2/3) S0^(1/2) / V_sim (E8).
The depth that carries the row's q under that law, H_sim = (q n_sim / S0^(1/2))^(3/5), is
compared with the paper's H (an error in n shows in H times 0.6).  Table 2
gives no n: its "n paper" is H^(2/3) S0^(1/2) / (q / H).

Writes a CSV and a Markdown table (H, V, n simulated against the paper, with
relative errors, the friction wall's share of the bed shear and E7's ratio
from the wall impulses (mpisph.analysis.bed_shear), and the run cost), and a figure of n against D_a grouped by
C_rough, the simulated points over the paper's (like the paper's Figures 5
and 9); for Table 2, a/v* against D_a per alpha (Figure 7).  a/v* is the E19
fit with z from the water's volume bed (mpisph.analysis.analyse); the CSV's
``a_over_u_star_wall`` has z from the wall row, the datum of the tables before
2026-12-20.
"""
import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mpisph import calibration as cal  # noqa: E402
from mpisph import design as des  # noqa: E402
from mpisph import paper_reach  # noqa: E402
from mpisph import reference as ref  # noqa: E402
from mpisph.paper_reach import S0, protocol, reach_scene, summarise  # noqa: E402
from mpisph.scene import with_settings  # noqa: E402


def pick(keys, which):
    """mpisph.paper_reach.pick, a bad key an argparse-style exit."""
    try:
        return paper_reach.pick(keys, which)
    except ValueError as exc:
        raise SystemExit(f"table1.py: error: {exc}") from None


def run_row(text, folder, comm, jitter_m=0.0, seed=0):
    """Run a row's reach; with ``jitter_m`` > 0 its lattice start moved by
    offsets up to that (m) per axis, drawn from ``seed`` (another
    realisation of the same start)."""
    from mpisph.calibrate import jitter, run_reach
    prepare = (lambda sim: jitter(sim, jitter_m, seed)) if jitter_m > 0 else None
    return run_reach(text, folder, comm, None, prepare=prepare)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", nargs="+", required=True, help="rows as C_rough:q (Table 2: alpha:C_rough:q)")
    ap.add_argument("--table", type=int, choices=(1, 2), default=1)
    ap.add_argument("--dx", type=float, default=0.1)
    ap.add_argument("--h-over-dx", type=float, default=des.H_OVER_DX)
    ap.add_argument("--length", type=float, help="reach length (m); default the table's protocol: 8 m for "
                    "q <= 2, 4 m above (docs/log/table1.md)")
    ap.add_argument("--relaxations", type=float, help="run length in units of V / (2 g S0); default the "
                    "table's protocol: 4, 3 for q >= 20")
    ap.add_argument("--alpha", type=float, help="run every row at this alpha (an experiment on the model, "
                    "not a row of the table; the paper's alpha is still the reference)")
    ap.add_argument("--add-effects", nargs="+", default=[],
                    choices=("density_filter", "hydrostatic_reinit", "wall_pressure"),
                    help="effects added to every reach (the first two: the paper's pressure regularisation; "
                    "wall_pressure: the wall's missing pressure term, not the paper's)")
    ap.add_argument("--sound-speed-factor", type=float, default=10.0, help="c_s = factor x 1.3 V")
    ap.add_argument("--friction-count", choices=("particle", "pair"), default="particle",
                    help="E17 once per fluid particle near a wall, or once per wall particle within r0")
    ap.add_argument("--kernel", choices=("gaussian", "wendland_c2"), default="gaussian",
                    help="smoothing kernel of every reach (wendland_c2: support 2h instead of 3h)")
    ap.add_argument("--bed-model", choices=("paper", "manning"), default="paper",
                    help="paper: E17 at the row's C_rough; manning: the Manning bed (mpisph.effects.manning) "
                    "at the n of the row's H and q / H")
    ap.add_argument("--set", nargs="+", default=[], metavar="SECTION.KEY=VALUE",
                    help="set scene keys of every reach (a variant of the model, e.g. density_filter.k_std=3.5); "
                    "the value is read as TOML")
    ap.add_argument("--jitter", type=float, default=0.0,
                    help="move the lattice start by offsets up to this many dx per axis (another realisation)")
    ap.add_argument("--seed", type=int, default=0, help="with --jitter: the offsets' random seed")
    ap.add_argument("--out", default="runs/table1")
    ap.add_argument("--csv"), ap.add_argument("--md"), ap.add_argument("--png")
    ap.add_argument("--analyse-only", action="store_true", help="analyse existing runs, run nothing")
    a = ap.parse_args(argv)
    from decomposition.comm import world
    from mpisph.analysis import AnalysisError, analyse
    comm = world()
    rows = pick(a.rows, a.table)
    out = Path(a.out)
    results = []
    for row in rows:
        tag = "_".join(f"{row[k]:g}" for k in (("c_rough", "q_m2s") if a.table == 1 else ("alpha", "c_rough", "q_m2s")))
        folder = out / f"row_{tag}"
        wall = math.nan
        if not a.analyse_only:
            length, relaxations = protocol(row["q_m2s"], a.length, a.relaxations)
            text = reach_scene(row, a.dx, a.h_over_dx, length, relaxations, f"table{a.table}_{tag}", a.alpha,
                               extra_effects=a.add_effects, sound_speed_factor=a.sound_speed_factor,
                               friction_count=a.friction_count, kernel=a.kernel, bed_model=a.bed_model)
            text = with_settings(text, a.set, 'table1.py')
            t0 = time.perf_counter()
            run_row(text, folder, comm, a.jitter * a.dx, a.seed)
            wall = time.perf_counter() - t0
        res = err = None
        if comm.rank == 0:
            try:
                res = analyse(folder / "profiles.h5")
            except AnalysisError as exc:
                err = str(exc)
            if math.isnan(wall) and (folder / "run.json").exists():
                wall = json.loads((folder / "run.json").read_text()).get("wall_seconds", math.nan)
        res, err = comm.bcast((res, err), root=0)
        r = dict(row=tag, c_rough=row["c_rough"], q=row["q_m2s"], alpha=row.get("alpha", 0.01), d_a=a.dx / row["depth_m"],
                 H_paper=row["depth_m"], wall_s=wall)
        if err:
            r.update(error=err)
        else:
            n_sim = res["manning_n"]
            h_sim = float(cal.normal_depth(row["q_m2s"], n_sim, S0))
            v_paper = row["q_m2s"] / row["depth_m"]
            n_paper = ref.paper_n(row)
            r.update(H_reach=res["depth"], V_sim=res["velocity"], V_paper=v_paper, n_sim=n_sim, n_paper=n_paper,
                     n_err=n_sim / n_paper - 1, H_sim=h_sim, H_err=h_sim / row["depth_m"] - 1,
                     a_over_u_star=(res["profile"] or {}).get("a_over_u_star", math.nan),
                     a_over_u_star_wall=(res["profile"] or {}).get("a_over_u_star_other", math.nan),
                     a_over_u_star_paper=ref.paper_a_over_u_star(row),
                     friction_share=(res["bed"] or {}).get("friction_share", math.nan),
                     e7=(res["bed"] or {}).get("e7", math.nan))
        results.append(r)
        if comm.rank == 0:
            msg = r.get("error") or (f"H_sim {r['H_sim']:.4g} m vs {r['H_paper']:.4g} ({100 * r['H_err']:+.1f} %), "
                                     f"n {r['n_sim']:.4g} vs {r['n_paper']:.4g}")
            print(f"[table1] row {tag}: {msg}, {wall:.0f} s wall", flush=True)
    if comm.rank == 0:
        write_outputs(results, a)
    return 0


def write_outputs(results, a):
    keys = ["row", "c_rough", "q", "alpha", "d_a", "H_paper", "H_reach", "H_sim", "H_err", "V_paper", "V_sim",
            "n_paper", "n_sim", "n_err", "a_over_u_star_paper", "a_over_u_star", "a_over_u_star_wall", "friction_share",
            "e7", "wall_s", "error"]
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, keys, extrasaction="ignore")
            w.writeheader()
            w.writerows(results)
    summary = summarise(results)
    print(f"[table1] {summary}")
    if a.md:
        lines = ["| C_rough | q (m²/s) | α | D_a | H paper (m) | H reach (m) | H sim (m) | H error | V sim (m/s) | "
                 "n paper | n sim | n error | a/v* paper | a/v* sim | friction share | wall (s) |", "|" + "---|" * 16]
        for r in results:
            if "error" in r:
                lines.append(f"| {r['c_rough']:g} | {r['q']:g} | {r['alpha']:g} | {r['d_a']:.3f} | {r['H_paper']:.3f} | "
                             f"— | — | — | — | — | — | — | — | {r['error'][:60]} | — | {r['wall_s']:.0f} |")
                continue
            lines.append(f"| {r['c_rough']:g} | {r['q']:g} | {r['alpha']:g} | {r['d_a']:.3f} | {r['H_paper']:.3f} | "
                         f"{r['H_reach']:.3f} | {r['H_sim']:.3f} | {100 * r['H_err']:+.1f} % | {r['V_sim']:.3f} | "
                         f"{r['n_paper']:.4g} | {r['n_sim']:.4g} | {100 * r['n_err']:+.1f} % | "
                         f"{r['a_over_u_star_paper']:.3g} | {r['a_over_u_star']:.3g} | {r.get('friction_share', math.nan):.3f} | "
                         f"{r['wall_s']:.0f} |")
        lines += ["", summary]
        Path(a.md).write_text("\n".join(lines) + "\n")
    if a.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(8.5, 4.5))
        paper = ref.paper_rows(a.table)
        groups = sorted({r["c_rough"] for r in paper}) if a.table == 1 else sorted({r["alpha"] for r in paper})
        key = "c_rough" if a.table == 1 else "alpha"
        ycol = "manning_n" if a.table == 1 else "a_over_u_star"
        ysim = "n_sim" if a.table == 1 else "a_over_u_star"
        for i, gval in enumerate(groups):
            col = f"C{i % 10}"
            pts = [r for r in paper if r[key] == gval]
            ax.plot([r["d_a"] for r in pts], [r[ycol] for r in pts], "o", mfc="none", color=col,
                    label=f"paper {key} = {gval:g}")
            sim = [r for r in results if r[key if a.table == 1 else "alpha"] == gval and ysim in r]
            if sim:
                ax.plot([r["d_a"] for r in sim], [r[ysim] for r in sim], "s", color=col, label=f"mpisph {gval:g}")
        ax.set_xlabel("D_a = dx / H")
        ax.set_ylabel("Manning n" if a.table == 1 else "a / v*")
        ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        fig.tight_layout()
        fig.savefig(a.png, dpi=120)


if __name__ == "__main__":
    sys.exit(main())
