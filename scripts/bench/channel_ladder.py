"""Accuracy against cost in fed channels: one target, rungs of D_a and kernel.

    .venv/bin/python scripts/bench/channel_ladder.py design [--only NAME ...]
    .venv/bin/python scripts/bench/channel_ladder.py run    [--only NAME ...] [--code DIR]
    .venv/bin/python scripts/bench/channel_ladder.py read   [--csv docs/channel_accuracy_cost.csv]
                                                            [--png docs/channel_accuracy_cost.png]

The target is M4L's (docs/log/channels.md): q = 7.26 m^2/s, n = 0.026,
S0 = 0.01, a channel 400 m long, run to 170 s.  Each rung is written by
``mpisph design`` as a user would write it (the Manning bed at n_in = n,
alpha 0.01, design's Courant and float32 pair loop, plug inflow at 0.82 of
the normal depth) with dx = D_a x the normal depth; only the kernel and
h/dx change between the rows of one D_a.

``design`` writes ``runs/ladder/NAME.toml`` and records ``mpisph check``'s
price of it (before the run) in ``runs/ladder/NAME.check``.  ``run`` runs the
rungs in order on 2 ranks x 1 thread, each its own ``mpiexec``, skipping the
finished ones and going on from the newest checkpoint of a stopped one; every
segment's wall time goes into ``runs/ladder/NAME.segments``.  SIGTERM stops
the rung in flight at a checkpoint (mpisph's own SIGTERM handling) and starts
no other.  ``--code DIR`` runs the package found in DIR (a frozen worktree of
the repository) instead of this checkout's.

``read`` reads each finished rung as fixed before the runs (docs/log/accuracy_cost.md,
"Fed channels"): over 100-370 m and the 40 s ending at the last record,
n by E8 and the mean depth against the target's; the drift of n over those
40 s (its 10 s windows, last against first); the wave amplitude (half the
range of the 20 m mean depth over the window, the median over the reach's
bins, in % of the reach's depth); and ``uniform_from_m``, the first station
from which every 20 m window's n (stations 10 m apart) stays within 2 % of
the reach's n up to the reach's end.
"""
import argparse
import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from mpisph import calibration as cal  # noqa: E402
from mpisph.channel import bed_angle, gravity, read, reach_n, station_table, trend  # noqa: E402

Q, N, SLOPE, LENGTH_M, END_S, RATIO, ALPHA = 7.26, 0.026, 0.01, 400.0, 170.0, 0.82, 0.01
REACH = (100.0, 370.0)
WINDOW_S = 40.0
BIN_M, BIN_STEP_M, UNIFORM_TOL = 20.0, 10.0, 0.02
KERNELS = {"g15": ("gaussian", 1.5), "w20": ("wendland_c2", 2.0), "w15": ("wendland_c2", 1.5)}
# (D_a, kernel settings), cheapest first: the order they run in
RUNGS = [(0.27, "g15"), (0.27, "w20"), (0.27, "w15"), (0.2, "g15"), (0.2, "w20"), (0.2, "w15"),
         (0.14, "g15"), (0.14, "w20"), (0.1, "g15"), (0.1, "w20"), (0.07, "w20")]
OUT = ROOT / "runs" / "ladder"
COLUMNS = ["kernel", "h_over_dx", "dx_m", "d_a", "n_target", "n", "depth_target_m", "depth_m", "wave_pct",
           "uniform_from_m", "ranks", "wall_h", "check_h", "drift_pct", "window_s", "name", "note"]
# The Gaussian rung at D_a 0.068 is M4L (docs/log/channels.md, read the same way on 2026-12-23): float64 pair
# loop, fed with its reach's velocity profile; 20 102 s on 2 ranks against check's 3.09 h; its wave amplitude and
# development station were not read in this way (its state is not in this checkout)
M4L = dict(kernel="gaussian", h_over_dx=1.5, dx_m=0.1, d_a=0.0683, n_target=0.026, n=round(0.026 * (1 - 0.0201), 6),
           depth_target_m=1.464, depth_m=round(1.46402 * (1 - 0.0134), 4), wave_pct="", uniform_from_m="", ranks=2,
           wall_h=5.584, check_h=3.09, drift_pct=0.45, window_s="129-169", name="M4L",
           note="docs/log/channels.md: float64, profile inflow")


def depth_target():
    return float(cal.normal_depth(Q, N, SLOPE))


def rungs(only=None):
    """[(name, d_a, kernel, h_over_dx, dx)] in running order."""
    out = []
    for d_a, key in RUNGS:
        kernel, hdx = KERNELS[key]
        name = f"L{d_a:g}_{key}".replace(".", "")
        if not only or name in only:
            out.append((name, d_a, kernel, hdx, float(f"{d_a * depth_target():.3g}")))
    return out


def python():
    return str(ROOT / ".venv" / "bin" / "python")


def design(only):
    OUT.mkdir(parents=True, exist_ok=True)
    for name, d_a, kernel, hdx, dx in rungs(only):
        scene = OUT / f"{name}.toml"
        cmd = [python(), "-m", "mpisph", "design", "--discharge", str(Q), "--manning", str(N), "--slope",
               str(SLOPE), "--dx", str(dx), "--alpha", str(ALPHA), "--scene-kind", "channel",
               "--inflow-depth-ratio", str(RATIO), "--scene-length", str(LENGTH_M), "--scene-end", str(END_S),
               "--kernel", kernel, "--h-over-dx", str(hdx), "--write-scene", str(scene)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        text = scene.read_text().replace(f'folder = "runs/channel_q{Q:g}_n{N:g}"', f'folder = "runs/ladder/{name}"')
        scene.write_text(text)
        check = subprocess.run([python(), "-m", "mpisph", "check", str(scene)], check=True, capture_output=True,
                               text=True).stdout
        (OUT / f"{name}.check").write_text(check)
        print(f"{name}: dx {dx:g} m, {kernel} h = {hdx:g} dx; {check_hours(name):.3g} h on 2 ranks (check)")


def check_hours(name, out=None):
    """mpisph check's price on 2 ranks (h), from the line it printed before the run."""
    out = out or OUT
    for line in (out / f"{name}.check").read_text().splitlines():
        if line.startswith("cost") and "on 2 ranks" in line:
            return _hours(line.split("on 2 ranks")[0].rsplit(",", 1)[-1])
    raise SystemExit(f"{out / name}.check: no price on 2 ranks in mpisph check's output")


def _hours(text):
    """'1.2 h', '35 min', '2.1 days' -> hours."""
    value, unit = text.split()[-2:]
    return float(value) * {"s": 1 / 3600, "min": 1 / 60, "h": 1.0, "days": 24.0, "day": 24.0}[unit]


STOP = {"now": False, "child": None}


def _on_term(signum, frame):
    STOP["now"] = True
    if STOP["child"] is not None:
        os.killpg(STOP["child"].pid, signal.SIGTERM)


def run(names, code, out=None):
    """Run the scenes ``out/NAME.toml`` of ``names`` in turn (module docstring; ``out`` default OUT)."""
    signal.signal(signal.SIGTERM, _on_term)
    env = dict(os.environ, NUMBA_NUM_THREADS="1", UCX_TLS=os.environ.get("UCX_TLS", "tcp,sm,self"),
               HYDRA_LAUNCHER="fork")
    if code:
        env["PYTHONPATH"] = str(Path(code).resolve())
    out = out or OUT
    for name in names:
        if STOP["now"]:
            break
        folder = out / name
        if (folder / "ladder_done").exists():
            continue
        go_on = folder.is_dir() and any(folder.glob("checkpoint_*.h5"))
        cmd = [str(ROOT / ".venv" / "bin" / "mpiexec"), "-n", "2", python(), "-m", "mpi4py", "-m", "mpisph",
               "run", str(out / f"{name}.toml"), "--checkpoint-wall", "900"]
        cmd += ["--restart", str(folder)] if go_on else ["--force", "--out", str(folder)]
        t0, stamp = time.perf_counter(), time.strftime("%Y-%m-%d %H:%M:%S")
        with open(out / f"{name}.log", "a") as log:
            # the working folder is the code's: `python -m` puts it first on sys.path, before PYTHONPATH
            STOP["child"] = subprocess.Popen(cmd, cwd=code or ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                                             start_new_session=True)
            rc = STOP["child"].wait()
        STOP["child"] = None
        wall = time.perf_counter() - t0
        with open(out / f"{name}.segments", "a") as seg:
            seg.write(json.dumps(dict(start=stamp, wall_s=round(wall, 1), rc=rc, restart=go_on,
                                      code=code or str(ROOT))) + "\n")
        if rc == 0 and not STOP["now"]:
            (folder / "ladder_done").write_text(f"{wall:.1f}\n")
        elif rc != 0 and not STOP["now"]:
            print(f"{name}: mpiexec exited {rc}; see {out / name}.log", file=sys.stderr)


def wall_hours(name, out=None):
    segments = ((out or OUT) / f"{name}.segments").read_text().splitlines()
    return sum(json.loads(s)["wall_s"] for s in segments) / 3600.0


def bin_series(d, x_a, x_b, t0, t1):
    """The 20 m mean depth of each record in [t0, t1] over [x_a, x_b): (records, bins)."""
    rec = (d["time"] >= t0 - 1e-9) & (d["time"] <= t1 + 1e-9)
    h = d["depth"][rec]
    edges = np.arange(x_a, x_b + 1e-9, BIN_M)
    cols = [(d["x"] >= a) & (d["x"] < b) for a, b in zip(edges[:-1], edges[1:])]
    with np.errstate(invalid="ignore"):
        return np.stack([np.nanmean(h[:, c], axis=1) for c in cols], axis=1)


def uniform_from(tab, n_reach, slope, x_end):
    """First x from which every [x, x + 20 m) window's E8 n is within 2 % of n_reach up to x_end."""
    first = math.nan
    for x in np.arange(0.0, x_end - BIN_M + 1e-9, BIN_STEP_M)[::-1]:
        sel = (tab["x_m"] >= x) & (tab["x_m"] < x + BIN_M)
        if not sel.any():
            break
        n = tab["depth_m"][sel].mean() ** (2 / 3) * math.sqrt(slope) / tab["velocity_m_s"][sel].mean()
        if abs(n / n_reach - 1) > UNIFORM_TOL:
            break
        first = float(x)
    return first


def reading(name):
    """One rung's row of the CSV (the reading fixed before the runs; module docstring)."""
    d = read(OUT / name / "profiles.h5")
    theta, g = bed_angle(d), gravity(d)
    slope = math.tan(theta)
    t1 = float(d["time"][-1])
    w = (t1 - WINDOW_S, t1)
    tab = station_table(d, w)[0]
    r = reach_n(tab, *REACH, slope, g, theta)
    tr = [n for t, n in trend(d, *REACH) if t > t1 - WINDOW_S + 1e-6]
    series = bin_series(d, *REACH, *w)
    wave = float(np.median(0.5 * (np.nanmax(series, 0) - np.nanmin(series, 0)))) / r["depth"]
    sc = d["scene"]["particles"]
    return dict(kernel=sc.get("kernel", "gaussian"), h_over_dx=sc["h_over_dx"], dx_m=sc["dx_m"],
                d_a=round(sc["dx_m"] / depth_target(), 4), n_target=N, n=round(r["n_e8"], 6),
                depth_target_m=round(depth_target(), 4), depth_m=round(r["depth"], 4),
                wave_pct=round(100 * wave, 2), uniform_from_m=uniform_from(tab, r["n_e8"], slope, REACH[1]),
                ranks=2, wall_h=round(wall_hours(name), 3), check_h=round(check_hours(name), 3),
                drift_pct=round(100 * (tr[-1] / tr[0] - 1), 2) if len(tr) > 1 else math.nan,
                window_s=f"{w[0]:.0f}-{w[1]:.0f}", name=name, note="")


def read_all(csv_path, png_path):
    rows = [reading(name) for name, *_ in rungs() if (OUT / name / "ladder_done").exists()]
    rows.append(dict(M4L))
    if csv_path:
        with open(csv_path, "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=COLUMNS)
            wr.writeheader()
            wr.writerows(rows)
    print("| rung | kernel, h/dx | dx (m) | D_a | n − target | depth − target | drift (40 s) | wave | "
          "uniform from | wall (h, 2 ranks) | check (h) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['name']} | {r['kernel']} {r['h_over_dx']:g} | {r['dx_m']:g} | {r['d_a']:.3g} | "
              f"{100 * (r['n'] / N - 1):+.2f} % | {100 * (r['depth_m'] / r['depth_target_m'] - 1):+.2f} % | "
              f"{r['drift_pct']:+.2f} % | {r['wave_pct'] or '–'} % | {r['uniform_from_m'] or '–'} m | "
              f"{r['wall_h']:.3g} | {r['check_h']:.3g} |")
    if png_path and rows:
        figure(rows, png_path)


def figure(rows, png_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for (kernel, hdx), style in ((("gaussian", 1.5), "o-"), (("wendland_c2", 2.0), "s-"),
                                 (("wendland_c2", 1.5), "^--")):
        sel = sorted((r for r in rows if r["kernel"] == kernel and r["h_over_dx"] == hdx),
                     key=lambda r: r["wall_h"])
        if not sel:
            continue
        wall = [r["wall_h"] for r in sel]
        ax[0].plot(wall, [100 * abs(r["n"] / N - 1) for r in sel], style, label=f"{kernel}, h = {hdx:g} dx")
        ax[1].plot(wall, [100 * abs(r["depth_m"] / r["depth_target_m"] - 1) for r in sel], style)
        for r, x in zip(sel, wall):
            ax[0].annotate(f"{r['d_a']:.2g}", (x, 100 * abs(r["n"] / N - 1)), fontsize=7)
    for a, what in zip(ax, ("|n − target| (%)", "|depth − normal depth| (%)")):
        a.set_xscale("log")
        a.set_xlabel("wall time on 2 ranks (h)")
        a.set_ylabel(what)
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle(f"Fed channels, q {Q:g} m²/s, n {N:g}, S0 {SLOPE:g}, {LENGTH_M:g} m: 100–370 m, "
                 f"last {WINDOW_S:g} s (labels: D_a)", fontsize=9)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)


def intervals(name):
    """(particles, wall seconds per step) of each interval between two progress
    lines of a rung's log, every segment of it (a segment's lines are cumulative
    from its start: steps / steps-per-second is its wall so far)."""
    import re
    pat = re.compile(r"\[mpisph\] (?:t|done) ([0-9.e+-]+)/\S+ s\s+step (\d+)\s+dt \S+ s\s+([0-9.]+) steps/s\s+"
                     r"([0-9.]+) M particle-steps/s")
    out, prev, step0 = [], None, None
    for line in (OUT / f"{name}.log").read_text().splitlines():
        if "fluid +" in line and "particles" in line:          # a segment starts
            prev, step0 = None, None
            m0 = re.search(r"step (\d+)\)", line)
            step0 = int(m0.group(1)) if m0 else 0
            continue
        m = pat.search(line)
        if not m or step0 is None:
            continue
        step, sps, pps = int(m.group(2)), float(m.group(3)), float(m.group(4)) * 1e6
        wall = (step - step0) / sps if sps > 0 else 0.0
        cur = (step, wall, pps * wall)
        if prev and cur[0] > prev[0] and cur[1] > prev[1]:
            ds, dw, dp = cur[0] - prev[0], cur[1] - prev[1], cur[2] - prev[2]
            out.append((dp / ds, dw / ds))
        prev = cur
    return out


def fit():
    """Per kernel setting, the least-squares line seconds-per-step = t0 + N / R
    over every interval of its finished rungs (2 ranks x 1 thread); t0 >= 0
    (where the free line crosses below zero, the line through the origin)."""
    rows = {}
    for name, d_a, kernel, hdx, dx in rungs():
        if (OUT / name / "ladder_done").exists():
            rows.setdefault((kernel, hdx), []).extend(intervals(name))
    for (kernel, hdx), pts in sorted(rows.items()):
        n, sec = np.array(pts).T
        a = np.vstack([np.ones_like(n), n]).T
        (t0, inv_r), *_ = np.linalg.lstsq(a, sec, rcond=None)
        if t0 < 0:                      # a step costs no less than nothing: the line through the origin
            t0, inv_r = 0.0, float(np.dot(n, sec) / np.dot(n, n))
        resid = sec - (t0 + inv_r * n)
        print(f"{kernel} h = {hdx:g} dx: t0 = {t0 * 1e3:.3f} ms per step, R = {1 / inv_r / 1e6:.3f} M particle-steps/s "
              f"on 2 ranks ({len(n)} intervals, N {n.min():.0f}-{n.max():.0f}, rms {np.sqrt(np.mean(resid ** 2)) * 1e3:.3f} ms)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("design", "run", "read", "fit"))
    ap.add_argument("--only", nargs="+", metavar="NAME", help="these rungs only (names as L027_g15)")
    ap.add_argument("--code", metavar="DIR", help="run the mpisph package of this checkout (a frozen worktree)")
    ap.add_argument("--csv", help="write the table here (read)")
    ap.add_argument("--png", help="draw error against wall time here (read)")
    a = ap.parse_args(argv)
    if a.what == "design":
        design(a.only)
    elif a.what == "run":
        run([name for name, *_ in rungs(a.only)], a.code)
    elif a.what == "fit":
        fit()
    else:
        read_all(a.csv, a.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
