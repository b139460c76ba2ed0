"""Longitudinal profile of a channel run as an engineer reads it (like HEC-RAS's profile plot and table).

    .venv/bin/python scripts/profiles.py RUN/profiles.h5 [--window T0 T1] [--png profile.png] [--csv stations.csv]
        [--times 10 20 30] [--target-depth H] [--target-n N] [--reach X_A X_B]

Reads ``profiles.h5`` (through mpisph.channel.read; the tables are mpisph.channel's).  Over the records with T0 <= t <= T1
(default: the last quarter of the run), per station: the time mean and the
standard deviation (the "spread", drawn as a band) of

* depth h: the liquid area per unit length of channel, sum(m / rho) / dx_bin,
  measured normal to the bed (the definition of ``profiles.h5``);
* depth-mean velocity V = sum(m vx) / sum(m), unit discharge q, and the
  Froude number Fr = V / sqrt(|g_y| h), as ``profiles.h5`` records them;
* bed elevation z_b = -x sin(theta), the datum the bed at x = 0 (x is the
  distance along the bed, theta the bed angle from the scene's gravity);
  water-surface elevation WSE = z_b + h / cos(theta); energy grade line
  EGL = WSE + V^2 / (2 g).  Their spreads are those of h and V;
* the momentum coefficient beta (profiles.h5 since 2026-12-20): it falls
  downstream while a fed channel's velocity profile is still developing.

The figure has four panels sharing x: elevations (bed, WSE with its band,
EGL; with --times, the instantaneous WSE of those records), the depth with
its band (with --target-depth, the target's normal depth; with --target-n,
the depth of 1D gradually varied flow with that Manning n from the first
wet station's depth, what a fed channel should follow), the velocity with
its band and q on a second axis, and Fr with its band and Fr = 1 (and
beta on a second axis where the file has it).
``--csv`` writes the station table; ``--reach X_A X_B`` prints the mean depth
and q over that reach against ``--target-depth`` and the inflow's q.  Stations dry throughout the window are
left out of the table and blank in the figure.
"""
import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mpisph.channel import (COLUMNS, ProfileError, bed_and_surface, bed_angle, gravity,  # noqa: E402
                            normal_depth_profile, read, station_table)


def write_csv(tab, path):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for i in range(len(tab["x_m"])):
            w.writerow([f"{tab[c][i]:.6g}" if c != "records" else int(tab[c][i]) for c in COLUMNS])


def plot(d, tab, window, nrec, png, times=(), target_depth=None, target_n=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = d["x"]
    full = {c: np.full(len(x), np.nan) for c in COLUMNS}     # blanks where dry
    idx = np.searchsorted(x, tab["x_m"])
    for c in COLUMNS:
        full[c][idx] = tab[c]
    fig, (a1, a0, a2, a3) = plt.subplots(4, 1, figsize=(9, 9.5), sharex=True, height_ratios=(2, 1.2, 1.2, 1))
    a1.plot(x, bed_and_surface(d, x, 0.0)[0], color="saddlebrown", lw=1.5, label="bed")
    a1.fill_between(x, full["wse_m"] - full["wse_sd_m"], full["wse_m"] + full["wse_sd_m"], color="tab:blue", alpha=0.25)
    a1.plot(x, full["wse_m"], color="tab:blue", label="water surface (WSE)")
    a1.plot(x, full["egl_m"], color="tab:red", ls="--", label="energy grade line (EGL)")
    for ti in times:
        r = int(np.argmin(np.abs(d["time"] - ti)))
        a1.plot(x, bed_and_surface(d, x, d["depth"][r])[1], lw=0.6, label=f"WSE at t = {d['time'][r]:.3g} s")
    a1.set_ylabel("elevation (m)")
    a1.legend(fontsize=8, loc="upper right")
    a0.fill_between(x, full["depth_m"] - full["depth_sd_m"], full["depth_m"] + full["depth_sd_m"], color="tab:blue",
                    alpha=0.25)
    a0.plot(x, full["depth_m"], color="tab:blue", label="depth h")
    if target_depth:
        a0.axhline(target_depth, color="k", lw=0.9, ls="--", label=f"target normal depth {target_depth:.4g} m")
    if target_n:
        h_gvf = target_profile(d, tab, target_n)
        if h_gvf is not None:
            a0.plot(tab["x_m"], h_gvf, color="tab:orange", lw=1.0,
                    label=f"1D gradually varied flow, n = {target_n:g}, from the first station's depth")
    a0.set_ylabel("depth (m)")
    a0.legend(fontsize=8, loc="lower right")
    a2.fill_between(x, full["velocity_m_s"] - full["velocity_sd_m_s"], full["velocity_m_s"] + full["velocity_sd_m_s"],
                    color="tab:green", alpha=0.25)
    a2.plot(x, full["velocity_m_s"], color="tab:green", label="depth-mean velocity V")
    a2.set_ylabel("V (m/s)")
    b2 = a2.twinx()
    b2.plot(x, full["q_m2_s"], color="k", lw=0.8, ls=":", label="unit discharge q")
    b2.set_ylabel("q (m²/s)")
    a2.legend(handles=a2.get_lines() + b2.get_lines(), fontsize=8, loc="lower right")
    a3.fill_between(x, full["froude"] - full["froude_sd"], full["froude"] + full["froude_sd"], color="tab:purple", alpha=0.25)
    a3.plot(x, full["froude"], color="tab:purple")
    a3.axhline(1.0, color="0.4", lw=0.8, ls="--")
    a3.set_ylabel("Froude number")
    if np.isfinite(full["beta"]).any():              # files since 2026-12-20
        b3 = a3.twinx()
        b3.plot(x, full["beta"], color="tab:brown", lw=0.9, label="momentum coefficient β")
        b3.set_ylabel("β")
        b3.legend(fontsize=8, loc="lower right")
    a3.set_xlabel("x along the bed (m)")
    fig.suptitle(f"{d['scene'].get('name', '')}: mean over t = {window[0]:.4g} .. {window[1]:.4g} s ({nrec} records), "
                 f"bands ± 1 std in time\ndepth = liquid area per unit length, Σ m/ρ / Δx, normal to the bed; "
                 f"WSE = z_b + h / cos θ; EGL = WSE + V²/2g; Fr = V / √(g h cos θ)", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def target_profile(d, tab, n):
    """The 1D gradually-varied-flow depth with Manning's n along the wet
    stations, from the first wet station's mean depth, at the run's q."""
    x = tab["x_m"]
    if len(x) < 2:
        return None
    q = float(np.nanmedian(tab["q_m2_s"]))
    theta = bed_angle(d)
    return normal_depth_profile(q, n, math.tan(theta), x, tab["depth_m"][0], gravity(d), theta)


def reach_line(d, tab, x_a, x_b, target_depth=None):
    """Mean depth and q over the stations in [x_a, x_b), against the target's
    normal depth (if given) and the inflow's q (if the scene has an inflow)."""
    sel = (tab["x_m"] >= x_a) & (tab["x_m"] < x_b)
    if not sel.any():
        return f"over {x_a:g}-{x_b:g} m: no wet station"
    h, q = float(np.mean(tab["depth_m"][sel])), float(np.mean(tab["q_m2_s"][sel]))
    out = f"over {x_a:g}-{x_b:g} m: depth {h:.4g} m"
    if target_depth:
        out += f" ({100 * (h / target_depth - 1):+.2f} % of the target's {target_depth:.4g} m)"
    out += f", q {q:.4g} m^2/s"
    q_in = d["scene"].get("inflow", {}).get("discharge_m2s") if "inflow" in d["scene"].get("effects", []) else None
    if q_in:
        out += f" ({100 * (q / q_in - 1):+.2f} % of the inflow's {q_in:g})"
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("profiles")
    ap.add_argument("--window", type=float, nargs=2, metavar=("T0", "T1"),
                    help="time window (s) of the mean and spread (default: the last quarter of the run)")
    ap.add_argument("--times", type=float, nargs="+", default=[], help="also draw the WSE of the records nearest these times")
    ap.add_argument("--target-depth", type=float, metavar="H", help="draw this normal depth (m) on the depth panel")
    ap.add_argument("--target-n", type=float, metavar="N",
                    help="draw the 1D gradually-varied-flow depth for this Manning n on the depth panel")
    ap.add_argument("--reach", type=float, nargs=2, metavar=("X_A", "X_B"),
                    help="also print the mean depth and q over [X_A, X_B) against --target-depth and the inflow's q")
    ap.add_argument("--png"), ap.add_argument("--csv")
    a = ap.parse_args(argv)
    try:
        d = read(a.profiles)
        tab, window, nrec = station_table(d, a.window)
    except ProfileError as exc:
        sys.stderr.write(f"profiles.py: error: {exc}\n")
        return 2
    wet = len(tab["x_m"])
    print(f"records {d['n']}, t = {d['time'][0]:.4g} .. {d['time'][-1]:.4g} s; window {window[0]:.4g} .. "
          f"{window[1]:.4g} s ({nrec} records); {wet} of {len(d['x'])} stations wet")
    if wet:
        print(f"over the wet stations: depth {np.mean(tab['depth_m']):.4g} m, V {np.mean(tab['velocity_m_s']):.4g} m/s, "
              f"q {np.mean(tab['q_m2_s']):.4g} m^2/s, Fr {np.mean(tab['froude']):.3g}")
    if a.reach:
        print(reach_line(d, tab, *a.reach, a.target_depth))
    if a.csv:
        write_csv(tab, a.csv)
        print(f"wrote {a.csv}")
    if a.png:
        plot(d, tab, window, nrec, a.png, a.times, a.target_depth, a.target_n)
        print(f"wrote {a.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
