"""Where a Table 1 reach's n error comes from: the friction band, or the flow
above it, each measured against the paper's own fitted profile (E19).

    .venv/bin/python scripts/paper/band_split.py RUN_DIR [RUN_DIR ...] [--last 3] [--md FILE]

RUN_DIR is a row folder written by scripts/paper/table1.py (its scene is named
table1_<C_rough>_<q>; profiles.h5 and snapshots.h5 are read).  For the
reach (depth H_s, mean velocity V_s, mpisph.analysis.analyse) whose
friction band (the fluid particles within r0 of the bed, the last
``--last`` snapshots, mpisph.analysis.band) moves at v_b,s at mean height
z_b, and the paper's row (H_p, n_p, and a, b, k_s of E19):

    V_p   = H_p^(2/3) S0^(1/2) / n_p             (E8)
    v_b,p = a ln(z_b / k_s) + b                  (E19 at the band's height)

    ln(n_s / n_p) = (1/6) ln(H_s / H_p)                        depth
                  + ln(v_b,p (H_s / H_p)^(1/2) / v_b,s)        band
                  + ln((v_b,s / V_s) / (v_b,p / V_p))          above

exactly (E8 at one slope).  "depth": the reach is not filled to the
paper's depth (whole layers of dx); its bed stress g H_s S0 moves a band of
the paper's rows (E7 with E17) at v_b,p (H_s / H_p)^(1/2), so of E8's
(2/3) ln(H_s / H_p) only a sixth of the log is the depth's own.  "band" >
0: the reach's band moves slower than the paper's would at that depth.
"above" < 0: the flow above the band adds more speed to it than the
paper's.  It also prints the band rows the paper's profile implies,
k_b,p = g H_p S0 / (C_rough v_b,p^2) (E7 with E17), beside the reach's own
k_b, and the reach's mid-depth eddy viscosity over E4's own, alpha c_s h /
16 (mpisph.analysis.viscous_regime).  The paper's fit is evaluated at z_b,
below the layers it was fitted on: an extrapolation, as E24 is.
"""
import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mpisph import analysis  # noqa: E402
from mpisph import calibration as cal  # noqa: E402
from mpisph import reference as ref  # noqa: E402


def paper_row(c_rough, q):
    row = ref.paper_row(1, c_rough, q)
    if row is None:
        raise analysis.AnalysisError(f"no row C_rough {c_rough:g}, q {q:g} in {ref.PAPER_TABLES[1]}")
    return row


def split(h_s, v_s, vb_s, z_b, paper, slope, g=cal.G):
    """The three parts of ln(n_s / n_p) (module doc) and k_b,p."""
    h_p, n_p = paper["depth_m"], paper["manning_n"]
    v_p = h_p ** (2 / 3) * math.sqrt(slope) / n_p
    vb_p = float(cal.log_profile(z_b, paper["a_ms"], paper["b_ms"], paper["ks_m"]))
    parts = dict(depth=math.log(h_s / h_p) / 6, band=math.log(vb_p * math.sqrt(h_s / h_p) / vb_s),
                 above=math.log((vb_s / v_s) / (vb_p / v_p)))
    n_s = float(cal.manning_n(h_s, v_s, slope))
    return dict(parts, total=math.log(n_s / n_p), n_error=n_s / n_p - 1, vb_p=vb_p, v_p=v_p,
                k_b_paper=g * h_p * slope / (paper["c_rough"] * vb_p ** 2))


def reach(folder, last):
    """One row folder: its paper row, analysis and band, and the split."""
    folder = Path(folder)
    sc = analysis.read(folder / "profiles.h5")["scene"]
    tag = sc.get("name", "").split("_")
    if len(tag) != 3 or tag[0] != "table1":
        raise analysis.AnalysisError(f"{folder}: scene {sc.get('name')!r} is not a Table 1 row of scripts/paper/table1.py")
    r = analysis.analyse(folder / "profiles.h5")
    dom = sc["domain"]
    b = analysis.band(folder, dom["x_min_m"], dom["x_max_m"], last)
    vb_s = float(np.mean([s["v_b"] for s in b]))
    z_b = float(np.mean([s["z_b"] for s in b]))
    out = split(r["depth"], r["velocity"], vb_s, z_b, paper_row(float(tag[1]), float(tag[2])), r["slope"])
    nu = r["profile"]["nu_ratio"] if r["profile"] else math.nan
    return dict(out, row=f"{tag[1]}:{tag[2]}", k_b=float(np.mean([s["k_b"] for s in b])), vb_s=vb_s, z_b=z_b,
                nu_ratio=nu)


def lines(results):
    head = ("| row | n error | k_b reach | k_b paper | z_b (m) | v_b reach | v_b paper | depth | band | above "
            "| nu mid / nu_art |", "|---|---|---|---|---|---|---|---|---|---|---|")
    body = [f"| {s['row']} | {100 * s['n_error']:+.1f} % | {s['k_b']:.2f} | {s['k_b_paper']:.2f} | {s['z_b']:.3f} | "
            f"{s['vb_s']:.3f} | {s['vb_p']:.3f} | {100 * s['depth']:+.1f} % | {100 * s['band']:+.1f} % | "
            f"{100 * s['above']:+.1f} % | {s['nu_ratio']:.2f} |" for s in results]
    return list(head) + body


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", metavar="RUN_DIR")
    ap.add_argument("--last", type=int, default=3, help="snapshots from the end (default 3)")
    ap.add_argument("--md", help="write the table (markdown) here too")
    a = ap.parse_args(argv)
    try:
        results = [reach(f, a.last) for f in a.runs]
    except analysis.AnalysisError as exc:
        print(f"band_split.py: error: {exc}", file=sys.stderr)
        return 2
    text = "\n".join(lines(results))
    print(text + "\n\n(parts are logarithms, in %: depth + band + above = ln(n_s / n_p))")
    if a.md:
        Path(a.md).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
