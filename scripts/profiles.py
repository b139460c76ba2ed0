"""Longitudinal depth and velocity profiles of a channel run (PNG, like the paper's Figures 2 and 3).

    .venv/bin/python scripts/profiles.py RUN/profiles.h5 [--times 10 20 30] [--png profile.png]

Reads ``profiles.h5`` (plain h5py) and draws depth and depth-mean velocity
along the channel at the records nearest the given times (default: the last
record and three before it).  Prints the reach-mean depth and velocity at the
last record.
"""
import argparse
import sys

import h5py
import numpy as np


def main(path, times=None, png=None):
    try:
        with h5py.File(path, "r") as h:
            n = int(h.attrs["records"])
            t = h["time"][:n]
            x = h["x"][:]
            depth = h["depth"][:n]
            vel = h["velocity"][:n]
    except (OSError, KeyError) as exc:
        sys.stderr.write(f"profiles.py: error: {path} is not a readable mpisph profiles file: {exc}\n")
        return 2
    if n == 0:
        sys.stderr.write(f"profiles.py: error: {path} holds no records\n")
        return 2
    rows = sorted({int(np.argmin(np.abs(t - ti))) for ti in times}) if times else \
        sorted({max(0, n - 1 - k * max(1, n // 4)) for k in range(4)})
    last = n - 1
    print(f"records {n}, t = {t[0]:.3g} .. {t[last]:.3g} s, {len(x)} stations every {x[1] - x[0]:.3g} m")
    print(f"at t = {t[last]:.3g} s: mean depth {np.nanmean(depth[last]):.4g} m, "
          f"mean velocity {np.nanmean(vel[last]):.4g} m/s over the wet stations")
    if png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        for r in rows:
            a1.plot(x, depth[r], label=f"t = {t[r]:.3g} s")
            a2.plot(x, vel[r])
        a1.set_ylabel("depth (m)")
        a2.set_ylabel("mean velocity (m/s)")
        a2.set_xlabel("x along the channel (m)")
        a1.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(png, dpi=120)
        print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("profiles")
    ap.add_argument("--times", type=float, nargs="+")
    ap.add_argument("--png")
    a = ap.parse_args()
    sys.exit(main(a.profiles, a.times, a.png))
