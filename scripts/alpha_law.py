"""Experiments on why the alpha law (Table 2, E28-E29) is not reproduced:
the figures of periodic-reach runs that tell the explanations apart.

    .venv/bin/python scripts/alpha_law.py RUN_DIR [RUN_DIR ...] [--csv F] [--md F] [--png F]

Each RUN_DIR is a reach run by scripts/table1.py (profiles.h5, snapshots.h5,
scene.toml).  Per run, over the last quarter of its records (as
mpisph.analysis):

* n (E8) and a/v* of the E19 fit at the profile station, as mpisph.analysis
  fits it (layers with 0 < z < 0.9 H);
* a/v* of the same fit leaving out the friction band (z < r0 = r0_over_dx dx),
  where E17 acts and the log law is not expected to hold;
* a/v* from the whole reach: every particle of the last two snapshots, in
  layers of one dx from the bed (the station averages 5 columns; the reach
  has all of them);
* u'/v*: the standard deviation of vx within each layer about the layer's
  mean, averaged over the layers below 0.9 H, over v* (E10): the particle
  disorder that the density filter and re-initialisation are meant to calm.

--png draws n and a/v* against alpha, one line per model variant (the
effects added, and c_s when it is not 10 x max speed), over the paper's
values for the runs' C_rough and q (Table 2 rows, and Table 1's at
alpha = 0.01; n paper from E8 with the paper's H, as scripts/table1.py).

Plain h5py and numpy; runs nothing.
"""
import argparse
import csv
import json
import math
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mpisph.analysis import AnalysisError, analyse, fit_log_law  # noqa: E402


def reach_layers(folder, dx, depth, last=2):
    """Per layer of one dx from the bed, over the last ``last`` snapshots:
    (mean height, mean vx, std of vx about the layer mean)."""
    with h5py.File(Path(folder) / "snapshots.h5", "r") as h:
        names = sorted(k for k in h if k.startswith("snap_"))[-last:]
        y = np.concatenate([h[k]["y"][:] for k in names])
        vx = np.concatenate([h[k]["vx"][:] for k in names])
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
    scene = json.loads(h5py.File(folder / "profiles.h5", "r").attrs["scene_json"])
    dx, H, us, ks = res["dx"], res["depth"], res["u_star"], res["ks"]
    r0 = scene["walls"].get("r0_over_dx", 1.0) * dx
    # the row's q: the last field of scripts/table1.py's folder name (row_[alpha_]C_rough_q)
    out = dict(run=folder.name, alpha=res["alpha"], c_rough=res["c_rough"], q=float(folder.name.split("_")[-1]),
               c_s_default=10.0 * scene["physics"]["max_speed_m_s"],
               effects="+".join(e for e in scene["effects"] if e in ("density_filter", "hydrostatic_reinit")) or "-",
               c_s=scene["physics"]["sound_speed_factor"] * scene["physics"]["max_speed_m_s"],
               h_over_dx=scene["particles"]["h_over_dx"], H=H, V=res["velocity"], n=res["manning_n"], u_star=us,
               a_station=(res["profile"] or {}).get("a_over_u_star", math.nan))
    out["alpha_cs_h"] = out["alpha"] * out["c_s"] * out["h_over_dx"] * dx
    try:
        band = analyse(folder / "profiles.h5", fit_z=(r0 / H, 0.9))
        out["a_station_no_band"] = (band["profile"] or {}).get("a_over_u_star", math.nan)
    except AnalysisError:
        out["a_station_no_band"] = math.nan
    z, u, sd = reach_layers(folder, dx, H)
    fit = z > 0
    out["a_reach"] = fit_log_law(z[fit], u[fit], ks)[0] / us if fit.sum() >= 2 else math.nan
    out["u_prime"] = float(np.mean(sd)) / us if sd.size else math.nan
    out["layers"] = int(z.size)
    return out


COLUMNS = [("run", "{}"), ("alpha", "{:g}"), ("effects", "{}"), ("c_s", "{:.3g}"), ("alpha_cs_h", "{:.3g}"),
           ("H", "{:.3f}"), ("V", "{:.3f}"), ("n", "{:.5f}"), ("a_station", "{:.2f}"),
           ("a_station_no_band", "{:.2f}"), ("a_reach", "{:.2f}"), ("u_prime", "{:.3f}"), ("layers", "{}")]


def paper_points(c_rough, q, s0=0.01):
    """(alpha, n, a/v*) of the paper for C_rough and q: Table 2 rows and the
    Table 1 row (alpha = 0.01), n from E8 with the paper's H."""
    pts = []
    for name, alpha in (("table2_calibration.csv", None), ("table1_calibration.csv", 0.01)):
        with open(ROOT / "cases" / "reference" / name) as fh:
            for r in csv.DictReader(fh):
                r = {k: float(v) for k, v in r.items()}
                if abs(r["c_rough"] - c_rough) > 1e-12 or abs(r["q_m2s"] - q) > 1e-12:
                    continue
                h = r["depth_m"]
                a = r.get("a_over_u_star", r.get("a_ms", math.nan) / r["u_star_ms"])
                pts.append((r.get("alpha", alpha), h ** (2 / 3) * s0 ** 0.5 / (q / h), a))
    return sorted(pts)


def plot(rows, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    ref = paper_points(rows[0]["c_rough"], rows[0]["q"])
    for ax, k in ((a1, 1), (a2, 2)):
        ax.plot([p[0] for p in ref], [p[k] for p in ref], "ks-", label="paper")
    groups = {}
    for r in rows:
        label = r["effects"] if r["effects"] != "-" else "no regularisation"
        if abs(r["c_s"] / r["c_s_default"] - 1) > 1e-6:
            label += f", c_s x {r['c_s'] / r['c_s_default']:g}"
        groups.setdefault(label, []).append(r)
    for label, rs in groups.items():
        rs = sorted(rs, key=lambda r: r["alpha"])
        a1.plot([r["alpha"] for r in rs], [r["n"] for r in rs], "o-" if len(rs) > 1 else "o", label=label)
        a2.plot([r["alpha"] for r in rs], [r["a_station"] for r in rs], "o-" if len(rs) > 1 else "o", label=label)
    for ax, name in ((a1, "Manning n"), (a2, "a / v* (E19 fit at the station)")):
        ax.set_xscale("symlog", linthresh=1e-3)
        ax.set_xlabel("alpha")
        ax.set_ylabel(name)
    a1.legend(fontsize=7)
    fig.suptitle(f"C_rough = {rows[0]['c_rough']:g}, q = {rows[0]['q']:g} m^2/s: periodic reaches, paper's depth", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="run folders of scripts/table1.py")
    ap.add_argument("--csv"), ap.add_argument("--md"), ap.add_argument("--png")
    a = ap.parse_args(argv)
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
