"""Experiments on why the alpha law (Table 2, E28-E29) is not reproduced:
the figures of periodic-reach runs that tell the explanations apart.

    .venv/bin/python scripts/paper/alpha_law.py RUN_DIR [RUN_DIR ...] [--csv F] [--md F] [--png F]
    .venv/bin/python scripts/paper/alpha_law.py RUN_DIR [RUN_DIR ...] --layers X0 X1

--layers prints, for any run with snapshots.h5 (a developing channel too),
the layers of one dx above the bed over X0 <= x < X1: height, mean vx and
particles per metre (where the friction band and the flow above it sit).

Each RUN_DIR is a reach run by scripts/paper/table1.py (profiles.h5, snapshots.h5,
scene.toml).  Per run, over the last quarter of its records (as
mpisph.analysis):

* n (E8) and a/v* of the E19 fit at the profile station, as mpisph.analysis
  fits it (layers with 0 < z < 0.9 H);
* a/v* of the same fit leaving out the friction band (z < r0 = r0_over_dx dx),
  where E17 acts and the log law is not expected to hold;
* a/v* from the whole reach: every particle of the last two snapshots, in
  layers of one dx from the bed (the station averages 5 columns; the reach
  has all of them);
* band/m: fluid particles within r0 of the bed (y < r0 above the straight
  bed row at y = 0, the particles E17 acts on) per metre of bed, mean over
  the last two snapshots;
* u'/v*: the standard deviation of vx within each layer about the layer's
  mean, averaged over the layers below 0.9 H, over v* (E10): the particle
  disorder that the density filter and re-initialisation are meant to calm.

--png draws n and a/v* against alpha, one line per model variant (the
effects added, c_s when it is not 10 x max speed, h/dx when it is not 1.5,
the friction count when it is "pair", dx when it is not 0.1 m), over the paper's
values for the runs' C_rough and q (Table 2 rows, and Table 1's at
alpha = 0.01; n paper from E8 with the paper's H, as scripts/paper/table1.py).

Reads the runs' files (mpisph.readers, mpisph.analysis); runs nothing.
"""
import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mpisph import readers  # noqa: E402
from mpisph import reference as ref  # noqa: E402
from mpisph.readers import sound_speed_of  # noqa: E402
from mpisph.analysis import AnalysisError, analyse, fit_log_law  # noqa: E402


def last_snapshots(folder, last=2, x_range=None):
    """(y, vx, number of snapshots) of every particle of the last ``last``
    snapshots, those with x in ``x_range`` = (x0, x1) when given."""
    snaps = readers.snapshots(Path(folder) / "snapshots.h5", ("x", "y", "vx"), last)
    ys, vxs = [], []
    for _, s in snaps:
        keep = slice(None) if x_range is None else (s["x"] >= x_range[0]) & (s["x"] < x_range[1])
        ys.append(s["y"][keep])
        vxs.append(s["vx"][keep])
    return np.concatenate(ys), np.concatenate(vxs), len(snaps)


def layer_table(folder, x_range, dx, last=2):
    """Per layer of one dx from the bed (y = 0), over x in ``x_range`` and the
    last ``last`` snapshots: (layer, mean height, mean vx, particles per metre)."""
    y, vx, snaps = last_snapshots(folder, last, x_range)
    layer = np.floor(y / dx).astype(np.int64)
    keep = layer >= 0
    layer, y, vx = layer[keep], y[keep], vx[keep]
    cnt = np.bincount(layer)
    ok = np.flatnonzero(cnt)
    z = np.bincount(layer, y)[ok] / cnt[ok]
    u = np.bincount(layer, vx)[ok] / cnt[ok]
    return [(int(k), float(zk), float(uk), cnt[k] / (snaps * (x_range[1] - x_range[0])))
            for k, zk, uk in zip(ok, z, u)]


def reach_layers(y, vx, dx, depth):
    """Per layer of one dx from the bed: (mean height, mean vx, std of vx
    about the layer mean)."""
    layer = np.floor(y / dx).astype(np.int64)
    keep = (layer >= 0) & (y < 0.9 * depth)
    layer, y, vx = layer[keep], y[keep], vx[keep]
    nz = int(layer.max()) + 1 if layer.size else 0
    cnt = np.bincount(layer, minlength=nz)
    ok = cnt > 0
    z = np.bincount(layer, y, nz)[ok] / cnt[ok]
    u = np.bincount(layer, vx, nz)[ok] / cnt[ok]
    var = np.bincount(layer, vx * vx, nz)[ok] / cnt[ok] - u * u
    return z, u, np.sqrt(np.maximum(var, 0.0))


def experiment(folder):
    """The figures of one run (see the module doc), as a dict."""
    folder = Path(folder)
    res = analyse(folder / "profiles.h5")
    scene = readers.scene_of(folder / "profiles.h5")
    dx, H, us, ks = res["dx"], res["depth"], res["u_star"], res["ks"]
    r0 = scene["walls"].get("r0_over_dx", 1.0) * dx
    # the row's C_rough and q: the last fields of scripts/paper/table1.py's folder name (row_[alpha_]C_rough_q;
    # a reach with the Manning bed has no C_rough of its own, but is still that row)
    out = dict(run=f"{folder.parent.name}/{folder.name}", alpha=res["alpha"], c_rough=res["c_rough"],
               row_c_rough=float(folder.name.split("_")[-2]), q=float(folder.name.split("_")[-1]),
               c_s_default=10.0 * scene["physics"]["max_speed_m_s"],
               effects="+".join(e for e in scene["effects"]
                                if e in ("density_filter", "hydrostatic_reinit", "manning_friction")) or "-",
               c_s=sound_speed_of(scene),
               h_over_dx=scene["particles"]["h_over_dx"], count=scene["walls"].get("friction_count", "particle"),
               H=H, V=res["velocity"], n=res["manning_n"], u_star=us,
               a_station=(res["profile"] or {}).get("a_over_u_star", math.nan))
    out["alpha_cs_h"] = out["alpha"] * out["c_s"] * out["h_over_dx"] * dx
    out["dx"] = dx
    try:
        band = analyse(folder / "profiles.h5", fit_z=(r0 / H, 0.9))
        out["a_station_no_band"] = (band["profile"] or {}).get("a_over_u_star", math.nan)
    except AnalysisError:
        out["a_station_no_band"] = math.nan
    y, vx, snaps = last_snapshots(folder)
    z, u, sd = reach_layers(y, vx, dx, H)
    length = scene["domain"]["x_max_m"] - scene["domain"]["x_min_m"]
    out["band_per_m"] = float(np.sum((y >= 0) & (y < r0))) / (snaps * length)
    fit = z > 0
    out["a_reach"] = fit_log_law(z[fit], u[fit], ks)[0] / us if fit.sum() >= 2 else math.nan
    out["u_prime"] = float(np.mean(sd)) / us if sd.size else math.nan
    out["layers"] = int(z.size)
    # row_C_q is a Table 1 row (whatever alpha the run used), row_alpha_C_q a Table 2 row
    table2 = len(folder.name.split("_")) == 4
    out["n_paper"], out["a_paper"] = paper_row(out["row_c_rough"], out["q"], out["alpha"] if table2 else None)
    out["n_error"] = out["n"] / out["n_paper"] - 1.0
    return out


def paper_row(c_rough, q, alpha=None):
    """(n, a/v*) of the paper's row, as scripts/paper/table1.py compares them: the
    Table 1 row of C_rough and q (alpha None), or the Table 2 row of alpha,
    C_rough and q (mpisph.reference.paper_n: E8 with the paper's H where the
    table gives no n); NaN where the paper has no such row."""
    row = ref.paper_row(1, c_rough, q) if alpha is None else ref.paper_row(2, alpha, c_rough, q)
    return (math.nan, math.nan) if row is None else (ref.paper_n(row), ref.paper_a_over_u_star(row))


COLUMNS = [("run", "{}"), ("alpha", "{:g}"), ("effects", "{}"), ("dx", "{:g}"), ("h_over_dx", "{:g}"),
           ("count", "{}"), ("c_s", "{:.3g}"), ("alpha_cs_h", "{:.3g}"), ("H", "{:.3f}"), ("V", "{:.3f}"),
           ("n", "{:.5f}"), ("n_paper", "{:.5f}"), ("n_error", "{:+.1%}"), ("a_station", "{:.2f}"),
           ("a_paper", "{:.2f}"), ("a_station_no_band", "{:.2f}"), ("a_reach", "{:.2f}"), ("u_prime", "{:.3f}"),
           ("band_per_m", "{:.1f}"), ("layers", "{}"), ("c_rough", "{:g}")]


def paper_points(c_rough, q):
    """(alpha, n, a/v*) of the paper for C_rough and q: Table 2 rows and the
    Table 1 row (alpha = 0.01), n by mpisph.reference.paper_n."""
    pts = [(r["alpha"] if t == 2 else 0.01, ref.paper_n(r), ref.paper_a_over_u_star(r))
           for t in (2, 1) for r in ref.paper_rows(t)
           if abs(r["c_rough"] - c_rough) <= 1e-12 and abs(r["q_m2s"] - q) <= 1e-12]
    return sorted(pts)


def variant(r):
    """The legend label of a run's model variant."""
    label = r["effects"] if r["effects"] != "-" else "no regularisation"
    if abs(r["c_s"] / r["c_s_default"] - 1) > 1e-6:
        label += f", c_s x {r['c_s'] / r['c_s_default']:g}"
    if r["h_over_dx"] != 1.5:
        label += f", h = {r['h_over_dx']:g} dx"
    if r["count"] != "particle":
        label += ", friction per wall pair"
    if abs(r["dx"] - 0.1) > 1e-12:
        label += f", dx = {r['dx']:g} m"
    return label


def plot(rows, png):
    """n and a/v* against alpha: one row of panels per (C_rough, q), one line
    per model variant, over the paper's points."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    flows = sorted({(r["c_rough"], r["q"]) for r in rows}, key=lambda f: f[1])
    plt.rcParams["axes.prop_cycle"] = plt.cycler(color=plt.get_cmap("tab20").colors)
    fig, axes = plt.subplots(len(flows), 2, figsize=(11, 4 * len(flows)), squeeze=False)
    for (a1, a2), (c_rough, q) in zip(axes, flows):
        paper = paper_points(c_rough, q)
        for ax, k in ((a1, 1), (a2, 2)):
            ax.plot([p[0] for p in paper], [p[k] for p in paper], "ks-", lw=2, label="paper")
        groups = {}
        for r in rows:
            if (r["c_rough"], r["q"]) == (c_rough, q):
                groups.setdefault(variant(r), []).append(r)
        for label, rs in groups.items():
            rs = sorted(rs, key=lambda r: r["alpha"])
            style = "o-" if len(rs) > 1 else "o"
            a1.plot([r["alpha"] for r in rs], [r["n"] for r in rs], style, label=label)
            a2.plot([r["alpha"] for r in rs], [r["a_station"] for r in rs], style, label=label)
        for ax, name in ((a1, "Manning n"), (a2, "a / v* (E19 fit at the station)")):
            ax.set_xscale("symlog", linthresh=1e-3)
            ax.set_xlabel("alpha")
            ax.set_ylabel(name)
            ax.set_title(f"C_rough = {c_rough:g}, q = {q:g} m^2/s", fontsize=9)
        a1.legend(fontsize=7)
    fig.suptitle("periodic reaches filled to the paper's depth", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("runs", nargs="+", help="run folders of scripts/paper/table1.py")
    ap.add_argument("--csv"), ap.add_argument("--md"), ap.add_argument("--png")
    ap.add_argument("--layers", nargs=2, type=float, metavar=("X0", "X1"),
                    help="print instead each run's layers of one dx (height, mean vx, particles per metre) "
                         "over X0 <= x < X1 and the last two snapshots; any run with snapshots.h5")
    ap.add_argument("--dx", type=float, default=0.1, help="layer thickness for --layers (m)")
    a = ap.parse_args(argv)
    if a.layers:
        for r in a.runs:
            print(f"{r}: x in [{a.layers[0]:g}, {a.layers[1]:g}) m")
            print("| layer | z (m) | vx (m/s) | particles per m |\n|---|---|---|---|")
            for k, z, u, c in layer_table(r, a.layers, a.dx):
                print(f"| {k} | {z:.3f} | {u:.3f} | {c:.1f} |")
        return 0
    rows = []
    for r in a.runs:
        try:
            rows.append(experiment(r))
        except (AnalysisError, OSError, KeyError) as exc:
            print(f"alpha_law.py: {r}: {exc}", file=sys.stderr)
    head = "| " + " | ".join(c for c, _ in COLUMNS) + " |"
    lines = [head, "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(f.format(r[c]) for c, f in COLUMNS) + " |" for r in rows]
    print("\n".join(lines))
    if a.md:
        Path(a.md).write_text("\n".join(lines) + "\n")
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, [c for c, _ in COLUMNS])
            w.writeheader()
            w.writerows([{c: r[c] for c, _ in COLUMNS} for r in rows])
    if a.png and rows:
        plot(rows, a.png)
    return 0 if len(rows) == len(a.runs) else 1


if __name__ == "__main__":
    sys.exit(main())
