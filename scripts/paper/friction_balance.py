"""The calibrated model's own C_rough relation (mpisph.calibration, "the
model's own relation"), measured and checked from the run tables in docs/.

    .venv/bin/python scripts/paper/friction_balance.py [--md FILE]
    .venv/bin/python scripts/paper/friction_balance.py --band RUN_DIR:X0:X1 [...] [--last 3]
    .venv/bin/python scripts/paper/friction_balance.py --refit

--band reads a run's snapshots instead (any run over a straight bed at
y = 0, a channel too; mpisph.analysis.band) and prints, per snapshot of the
last ``--last``, over X0 <= x < X1: the area of water per metre H, the mean
velocity V, k_b and the band's mean height z_b, its r.m.s. speed v_b,
Delta, and the balance C_rough k_b <v_b^2> / (g H S0), which is 1 in steady
uniform flow (NaN, with Delta, on a level bed).

1. k_b, the friction band's rows: the mean of band/m x dx over the nine
   reaches of docs/alpha_law.csv (KB_RUNS) that ran the calibrated model at
   alpha 0.003-0.03 at q 2 and 5 (no density filter or re-initialisation,
   h = 1.5 dx, E17 once per particle; band/m counts the fluid particles within r0 of the bed in the
   last two snapshots).
2. Delta = (V - v_b) / v* of each fitting reach, with v_b from the balance
   g H S0 = k_b C_rough v_b^2 (E7 with E17): the nine Table 1 rows of
   docs/table1_2026-12-16.csv and the dx = 0.05 m reach of docs/alpha_law.csv
   (D_a 0.042-0.25), then a least-squares line of ln Delta on ln D_a.
   Each fitting reach is also predicted with the line fitted to the others
   (leave one out): how well the relation does on a row it has not seen.
3. Checked on reaches the fit did not use: the Table 1 rows of
   docs/table1.csv run after the fit (q up to 40, D_a down to 0.03), the
   ladder rungs of
   docs/accuracy_cost_reach.csv (dx 0.075 and 0.06 m, the alpha of E30),
   the other calibrated-model reaches of docs/alpha_law.csv (alpha 0.003,
   0.03, the sound-speed pair, q 20 at alpha 0.03) and the alpha = 0.001 rows of
   docs/table2.csv; then, apart, the reaches below that alpha range
   (alpha 0 and 0.0001), where the relation was not measured.

--refit prints, instead of the tables, two alternatives judged by leave one
out on every Table 1 row of docs/table1.csv (and the dx = 0.05 m reach):
the same line refitted on those 23 reaches, and ln Delta on ln D_a and
ln C_rough.

Each row's error is C_rough from the relation, given the run's own n and H,
over the C_rough the run used: the error of a first guess for ``mpisph
calibrate``.  E31 gets the same test (E31 fed the run's n, H and V).
Last, both fed the paper's own n and H of each Table 1 row, against the
row's C_rough (the test docs/log/calibrate.md gives E31 alone).
Plain numpy; runs nothing.
"""
import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mpisph import calibration as cal  # noqa: E402
from mpisph.analysis import band  # noqa: E402

S0 = 0.01
DOCS = ROOT / "docs"


def rows(name):
    with open(DOCS / name) as fh:
        return list(csv.DictReader(fh))


def calibrated_model(r):
    """A docs/alpha_law.csv row that ran the calibrated model (any alpha)."""
    return (r["effects"] == "-" and float(r["h_over_dx"]) == 1.5 and r["count"] == "particle")


# The reaches the two constants were measured on (2026-12-17), named so that
# rows added to docs/ later check the relation instead of moving it.
KB_RUNS = ("cs20/row_0.004_2", "cs5/row_0.004_2", "dx05_t1/row_0.004_2", "off/row_0.003_0.004_2",
           "off/row_0.03_0.004_2", "off_t1/row_0.004_2", "q5_off/row_0.003_0.004_5", "q5_off/row_0.03_0.004_5",
           "q5_off_t1/row_0.004_5")
FIT_TABLE1_ROWS = ("0.003_1", "0.006_1", "0.001_2", "0.002_2", "0.004_2", "0.0005_5", "0.004_5", "0.008_5",
                   "0.008_20")
TABLE1_RUNS = ("off_t1", "q5_off_t1", "dx05_t1", "q20_off_t1")   # alpha_law.csv folders of Table 1 rows


def band_rows():
    """k_b over the calibrated-model reaches KB_RUNS (alpha 0.003-0.03): (mean, std, count)."""
    kb = [float(r["band_per_m"]) * float(r["dx"]) for r in rows("alpha_law.csv") if r["run"] in KB_RUNS]
    return float(np.mean(kb)), float(np.std(kb)), len(kb)


def reach(name, c, dx, depth, v, alpha=0.01):
    """One reach: C_rough, dx, its depth H, mean velocity V, n (E8), D_a."""
    return dict(name=name, c=c, dx=dx, H=depth, V=v, n=float(cal.manning_n(depth, v, S0)), d_a=dx / depth,
                alpha=alpha)


def fitting_reaches():
    out = table1_reaches(lambda tag: tag in FIT_TABLE1_ROWS, "table1_2026-12-16.csv")
    return out + alpha_law_reaches(lambda r: r["run"] == "dx05_t1/row_0.004_2")


def alpha_law_reaches(keep):
    return [reach(f"alpha_law {r['run']}", float(r["c_rough"]), float(r["dx"]), float(r["H"]), float(r["V"]),
                  float(r["alpha"])) for r in rows("alpha_law.csv") if keep(r)]


def table1_reaches(keep, name="table1.csv"):
    return [reach(f"table1 {r['row']}", float(r["c_rough"]), 0.1, float(r["H_reach"]), float(r["V_sim"]))
            for r in rows(name) if not r["error"] and keep(r["row"])]


def checking_reaches():
    out = table1_reaches(lambda tag: tag not in FIT_TABLE1_ROWS)
    out += [reach(f"ladder {r['label']}", 0.004, float(r["dx"]), float(r["H_reach"]), float(r["V_sim"]),
                 float(r["alpha_used"]))
           for r in rows("accuracy_cost_reach.csv") if r["kernel"] == "gaussian" and float(r["dx"]) != 0.1]
    lo, hi = cal.BAND_FIT_RANGE["alpha"]
    out += alpha_law_reaches(lambda r: calibrated_model(r) and lo <= float(r["alpha"]) <= hi
                             and not r["run"].startswith(TABLE1_RUNS))      # those are in table1.csv
    out += table2_reaches(lambda a: lo <= a <= hi and a not in (0.003, 0.03))  # those two are in alpha_law.csv
    return out


def table2_reaches(keep):
    return [reach(f"table2 {r['row']}", float(r["c_rough"]), 0.1, float(r["H_reach"]), float(r["V_sim"]),
                  float(r["alpha"])) for r in rows("table2.csv") if not r["error"] and keep(float(r["alpha"]))]


def outside_reaches():
    """Calibrated-model reaches below the measured alpha range."""
    return table2_reaches(lambda a: a < cal.BAND_FIT_RANGE["alpha"][0]) + alpha_law_reaches(
        lambda r: calibrated_model(r) and r["run"] in ("dx05/row_0_0.004_2", "q20_off/row_0_0.002_20"))


def deficit(r, k_b):
    """Delta of a reach from the balance."""
    v_b = cal.band_speed(r["c"], r["H"], S0, k_b)
    return (r["V"] - v_b) / float(cal.shear_velocity(r["H"], S0))


def fit(reaches, k_b):
    """(c, p) of Delta = c D_a^-p, least squares on the logarithms."""
    ln_da = np.log([r["d_a"] for r in reaches])
    ln_d = np.log([deficit(r, k_b) for r in reaches])
    slope, icpt = np.polyfit(ln_da, ln_d, 1)
    return float(math.exp(icpt)), float(-slope)


def left_out(reaches, k_b):
    """coef_for of a leave-one-out table: each reach gets the line fitted to the others."""
    return lambda r: fit([x for x in reaches if x is not r], k_b)


def errors(r, k_b, coef):
    """(relation, E31) first-guess errors on one reach."""
    c_bal = cal.c_rough_balance(r["n"], r["H"], S0, r["dx"], velocity=r["V"], k_b=k_b, coef=coef)
    c_e31 = cal.c_rough_for_n(r["n"], r["H"], S0, r["dx"], r["alpha"], velocity=r["V"])
    return c_bal / r["c"] - 1, c_e31 / r["c"] - 1


def table(reaches, k_b, coef_for, deficits=True):
    """Markdown lines: per reach its D_a, alpha, Delta (``deficits``) and the
    two first-guess errors, then their medians and worst."""
    lines = ["| reach | D_a | alpha | Delta | relation | E31 |", "|---|---|---|---|---|---|"]
    e_bal, e_e31 = [], []
    for r in reaches:
        b, e = errors(r, k_b, coef_for(r))
        e_bal.append(abs(b))
        e_e31.append(abs(e))
        d = f"{deficit(r, k_b):.2f}" if deficits else "–"
        lines.append(f"| {r['name']} | {r['d_a']:.3f} | {r['alpha']:g} | {d} | {b:+.1%} | {e:+.1%} |")
    lines.append(f"| **median, worst** | | | | **{np.median(e_bal):.1%}, {max(e_bal):.1%}** | "
                 f"{np.median(e_e31):.1%}, {max(e_e31):.1%} |")
    return lines


def refit(k_b):
    """The alternatives to the constants, each judged by leave-one-out on every
    Table 1 row of docs/table1.csv and the dx = 0.05 m reach: ln Delta on
    ln D_a (the relation's form, refitted on these 23), and on ln D_a and
    ln C_rough.  Returns the reaches and, per form (False: D_a alone, True:
    with C_rough), the first-guess errors of ``table``."""
    reaches = table1_reaches(lambda tag: True) + alpha_law_reaches(lambda r: r["run"] == "dx05_t1/row_0.004_2")

    def design(rs, with_c):
        cols = [np.ones(len(rs)), np.log([r["d_a"] for r in rs])] + ([np.log([r["c"] for r in rs])] if with_c else [])
        return np.stack(cols, 1)

    errs = {False: [], True: []}
    for r in reaches:
        rest = [x for x in reaches if x is not r]
        for with_c in errs:
            beta = np.linalg.lstsq(design(rest, with_c), np.log([deficit(x, k_b) for x in rest]), rcond=None)[0]
            delta = math.exp(float(design([r], with_c)[0] @ beta))
            errs[with_c].append(cal.c_rough_for_band(r["n"], r["H"], S0, k_b, delta, r["V"]) / r["c"] - 1)
    return reaches, errs


def refit_lines(k_b):
    reaches, errs = refit(k_b)
    lines = ["| reach | D_a | C_rough | Delta | D_a alone | D_a and C_rough |", "|---|---|---|---|---|---|"]
    for i, r in enumerate(reaches):
        lines.append(f"| {r['name']} | {r['d_a']:.3f} | {r['c']:g} | {deficit(r, k_b):.2f} | "
                     f"{errs[False][i]:+.1%} | {errs[True][i]:+.1%} |")
    med = {k: (np.median(np.abs(v)), np.max(np.abs(v))) for k, v in errs.items()}
    lines.append(f"| **median, worst** | | | | {med[False][0]:.1%}, {med[False][1]:.1%} | "
                 f"{med[True][0]:.1%}, {med[True][1]:.1%} |")
    return lines


def paper_reaches():
    """Each Table 1 row of docs/table1.csv as the paper ran it: its H, V = q / H
    and its own n (from its measured velocity, docs/method.md section 7)."""
    out = []
    for r in rows("table1.csv"):
        x = reach(f"paper {r['row']}", float(r["c_rough"]), 0.1, float(r["H_paper"]), float(r["V_paper"]))
        x["n"] = float(r["n_paper"])
        out.append(x)
    return out


def print_bands(specs, last):
    for spec in specs:
        folder, x0, x1 = spec.rsplit(":", 2)
        print(f"{folder}, {x0} <= x < {x1} m:")
        for b in band(folder, float(x0), float(x1), last):
            print(f"  t {b['time']:7.1f} s  H {b['depth']:.4f} m  V {b['velocity']:.3f} m/s  D_a {b['d_a']:.3f}  "
                  f"k_b {b['k_b']:.3f}  z_b {b['z_b']:.3f} m  v_b {b['v_b']:.3f} m/s  Delta {b['deficit']:.2f}  balance {b['balance']:.3f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--md", help="write the tables (markdown) here too")
    ap.add_argument("--band", nargs="+", metavar="RUN_DIR:X0:X1", help="the band of runs' snapshots instead")
    ap.add_argument("--last", type=int, default=3, help="with --band: snapshots from the end (default 3)")
    ap.add_argument("--refit", action="store_true", help="the alternatives to the constants, leave one out "
                    "on every Table 1 row, instead of the tables")
    args = ap.parse_args(argv)
    if args.band:
        print_bands(args.band, args.last)
        return 0
    kb_mean, kb_std, kb_n = band_rows()
    k_b = round(kb_mean, 2)
    if args.refit:
        print("\n".join(refit_lines(k_b)))
        return 0
    fitting = fitting_reaches()
    coef = fit(fitting, k_b)
    lines = [f"k_b = {kb_mean:.4f} +- {kb_std:.4f} over {kb_n} reaches; used: {k_b:g} "
             f"(mpisph.calibration.BAND_ROWS = {cal.BAND_ROWS:g})",
             f"Delta = {coef[0]:.4f} D_a^-{coef[1]:.4f} (mpisph.calibration.BAND_DEFICIT = {cal.BAND_DEFICIT})", "",
             "Fitting reaches, each predicted by the line through the others (leave one out):", ""]
    lines += table(fitting, k_b, left_out(fitting, k_b))
    lines += ["", "Reaches not used in the fit (relation with the constants above):", ""]
    lines += table(checking_reaches(), k_b, lambda r: coef)
    lines += ["", f"Below the alpha range measured ({cal.BAND_FIT_RANGE['alpha'][0]:g}), for what it is worth:", ""]
    lines += table(outside_reaches(), k_b, lambda r: coef)
    lines += ["", "The paper's own rows (its n and H, V = q / H) against its C_rough, the rows of docs/table1.csv:", ""]
    lines += table(paper_reaches(), k_b, lambda r: coef, deficits=False)
    text = "\n".join(lines)
    print(text)
    if args.md:
        Path(args.md).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
