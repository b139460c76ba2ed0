"""Time series of a run's probes and gauges (``probes.h5``, see mpisph/probes.py).

    .venv/bin/python scripts/probes.py RUN/probes.h5 [--png probes.png] [--csv probes.csv]

Prints, per series, its position, the number of samples, and the mean, min
and max over the run (NaN samples, a probe out of the water, left out);
draws the probes' pressure and the gauges' free-surface elevation against
time; ``--csv`` writes every series as a table, one row per sample: the
series (``probes/NAME`` or ``gauges/NAME``), t (s), and its fields (a
probe's p in Pa, vx and vy in m/s; a gauge's eta in m), blank where a
series has no such field or a sample is NaN.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mpisph import readers  # noqa: E402


def read(path):
    try:
        return readers.probes(path)
    except (OSError, KeyError, ValueError) as exc:
        raise SystemExit(f"probes.py: error: {path} is not a readable mpisph probes file: {exc}") from None


def describe(key, s):
    a = s["attrs"]
    where = f"x = {a['x_m']:g} m, y = {a['y_m']:g} m" if key.startswith("probes") else \
        f"x = {a['x_m']:g} m, y from {a['y_min_m']:g} to {a['y_max_m']:g} m"
    field, unit = ("p", "Pa") if key.startswith("probes") else ("eta", "m")
    v = s[field][np.isfinite(s[field])]
    stats = (f"{field} mean {v.mean():.5g} {unit}, min {v.min():.5g}, max {v.max():.5g} ({len(v)} wet samples)"
             if len(v) else f"{field}: no wet sample")
    t = s["time"]
    span = f"t = {t[0]:.4g} .. {t[-1]:.4g} s" if len(t) else "no samples"
    return f"{key:24s} {where}; {len(t)} samples, {span}; {stats}"


def write_csv(data, path):
    """Every series' samples as rows of one table (the module docstring)."""
    import csv
    fields = sorted({k for s in data.values() for k, v in s.items()
                     if k not in ("attrs", "time") and isinstance(v, np.ndarray) and v.shape == s["time"].shape})
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["series", "t_s", *fields])
        for key, s in data.items():
            for i, t in enumerate(s["time"]):
                vals = [s[f][i] if f in s and np.isfinite(s[f][i]) else "" for f in fields]
                w.writerow([key, f"{t:.6g}", *[f"{v:.8g}" if v != "" else "" for v in vals]])


def plot(data, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for key, s in data.items():
        name = key.split("/", 1)[1]
        if key.startswith("probes"):
            a1.plot(s["time"], s["p"], lw=0.8, label=f"{name} ({s['attrs']['x_m']:g}, {s['attrs']['y_m']:g}) m")
        else:
            a2.plot(s["time"], s["eta"], lw=0.8, label=f"{name} (x = {s['attrs']['x_m']:g} m)")
    a1.set_ylabel("pressure (Pa)")
    a2.set_ylabel("free-surface elevation y (m)")
    a2.set_xlabel("t (s)")
    for a in (a1, a2):
        if a.get_lines():
            a.legend(fontsize=8)
    fig.suptitle("probes: Shepard-normalised SPH interpolation; gauges: where the kernel sum falls through 1/2",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("probes")
    ap.add_argument("--png", help="draw the series")
    ap.add_argument("--csv", help="write every series' samples as a table")
    a = ap.parse_args(argv)
    try:
        data = read(a.probes)
    except SystemExit as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    if not data:
        sys.stderr.write(f"probes.py: error: {a.probes} holds no probe or gauge\n")
        return 2
    for key, s in data.items():
        print(describe(key, s))
    if a.csv:
        write_csv(data, a.csv)
        print(f"wrote {a.csv}")
    if a.png:
        plot(data, a.png)
        print(f"wrote {a.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
