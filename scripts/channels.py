"""Fed channels against their targets: the table of docs/channels.csv and its figure.

    .venv/bin/python scripts/channels.py RUN:N_TARGET[:N_REACH] ... [--window-s 20] [--tol 0.02]
        [--csv docs/channels.csv] [--png docs/channels.png] [--keep docs/channels.csv]

Each RUN is a channel's run folder (inflow, outflow, ``profiles.h5``), or
``STATIONS.csv=SCENE.toml``, an earlier run's station table (scripts/profiles.py
--csv, over the window its docs name) with its scene,
N_TARGET the Manning n it was designed for, N_REACH (optional) the n a
periodic reach at the same coefficient and the target's normal depth gave
(``mpisph calibrate``'s first iteration, or scripts/paper/table1.py).  For each
run, over the last ``--window-s`` seconds of its records (mpisph.channel):

* the uniform reach: the longest reach ending ``--outlet-clearance`` (30 m)
  above the outlet whose 10 m sub-reaches all hold its mean depth within
  ``--tol``.  The outlet's free end pushes the water over its last 20-30 m
  (the density field's push in 10 m bins: docs/log/channels.md, 2026-12-20);
  until 2026-12-19 the reach ended 10 m above it;
* over it: the depth, the Manning n by E8 with the bed slope
  (``n_channel``) and by the energy line's slope (``n_energy``), the largest
  departure of a sub-reach's n (``spread_pct``), the change of n between
  the window's halves (``drift_pct``), and the push of the density field's
  pressure gradient as a share of the pull of gravity (``push_pct``,
  mpisph.channel.pressure_push), the push of the momentum flux's fall as a
  velocity profile flattens downstream (``release_pct``,
  mpisph.channel.momentum_release; runs recorded since 2026-12-20), and the
  n the bed's stress gives once both are counted (``n_balance`` = n_channel
  sqrt(1 + push + release)): it reads the bed's own n where the channel is
  still developing, so n_channel - n_balance is what development costs.

The scene stored in ``profiles.h5`` gives q, dx, the bed model (``manning``:
the Manning bed, coefficient its n; ``paper``: E17, coefficient C_rough;
``+reinit`` where the hydrostatic re-initialisation ran, ``+buffer`` where
the outlet had its buffer).
With ``--keep CSV``, the rows of an earlier table whose runs are not given
stay in the table (a run folder need not outlive its reading), and a given
run replaces its row.  Writes the CSV (the columns of COLUMNS) and a figure
of n_channel / n_target against D_a by model, with the reaches' n beside them.
"""
import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mpisph import calibration as cal  # noqa: E402
from mpisph.channel import (OUTLET_CLEARANCE_M, ProfileError, bed_angle, gravity,  # noqa: E402
                            momentum_release, pressure_push, read, reach_n, station_table, trend, uniform_reach)

COLUMNS = ("q_m2s", "dx_m", "d_a", "model", "coefficient", "n_target", "depth_target_m", "n_reach", "n_channel",
           "depth_channel_m", "window_s", "reach_m", "spread_pct", "n_energy", "drift_pct", "push_pct", "release_pct",
           "n_balance", "run")


def parse_spec(spec):
    parts = spec.split(":")
    if len(parts) not in (2, 3):
        raise SystemExit(f"channels.py: error: {spec!r}: expected RUN:N_TARGET[:N_REACH]")
    run, n_target = parts[0], float(parts[1])
    n_reach = float(parts[2]) if len(parts) == 3 else math.nan
    return run, n_target, n_reach


def stations_csv(path):
    """A station table written by scripts/profiles.py --csv (an earlier run's
    window means, kept in docs/), as mpisph.channel.station_table gives it."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def analyse_run(run, n_target, n_reach, window_s, tol, clearance=OUTLET_CLEARANCE_M):
    """One row of the table (a dict keyed by COLUMNS).  ``run`` is a run
    folder, or ``STATIONS.csv=SCENE.toml``: an earlier run's station table
    (its window in the CSV's name's docs) with the scene it ran."""
    if "=" in run:
        import tomllib
        table_path, scene_path = run.split("=", 1)
        tab = stations_csv(table_path)
        sc = tomllib.loads(Path(scene_path).read_text())
        gx, gy = sc["physics"]["gravity_m_s2"]
        theta, g = math.atan2(gx, -gy), math.hypot(gx, gy)
        window, halves, push, release = "see docs", None, None, None
    else:
        run = Path(run)
        d = read(run / "profiles.h5")
        sc = d["scene"]
        theta, g = bed_angle(d), gravity(d)
        t1 = float(d["time"][-1])
        window = (t1 - window_s, t1)
        tab, _, _ = station_table(d, window)
    slope = math.tan(theta)
    x_end = sc["outflow"]["x_m"] - clearance
    x_a = uniform_reach(tab, x_end, tol)
    if x_a is None:
        raise ProfileError(f"{run}: no uniform reach ends at {x_end:g} m (tolerance {tol:g})")
    r = reach_n(tab, x_a, x_end, slope, g, theta)
    if window != "see docs":
        halves = [reach_n(station_table(d, w)[0], x_a, x_end, slope, g, theta)["n_e8"]
                  for w in ((window[0], 0.5 * sum(window)), (0.5 * sum(window), window[1]))]
        push = pressure_push(d, window, x_a, x_end)
        release = momentum_release(d, window, x_a, x_end)
        window = f"{window[0]:.1f}-{window[1]:.1f}"
    q, dx = sc["inflow"]["discharge_m2s"], sc["particles"]["dx_m"]
    manning = "manning_friction" in sc["effects"]
    model = (("manning" if manning else "paper") + ("+reinit" if "hydrostatic_reinit" in sc["effects"] else "")
             + ("+buffer" if sc.get("outflow", {}).get("buffer_m", 0) > 0 else ""))
    depth_target = float(cal.normal_depth(q, n_target, slope))
    return dict(q_m2s=q, dx_m=dx, d_a=dx / depth_target, model=model,
                coefficient=sc["walls"]["manning_n" if manning else "c_rough"], n_target=n_target,
                depth_target_m=depth_target, n_reach=n_reach, n_channel=r["n_e8"], depth_channel_m=r["depth"],
                window_s=window, reach_m=f"{x_a:.0f}-{x_end:.0f}", spread_pct=100 * r["spread"],
                n_energy=r["n_energy"], drift_pct=100 * (halves[1] / halves[0] - 1) if halves else math.nan,
                push_pct=100 * push if push is not None else math.nan,
                release_pct=100 * release if release is not None else math.nan,
                n_balance=(r["n_e8"] * math.sqrt(1 + push + release)
                           if push is not None and release is not None else math.nan),
                run=str(run))


def read_csv(path):
    """The rows of a table this script wrote (COLUMNS; numbers as floats, NaN
    where empty), so that rows of runs no longer on disk can be kept."""
    text = ("model", "window_s", "reach_m", "run")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    missing = [k for k in COLUMNS if rows and k not in rows[0]]
    if missing:
        raise ProfileError(f"{path}: no column {missing[0]!r}; expected {', '.join(COLUMNS)}")
    return [{k: (r[k] if k in text else float(r[k] or "nan")) for k in COLUMNS} for r in rows]


def merge(kept, rows):
    """The kept rows, each replaced by the new row of the same run, then the new runs' rows."""
    new = {r["run"]: r for r in rows}
    out = [new.pop(r["run"], r) for r in kept]
    return out + [r for r in rows if r["run"] in new]


def write_csv(rows, path):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def plot(rows, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for model, colour in (("paper", "tab:red"), ("manning", "tab:blue"), ("manning+reinit", "tab:green"),
                          ("manning+buffer", "tab:purple")):
        sel = [r for r in rows if r["model"] == model]
        if not sel:
            continue
        da = [r["d_a"] for r in sel]
        ax.plot(da, [100 * (r["n_channel"] / r["n_target"] - 1) for r in sel], "o", color=colour,
                label=f"{model}: fed channel")
        reach = [(r["d_a"], 100 * (r["n_reach"] / r["n_target"] - 1)) for r in sel if np.isfinite(r["n_reach"])]
        if reach:
            ax.plot(*zip(*reach), "s", mfc="none", color=colour, label=f"{model}: periodic reach")
    for y in (-5, 5):
        ax.axhline(y, color="0.6", lw=0.8, ls="--")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("D_a = dx / H (target normal depth)")
    ax.set_ylabel("n / n_target - 1 (%)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def relation(rows, model="manning"):
    """The design relation n_in = r n_target (calibration.MANNING_IN_OVER_N)
    scored on the Manning channels, as used and fitted leave-one-out: each
    channel's r_i = n_in_i / n_channel_i is the ratio that would have put it
    on its target (n_channel taken proportional to n_in); leaving channel i
    out, r is the mean of the others' r_j, and channel i's error is
    n_channel_i r / n_in_i - 1.  Returns (as used, leave-one-out) lists of
    relative errors, or None with fewer than three channels of ``model``."""
    sel = [r for r in rows if r["model"] == model]
    if len(sel) < 3:
        return None
    used = [r["n_channel"] / r["n_target"] - 1 for r in sel]
    ratio = [r["coefficient"] / r["n_channel"] for r in sel]
    loo = [sel[i]["n_channel"] * np.mean(ratio[:i] + ratio[i + 1:]) / sel[i]["coefficient"] - 1
           for i in range(len(sel))]
    return used, loo


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", help="RUN:N_TARGET[:N_REACH]")
    ap.add_argument("--window-s", type=float, default=20.0, help="the last this many seconds of records (default 20)")
    ap.add_argument("--tol", type=float, default=0.02, help="uniformity of the reach's 10 m depths (default 0.02)")
    ap.add_argument("--outlet-clearance", type=float, default=OUTLET_CLEARANCE_M, metavar="M",
                    help=f"the uniform reach ends this far above the outlet (default {OUTLET_CLEARANCE_M:g} m)")
    ap.add_argument("--csv"), ap.add_argument("--png")
    ap.add_argument("--keep", metavar="CSV",
                    help="start from this table's rows (runs no longer on disk), each replaced by a run given here "
                         "of the same name; the summary, --csv and --png then cover them all")
    ap.add_argument("--trend", nargs=2, type=float, metavar=("X_A", "X_B"),
                    help="also print n over [X_A, X_B) m in each of the last eight 10 s windows (is it steady?)")
    a = ap.parse_args(argv)
    if not a.runs and not a.keep:
        ap.error("give at least one RUN:N_TARGET[:N_REACH], or --keep CSV")
    rows = []
    for spec in a.runs:
        run, n_target, n_reach = parse_spec(spec)
        try:
            r = analyse_run(run, n_target, n_reach, a.window_s, a.tol, a.outlet_clearance)
        except ProfileError as exc:
            sys.stderr.write(f"channels.py: error: {exc}\n")
            return 2
        rows.append(r)
        if a.trend and "=" not in run:
            print(f"{run}: n over {a.trend[0]:g}-{a.trend[1]:g} m in 10 s windows ending at "
                  + ", ".join(f"{t:.0f} s: {n:.5g}" for t, n in trend(read(Path(run) / "profiles.h5"), *a.trend)))
        print(f"{run}: {r['model']} {r['coefficient']:.5g}, D_a {r['d_a']:.3f}: n {r['n_channel']:.5g} against "
              f"{n_target:.5g} ({100 * (r['n_channel'] / n_target - 1):+.2f} %; energy line "
              f"{100 * (r['n_energy'] / n_target - 1):+.2f} %), depth {r['depth_channel_m']:.4g} m against "
              f"{r['depth_target_m']:.4g} ({100 * (r['depth_channel_m'] / r['depth_target_m'] - 1):+.2f} %), "
              f"reach {r['reach_m']} m, spread {r['spread_pct']:.2f} %, drift {r['drift_pct']:+.2f} %, "
              f"push {r['push_pct']:+.1f} % and release {r['release_pct']:+.1f} % of the pull, "
              f"n_balance {r['n_balance']:.5g}")
    if a.keep:
        try:
            rows = merge(read_csv(a.keep), rows)
        except (OSError, ProfileError) as exc:
            sys.stderr.write(f"channels.py: error: --keep {a.keep}: {exc}\n")
            return 2
    for model in sorted({r["model"] for r in rows if r["model"].startswith("manning")}):
        rel = relation(rows, model)
        if not rel:
            continue
        for name, err in zip(("as used (n_in = n_target)", "fitted leave-one-out (n_in = r n_target)"), rel):
            e = 100 * np.abs(err)
            print(f"{model} channels, {name}: median |n error| {np.median(e):.2f} %, worst {e.max():.2f} %")
        gap = [100 * abs(r["n_channel"] / r["n_reach"] - 1) for r in rows
               if r["model"] == model and np.isfinite(r["n_reach"])]
        if gap:
            print(f"{model} channels against their reaches: median |n gap| {np.median(gap):.2f} %, "
                  f"worst {max(gap):.2f} %")
    if a.csv:
        write_csv(rows, a.csv)
    if a.png:
        plot(rows, a.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
