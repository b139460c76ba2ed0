"""The paper's long channels with the Manning bed, run to the end at design's settings.

    .venv/bin/python scripts/bench/flagship.py design [--only NAME ...]
    .venv/bin/python scripts/bench/flagship.py run    [--only NAME ...] [--code DIR]
    .venv/bin/python scripts/bench/flagship.py read   [--csv docs/flagship.csv]

``design`` writes ``runs/flagship/NAME.toml`` with ``mpisph design`` at its
defaults (dx and kernel from the fed-channel ladder for the default
tolerance, alpha 0.01, fed at 0.82 of the normal depth, 2 L / V simulated)
and records ``mpisph check``'s price of it, before the run, in
``runs/flagship/NAME.check``.  ``run`` runs them on 2 ranks x 1 thread as
scripts/bench/channel_ladder.py runs its rungs (checkpoints every 15 wall
minutes, SIGTERM stops at a checkpoint, a stopped run goes on with
--restart).  ``read`` reads each as fixed before the runs
(docs/log/channels.md, "Flagship runs"): over READ_FROM_M to the outlet less
30 m and the 40 s ending at the last record, n by E8 and the mean depth
against the target's; the drift, the wave amplitude and where the flow has
developed as channel_ladder.py defines them.
"""
import argparse
import csv
import math
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts" / "bench"))
import channel_ladder as cl  # noqa: E402
from mpisph import calibration as cal  # noqa: E402
from mpisph.channel import OUTLET_CLEARANCE_M, bed_angle, gravity, read, reach_n, station_table, trend  # noqa: E402


class Case(NamedTuple):
    name: str
    q: float
    n: float
    length_m: float
    paper_depth_m: float        # the paper's reading (nan where it gives none)


SLOPE = 0.01
READ_FROM_M = 600.0             # the paper's Figure 3: uniform from about 600 m
CASES = [Case("F3_q20_n0212_950m", 20.0, 0.0212, 950.0, 2.35),
         Case("M_q20_n020_1500m", 20.0, 0.020, 1500.0, math.nan)]
OUT = ROOT / "runs" / "flagship"
COLUMNS = ["case", "length_m", "dx_m", "d_a", "kernel", "h_over_dx", "bed", "ranks", "wall_h", "check_h",
           "depth_target_m", "depth_m", "n_target", "n", "uniform_from_m", "wave_pct", "window_s",
           "paper_depth_m", "drift_pct", "reach_m"]


def cases(only=None):
    return [c for c in CASES if not only or c.name in only]


def design(only):
    OUT.mkdir(parents=True, exist_ok=True)
    for c in cases(only):
        scene = OUT / f"{c.name}.toml"
        cmd = [cl.python(), "-m", "mpisph", "design", "--discharge", str(c.q), "--manning", str(c.n), "--slope",
               str(SLOPE), "--scene-kind", "channel", "--scene-length", str(c.length_m), "--write-scene", str(scene)]
        said = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        text = scene.read_text().replace(f'folder = "runs/channel_q{c.q:g}_n{c.n:g}"', f'folder = "runs/flagship/{c.name}"')
        scene.write_text(text)
        check = subprocess.run([cl.python(), "-m", "mpisph", "check", str(scene)], check=True, capture_output=True,
                               text=True).stdout
        (OUT / f"{c.name}.design").write_text(said)
        (OUT / f"{c.name}.check").write_text(check)
        print(f"{c.name}:\n{said}\n{check}")


def run(only, code):
    """The cases, one after the other, with channel_ladder.py's runner."""
    cl.run([c.name for c in cases(only)], code, out=OUT)


def reading(c):
    d = read(OUT / c.name / "profiles.h5")
    theta, g = bed_angle(d), gravity(d)
    slope = math.tan(theta)
    t1 = float(d["time"][-1])
    w = (t1 - cl.WINDOW_S, t1)
    x_end = d["scene"]["outflow"]["x_m"] - OUTLET_CLEARANCE_M
    reach = (READ_FROM_M, x_end)
    tab = station_table(d, w)[0]
    r = reach_n(tab, *reach, slope, g, theta)
    tr = [n for t, n in trend(d, *reach) if t > t1 - cl.WINDOW_S + 1e-6]
    series = cl.bin_series(d, *reach, *w)
    wave = float(np.median(0.5 * (np.nanmax(series, 0) - np.nanmin(series, 0)))) / r["depth"]
    sc = d["scene"]["particles"]
    target = float(cal.normal_depth(c.q, c.n, SLOPE))
    return dict(case=c.name, length_m=c.length_m, dx_m=sc["dx_m"], d_a=round(sc["dx_m"] / target, 4),
                kernel=sc.get("kernel", "gaussian"), h_over_dx=sc["h_over_dx"], bed="manning", ranks=2,
                wall_h=round(cl.wall_hours(c.name, OUT), 3), check_h=round(cl.check_hours(c.name, OUT), 3),
                depth_target_m=round(target, 4), depth_m=round(r["depth"], 4), n_target=c.n, n=round(r["n_e8"], 6),
                uniform_from_m=cl.uniform_from(tab, r["n_e8"], slope, x_end), wave_pct=round(100 * wave, 2),
                window_s=f"{w[0]:.0f}-{w[1]:.0f}", paper_depth_m=c.paper_depth_m,
                drift_pct=round(100 * (tr[-1] / tr[0] - 1), 2) if len(tr) > 1 else math.nan,
                reach_m=f"{reach[0]:g}-{reach[1]:g}")


def read_all(csv_path):
    rows = [reading(c) for c in cases() if (OUT / c.name / "ladder_done").exists()]
    if csv_path:
        with open(csv_path, "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=COLUMNS)
            wr.writeheader()
            wr.writerows(rows)
    for r in rows:
        print(f"{r['case']}: D_a {r['d_a']:.3g} ({r['kernel']} h = {r['h_over_dx']:g} dx), over {r['reach_m']} m, "
              f"{r['window_s']} s: n {r['n']:.5g} ({100 * (r['n'] / r['n_target'] - 1):+.2f} % of {r['n_target']:g}), "
              f"depth {r['depth_m']:.4g} m ({100 * (r['depth_m'] / r['depth_target_m'] - 1):+.2f} % of "
              f"{r['depth_target_m']:.4g} m), drift {r['drift_pct']:+.2f} %, wave {r['wave_pct']:.2f} %, uniform "
              f"from {r['uniform_from_m']:g} m; wall {r['wall_h']:.3g} h against check's {r['check_h']:.3g} h")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("design", "run", "read"))
    ap.add_argument("--only", nargs="+", metavar="NAME")
    ap.add_argument("--code", metavar="DIR", help="run the mpisph package of this checkout (a frozen worktree)")
    ap.add_argument("--csv", help="write the table here (read)")
    a = ap.parse_args(argv)
    if a.what == "design":
        design(a.only)
    elif a.what == "run":
        run(a.only, a.code)
    else:
        read_all(a.csv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
