"""A long fed channel read as time means over fixed reaches (channels carrying long waves).

    .venv/bin/python scripts/channel_windows.py RUN N_TARGET [N_REACH] [--reach X_A X_B ...]
        [--windows 40 30 20 10] [--bin-m 20] [--x-from 100] [--until T]

The protocol's uniform reach (scripts/channels.py) cannot read a channel whose
depth swings by several per cent as waves pass; a mean over a fixed reach
longer than the waves and over tens of seconds can (docs/log/channels.md,
"M3 at 300 m" and "M4 at 400 m: how it is read").  From RUN/profiles.h5 it
prints, as markdown tables:

1. for each ``--reach`` (default 100 m to the outlet less 30 m, and 200 m to
   the same end), over windows of each ``--windows`` length ending at the
   run's last record: n by E8 against N_TARGET, and in brackets the mean
   depth against the target's normal depth, n against N_REACH (the periodic
   reach at the same coefficient) and the mean q;
2. n over the first reach in 10 s windows (the last eight) and its drift:
   the change over the longest window (the steadiness test is a drift within
   0.5 % over the last 40 s);
3. depth against normal depth in ``--bin-m`` bins from ``--x-from``, in the
   10 s windows of the longest window;
4. n against N_TARGET, beta, and the momentum release of each bin over the
   longest window.

``--until T`` reads the run as if it had ended at its last record at or
before T (to set a longer run's reading beside an earlier one's).
"""
import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mpisph import calibration as cal  # noqa: E402
from mpisph.channel import (OUTLET_CLEARANCE_M, ProfileError, bed_angle, bin_means, gravity,  # noqa: E402
                            momentum_release, read, reach_n, station_table, trend)


def pct(a, b):
    return 100.0 * (a / b - 1.0)


def signed(v, digits=2):
    """v with its sign, to ``digits`` decimals, never -0.00."""
    return f"{round(v, digits) or 0.0:+.{digits}f}"


def reach_table(d, reaches, windows, n_target, n_reach, depth_target):
    """Rows of table 1: one per reach, one cell per window."""
    theta, g = bed_angle(d), gravity(d)
    t1 = float(d["time"][-1])
    head = "| reach: n against the target (depth; against the reach; q) | " + " | ".join(
        f"{t1 - w:.0f}–{t1:.0f} s" for w in windows) + " |"
    lines = [head, "|---" * (len(windows) + 1) + "|"]
    for x_a, x_b in reaches:
        cells = []
        for w in windows:
            r = reach_n(station_table(d, (t1 - w, t1))[0], x_a, x_b, math.tan(theta), g, theta)
            against = f"{signed(pct(r['n_e8'], n_reach))} %" if math.isfinite(n_reach) else "–"
            cells.append(f"{signed(pct(r['n_e8'], n_target))} % ({signed(pct(r['depth'], depth_target))} %; "
                         f"{against}; {r['q']:.3f})")
        lines.append(f"| {x_a:g}–{x_b:g} m | " + " | ".join(cells) + " |")
    return lines


def bins_table(d, edges, window_s, depth_target):
    """Table 3: depth against normal depth (%) per bin, one row per 10 s window."""
    slope = math.tan(bed_angle(d))
    t1 = float(d["time"][-1])
    lines = ["| window | " + " | ".join(f"{0.5 * (a + b):g}" for a, b in zip(edges[:-1], edges[1:])) + " |",
             "|---" * len(edges) + "|"]
    for k in range(int(round(window_s / 10.0)), 0, -1):
        w = (t1 - 10.0 * k, t1 - 10.0 * (k - 1))
        b = bin_means(station_table(d, w)[0], edges, slope)
        lines.append(f"| {w[0]:.0f}–{w[1]:.0f} s | " + " | ".join(
            signed(pct(h, depth_target), 1) if math.isfinite(h) else "dry" for h in b["depth_m"]) + " |")
    return lines


def bin_n_table(d, edges, window_s, n_target):
    """Table 4: per bin over the window, n against the target, beta, release."""
    slope = math.tan(bed_angle(d))
    t1 = float(d["time"][-1])
    w = (t1 - window_s, t1)
    b = bin_means(station_table(d, w)[0], edges, slope)
    lines = [f"| bin ({w[0]:.0f}–{w[1]:.0f} s) | n against the target | beta | release (% of the pull) |",
             "|---|---|---|---|"]
    for i, (x0, x1) in enumerate(zip(edges[:-1], edges[1:])):
        if not math.isfinite(b["n_e8"][i]):
            lines.append(f"| {x0:g}–{x1:g} m | dry | – | – |")
            continue
        rel = momentum_release(d, w, x0, x1)
        beta = f"{b['beta'][i]:.3f}" if math.isfinite(b["beta"][i]) else "–"
        lines.append(f"| {x0:g}–{x1:g} m | {signed(pct(b['n_e8'][i], n_target))} % | {beta} | "
                     + (signed(100 * rel) if rel is not None else "–") + " |")
    return lines


def until(d, t_end):
    """The records ``d`` cut after the last one at or before ``t_end``."""
    keep = int(np.searchsorted(d["time"], t_end + 1e-9, side="right"))
    if keep == 0:
        raise ProfileError(f"--until {t_end:g}: the records start at {float(d['time'][0]):.1f} s")
    out = dict(d, n=keep, time=d["time"][:keep])
    for k, v in d.items():
        if isinstance(v, np.ndarray) and v.ndim == 2 and v.shape[0] == d["n"]:
            out[k] = v[:keep]
    out["impulse"] = {k: v[:keep] for k, v in d.get("impulse", {}).items()}
    out["vertical"] = [dict(p, u=p["u"][:keep], z_mean=None if p["z_mean"] is None else p["z_mean"][:keep])
                       for p in d.get("vertical", [])]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="the channel's run folder (profiles.h5)")
    ap.add_argument("n_target", type=float, help="the Manning n it was designed for")
    ap.add_argument("n_reach", type=float, nargs="?", default=math.nan,
                    help="the n of the periodic reach at the same coefficient")
    ap.add_argument("--reach", nargs=2, type=float, action="append", metavar=("X_A", "X_B"),
                    help="a fixed reach (m; repeatable; default 100 m and 200 m to the outlet less 30 m)")
    ap.add_argument("--windows", nargs="+", type=float, default=[40.0, 30.0, 20.0, 10.0],
                    help="window lengths ending at the last record (s; default 40 30 20 10)")
    ap.add_argument("--bin-m", type=float, default=20.0, help="bin length of tables 3 and 4 (m; default 20)")
    ap.add_argument("--x-from", type=float, default=100.0, help="first bin's start (m; default 100)")
    ap.add_argument("--until", type=float, metavar="T", help="read the records up to T only (s)")
    a = ap.parse_args(argv)
    try:
        d = read(Path(a.run) / "profiles.h5")
        if a.until is not None:
            d = until(d, a.until)
    except ProfileError as exc:
        sys.stderr.write(f"channel_windows.py: error: {exc}\n")
        return 2
    sc = d["scene"]
    slope = math.tan(bed_angle(d))
    x_end = sc["outflow"]["x_m"] - OUTLET_CLEARANCE_M
    reaches = a.reach or [(100.0, x_end), (200.0, x_end)]
    q = sc["inflow"]["discharge_m2s"]
    depth_target = float(cal.normal_depth(q, a.n_target, slope))
    span = float(d["time"][-1] - d["time"][0])
    windows = sorted((w for w in a.windows if w <= span + 1e-9), reverse=True)
    if not windows:
        sys.stderr.write(f"channel_windows.py: error: {a.run}: the records span {span:.1f} s, less than "
                         f"every --windows length\n")
        return 2
    edges = np.arange(a.x_from, sc["outflow"]["x_m"] + 1e-9, a.bin_m)
    print(f"{a.run}: q {q:g} m^2/s, target n {a.n_target:g}, normal depth {depth_target:.5g} m, "
          f"records {float(d['time'][0]):.1f}–{float(d['time'][-1]):.1f} s\n")
    try:
        print("\n".join(reach_table(d, reaches, windows, a.n_target, a.n_reach, depth_target)) + "\n")
        tr = trend(d, *reaches[0])
        n_w = [n for t, n in tr if t > float(d["time"][-1]) - windows[0] + 1e-6]
        drift = f"; drift over the last {windows[0]:g} s {signed(pct(n_w[-1], n_w[0]))} %" if len(n_w) > 1 else ""
        print(f"n over {reaches[0][0]:g}–{reaches[0][1]:g} m in 10 s windows ending at "
              + ", ".join(f"{t:.0f} s: {n:.5g}" for t, n in tr) + drift + "\n")
        print("Depth against normal depth (%), bins by centre (m):\n")
        print("\n".join(bins_table(d, edges, windows[0], depth_target)) + "\n")
        print("\n".join(bin_n_table(d, edges, windows[0], a.n_target)))
    except ProfileError as exc:
        sys.stderr.write(f"channel_windows.py: error: {a.run}: {exc}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
