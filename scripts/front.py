"""Surge front of a dam-break run against Martin & Moyce (1952).

    .venv/bin/python scripts/front.py RUN/snapshots.h5 [--a 0.25] [--png front.png]

Reads the particle snapshots (mpisph.readers), takes the front as the largest x of
any fluid particle measured from the left wall (x = 0), and prints
T = t sqrt(2g/a), Z = x/a, the reference Z and the relative error.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mpisph import readers, reference  # noqa: E402


def front_history(path):
    snaps = readers.snapshots(path, ("x",))
    t = [t for t, _ in snaps]
    xf = [float(s["x"].max()) if len(s["x"]) else np.nan for _, s in snaps]
    return np.array(t), np.array(xf)


def main(path, a=0.25, png=None):
    try:
        t, xf = front_history(path)
    except (OSError, KeyError) as exc:
        sys.stderr.write(f"front.py: error: cannot read snapshots from {path}: {exc}\n")
        return 2
    if len(t) < 2:
        sys.stderr.write(f"front.py: error: {path} holds fewer than 2 snapshots\n")
        return 2
    T, Zr, Zs, err = reference.surge_front(t, xf, a)
    print(f"{'T':>6} {'Z ref':>7} {'Z sim':>7} {'error':>7}")
    for row in zip(T, Zr, Zs, err):
        print(f"{row[0]:6.3f} {row[1]:7.3f} {row[2]:7.3f} {100 * row[3]:+6.1f}%")
    if len(err):
        print(f"max |error| {100 * np.abs(err).max():.1f} %  (Martin & Moyce 1952, n^2 = 2)")
    if png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.plot(t * np.sqrt(2 * 9.81 / a), xf / a, "-", label="mpisph")
        ax.plot(reference.MARTIN_MOYCE_T, reference.MARTIN_MOYCE_Z, "o", label="Martin & Moyce 1952")
        ax.plot(reference.KOSHIZUKA_OKA_T, reference.KOSHIZUKA_OKA_Z, "s", mfc="none", label="Koshizuka & Oka 1996")
        ax.set_xlabel("T = t sqrt(2g/a)")
        ax.set_ylabel("Z = x/a")
        ax.legend()
        fig.tight_layout()
        fig.savefig(png, dpi=120)
        print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("snapshots")
    ap.add_argument("--a", type=float, default=0.25, help="column width a (m)")
    ap.add_argument("--png", help="also draw Z(T) to this PNG file")
    args = ap.parse_args()
    sys.exit(main(args.snapshots, args.a, args.png))
