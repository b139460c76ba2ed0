"""Experiments on why the alpha law (Table 2, E28-E29) is not reproduced:
the figures of periodic-reach runs that tell the explanations apart.

    .venv/bin/python scripts/alpha_law.py RUN_DIR [RUN_DIR ...] [--csv F] [--md F]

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
    out = dict(run=folder.name, alpha=res["alpha"], c_rough=res["c_rough"],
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="run folders of scripts/table1.py")
    ap.add_argument("--csv"), ap.add_argument("--md")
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
    return 0 if len(rows) == len(a.runs) else 1


if __name__ == "__main__":
    sys.exit(main())
