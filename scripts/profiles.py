"""Longitudinal profile of a channel run as an engineer reads it (like HEC-RAS's profile plot and table).

    .venv/bin/python scripts/profiles.py RUN/profiles.h5 [--window T0 T1] [--png profile.png] [--csv stations.csv]
        [--times 10 20 30]

Reads ``profiles.h5`` (plain h5py).  Over the records with T0 <= t <= T1
(default: the last quarter of the run), per station: the time mean and the
standard deviation (the "spread", drawn as a band) of

* depth h: the liquid area per unit length of channel, sum(m / rho) / dx_bin,
  measured normal to the bed (the definition of ``profiles.h5``);
* depth-mean velocity V = sum(m vx) / sum(m), unit discharge q, and the
  Froude number Fr = V / sqrt(|g_y| h), as ``profiles.h5`` records them;
* bed elevation z_b = -x sin(theta), the datum the bed at x = 0 (x is the
  distance along the bed, theta the bed angle from the scene's gravity);
  water-surface elevation WSE = z_b + h / cos(theta); energy grade line
  EGL = WSE + V^2 / (2 g).  Their spreads are those of h and V.

The figure has three panels sharing x: elevations (bed, WSE with its band,
EGL; with --times, the instantaneous WSE of those records), the velocity
with its band and q on a second axis, and Fr with its band and Fr = 1.
``--csv`` writes the station table.  Stations dry throughout the window are
left out of the table and blank in the figure.
"""
import argparse
import csv
import json
import math
import sys
import warnings

import h5py
import numpy as np

COLUMNS = ("x_m", "bed_m", "wse_m", "wse_sd_m", "egl_m", "egl_sd_m", "depth_m", "depth_sd_m",
           "velocity_m_s", "velocity_sd_m_s", "q_m2_s", "q_sd_m2_s", "froude", "froude_sd", "records")


class ProfileError(Exception):
    """The file or the window cannot give a table (the message says why)."""


def read(path):
    try:
        with h5py.File(path, "r") as h:
            n = int(h.attrs["records"])
            out = {"n": n, "time": h["time"][:n], "x": h["x"][:], "scene": json.loads(h.attrs["scene_json"])}
            for k in ("depth", "velocity", "discharge", "froude"):
                out[k] = h[k][:n]
    except (OSError, KeyError, ValueError) as exc:
        raise ProfileError(f"{path} is not a readable mpisph profiles file: {exc}") from None
    if n == 0:
        raise ProfileError(f"{path} holds no records")
    return out


def bed_angle(d):
    """theta, the bed's angle below the horizontal, from the scene's gravity."""
    gx, gy = d["scene"]["physics"]["gravity_m_s2"]
    return math.atan2(gx, -gy)


def bed_and_surface(d, x, depth):
    """(z_b, WSE) at stations x for depths normal to the bed (see the module doc)."""
    theta = bed_angle(d)
    bed = -x * math.sin(theta)
    return bed, bed + depth / math.cos(theta)


def station_table(d, window=None):
    """Per-station means and spreads over the window (see the module doc): a
    dict of arrays named as COLUMNS (dry stations dropped), and the window used."""
    t = d["time"]
    t0, t1 = window if window else (t[0] + 0.75 * (t[-1] - t[0]), t[-1])
    if not t0 <= t1:
        raise ProfileError(f"--window {t0:g} {t1:g}: T0 must not exceed T1")
    rec = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    if not rec.any():
        raise ProfileError(f"--window {t0:g} {t1:g} holds no record (records from t = {t[0]:.4g} to {t[-1]:.4g} s)")
    g, theta = math.hypot(*d["scene"]["physics"]["gravity_m_s2"]), bed_angle(d)
    h, v, q, fr = (d[k][rec] for k in ("depth", "velocity", "discharge", "froude"))
    wet = np.isfinite(h).any(0)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # stations dry for part of the window
        m = {k: np.nanmean(a, 0)[wet] for k, a in (("h", h), ("v", v), ("q", q), ("fr", fr))}
        s = {k: np.nanstd(a, 0)[wet] for k, a in (("h", h), ("v", v), ("q", q), ("fr", fr))}
        egl_sd = np.nanstd(h / math.cos(theta) + v * v / (2 * g), 0)[wet]
    x = d["x"][wet]
    bed, wse = bed_and_surface(d, x, m["h"])
    tab = dict(x_m=x, bed_m=bed, wse_m=wse, wse_sd_m=s["h"] / math.cos(theta),
               egl_m=wse + m["v"] ** 2 / (2 * g), egl_sd_m=egl_sd, depth_m=m["h"], depth_sd_m=s["h"],
               velocity_m_s=m["v"], velocity_sd_m_s=s["v"], q_m2_s=m["q"], q_sd_m2_s=s["q"],
               froude=m["fr"], froude_sd=s["fr"], records=np.isfinite(h).sum(0)[wet])
    return tab, (float(t0), float(t1)), int(rec.sum())


def write_csv(tab, path):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for i in range(len(tab["x_m"])):
            w.writerow([f"{tab[c][i]:.6g}" if c != "records" else int(tab[c][i]) for c in COLUMNS])


def plot(d, tab, window, nrec, png, times=()):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = d["x"]
    full = {c: np.full(len(x), np.nan) for c in COLUMNS}     # blanks where dry
    idx = np.searchsorted(x, tab["x_m"])
    for c in COLUMNS:
        full[c][idx] = tab[c]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, height_ratios=(2, 1.2, 1))
    a1.plot(x, bed_and_surface(d, x, 0.0)[0], color="saddlebrown", lw=1.5, label="bed")
    a1.fill_between(x, full["wse_m"] - full["wse_sd_m"], full["wse_m"] + full["wse_sd_m"], color="tab:blue", alpha=0.25)
    a1.plot(x, full["wse_m"], color="tab:blue", label="water surface (WSE)")
    a1.plot(x, full["egl_m"], color="tab:red", ls="--", label="energy grade line (EGL)")
    for ti in times:
        r = int(np.argmin(np.abs(d["time"] - ti)))
        a1.plot(x, bed_and_surface(d, x, d["depth"][r])[1], lw=0.6, label=f"WSE at t = {d['time'][r]:.3g} s")
    a1.set_ylabel("elevation (m)")
    a1.legend(fontsize=8, loc="upper right")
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
    a3.set_xlabel("x along the bed (m)")
    fig.suptitle(f"{d['scene'].get('name', '')}: mean over t = {window[0]:.4g} .. {window[1]:.4g} s ({nrec} records), "
                 f"bands ± 1 std in time\ndepth = liquid area per unit length, Σ m/ρ / Δx, normal to the bed; "
                 f"WSE = z_b + h / cos θ; EGL = WSE + V²/2g; Fr = V / √(g h cos θ)", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("profiles")
    ap.add_argument("--window", type=float, nargs=2, metavar=("T0", "T1"),
                    help="time window (s) of the mean and spread (default: the last quarter of the run)")
    ap.add_argument("--times", type=float, nargs="+", default=[], help="also draw the WSE of the records nearest these times")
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
    if a.csv:
        write_csv(tab, a.csv)
        print(f"wrote {a.csv}")
    if a.png:
        plot(d, tab, window, nrec, a.png, a.times)
        print(f"wrote {a.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
