"""Rivers below critical flow: four cases against their references (docs/rivers.md).

    .venv/bin/python scripts/bench/rivers.py design [--only CASE ...]
    .venv/bin/python scripts/bench/rivers.py run    [--only CASE ...] [--code DIR]
    .venv/bin/python scripts/bench/rivers.py read   [--csv docs/rivers.csv] [--png-dir docs]

The cases (their settings and readings fixed here before they ran):

* ``subcritical_uniform``: ``mpisph design --discharge 3 --manning 0.03 --slope 0.002``
  (normal depth 1.52 m, Froude 0.51), a 300 m channel that starts full to
  --inflow-depth-ratio 0.6 of the normal depth (two rows of dx = 0.41 m: 0.82 m,
  46 % below it; 0.75 gave three rows, 19 % below, short of the issue's
  20 %), the subcritical inlet and the outlet holding the
  normal depth, run to 600 s.  Read over 30-270 m as the mean of the last
  60 s: depth against the normal depth, n by E8 against 0.03.
* ``backwater_m1``: the same channel with the outlet holding 1.5 times the
  normal depth (stage "level"), run to 1800 s.  Its depth over 30 m to 10 m
  above the control, the last 270 s (M1_WINDOW_S), against gradually varied flow integrated upstream
  from the control (mpisph.channel.normal_depth_profile, RK4, x falling).
* ``hydraulic_jump``: a horizontal 40 m channel on the Manning bed
  (n = 0.012), fed supercritical at 0.2 m and Froude 3 (q = 0.840), its
  outlet holding the level that puts the jump at 15 m by gradually varied
  flow (H3 downstream from the inlet, H2 upstream from the control) and
  the momentum balance (Belanger).  Starts with the inflow's supercritical
  sheet above 15 m and the water at the outlet's level below; run to 50 s, read over the last 20 s: the toe (the
  first station past 2 m deeper than the mean of h1 and h2 predicted), h1
  over 1-3 m above the toe, h2 over 6 h2 +- 0.5 m below it; the ratio h2/h1
  against Belanger's for the h1 read, the toe's drift, the toe against
  the prediction.
* ``flood_wave``: a 200 m channel at S0 = 0.005, n = 0.03 (Froude 0.77 at the
  peak), a triangular hydrograph 1 -> 3 -> 1 m^2/s rising over 800 s (10 L / V
  at the peak is 770 s) and falling over 800 s, then held to 1800 s.  The
  peak's time at 20 m and at 170 m is the midpoint of the record times where
  q crosses 90 % of that station's peak (rising, falling); its celerity
  against the kinematic wave's 5/3 V at the peak discharge; the attenuation of
  the peak between them; the balance fluid + left - injected - initial mass
  at every record.

Each case is a scene ``runs/rivers/CASE.toml`` with ``mpisph check``'s price in
``CASE.check``; ``run`` runs them on 2 ranks x 1 thread in turn, the wall time
of each in ``CASE.wall``; ``read`` writes the CSV (case, quantity, reference,
simulated, error_pct, wall_h) and one figure per case.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from mpisph.calibration import normal_depth  # noqa: E402
from mpisph.channel import normal_depth_profile, read, reach_n, station_table  # noqa: E402
from mpisph.scene import with_settings  # noqa: E402

OUT = ROOT / "runs" / "rivers"
G = 9.81
SUB = dict(q=3.0, n=0.03, slope=0.002, length=300.0, ratio=0.6, end=600.0)
JUMP = dict(h1=0.2, froude=3.0, n=0.012, length=40.0, toe=15.0, dx=0.05, end=50.0)
FLOOD_WINDOW_S = (500.0, 1100.0)
FLOOD = dict(q_base=1.0, q_peak=3.0, n=0.03, slope=0.005, length=200.0, rise=800.0, end=1800.0,
             stations=(20.0, 170.0))
# the backwater case fills some 280 m^2 more than it starts with, and sloshes with the period of a basin
# closed at one end, 4 L / sqrt(g H) = 270 s at 2 m: it runs to 1800 s and is read over the last 270 s
M1_END_S, M1_WINDOW_S = 1800.0, 270.0
CASES = ("subcritical_uniform", "backwater_m1", "hydraulic_jump", "flood_wave")
# the sound-speed ladder: subcritical_uniform started at 0.75 of its normal depth (three rows, so that
# the inlet's speed stays under 1.3 V) with physics.max_speed_m_s (c_s = 10 x it) by the old rule, 1.3 V,
# by design's, V + sqrt(g H) (subcritical_csdesign: the first run of subcritical_uniform, at 0.75, kept),
# and at twice design's
SOUND_RATIO = 0.75
SOUND = {"subcritical_cs13v": lambda v, c: 1.3 * v, "subcritical_cs2x": lambda v, c: 2.0 * (v + c)}
COLUMNS = ("case", "quantity", "reference", "simulated", "error_pct", "wall_h")


def python():
    return str(ROOT / ".venv" / "bin" / "python")


def design_text(q, n, slope, length, end, ratio, dx=None):
    """The scene ``mpisph design`` writes for a channel (its text)."""
    tmp = OUT / "_design.toml"
    cmd = [python(), "-m", "mpisph", "design", "--discharge", str(q), "--manning", str(n), "--slope", str(slope),
           "--scene-kind", "channel", "--scene-length", str(length), "--scene-end", str(end),
           "--inflow-depth-ratio", str(ratio), "--write-scene", str(tmp)]
    if dx:
        cmd += ["--dx", str(dx)]
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    text = tmp.read_text()
    tmp.unlink()
    return text


def sequent(h1, q):
    """Belanger: h2 = h1 (sqrt(1 + 8 Fr1^2) - 1) / 2."""
    fr2 = q * q / (G * h1 ** 3)
    return 0.5 * h1 * (math.sqrt(1.0 + 8.0 * fr2) - 1.0)


def jump_position(q, n, h1, level, x_control, length_in):
    """Where the jump stands (m) between H3 from the inlet (depth h1 at 0) and
    H2 upstream from the control (depth ``level`` at x_control): the first x
    at which the subcritical depth reaches the sequent of the supercritical
    (upstream of it the supercritical flow has the more momentum); None if
    it does not."""
    x_up = np.arange(0.0, x_control, 0.05)
    sup = normal_depth_profile(q, n, 0.0, x_up, h1)
    x_dn = x_up[::-1]
    sub = normal_depth_profile(q, n, 0.0, np.r_[x_control, x_dn], level)[1:][::-1]
    for x, a, b in zip(x_up, sup, sub):
        if math.isfinite(a) and math.isfinite(b) and b >= sequent(a, q):
            return float(x)
    return None


def jump_level():
    """The outlet level that puts the jump at JUMP["toe"] (bisection on jump_position)."""
    j = JUMP
    q = j["froude"] * math.sqrt(G * j["h1"] ** 3)
    x_c = j["length"] - 2 * 2.0 * 2 * j["dx"]            # the buffer: two Wendland supports at h = 2 dx
    lo, hi = sequent(j["h1"], q) * 0.8, sequent(j["h1"], q) * 1.3
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        x = jump_position(q, j["n"], j["h1"], mid, x_c, j["length"])
        if x is None or x > j["toe"]:
            lo = mid                        # too low a level: the jump sits further down
        else:
            hi = mid
    return q, 0.5 * (lo + hi), x_c


def jump_text():
    """The hydraulic jump's scene: horizontal Manning bed, supercritical inlet, outlet level (jump_level)."""
    j = JUMP
    q, level, x_c = jump_level()
    dx, L = j["dx"], j["length"]
    h2 = sequent(j["h1"], q)
    rows = round(j["h1"] / dx)
    buffer = L - x_c
    return f"""# The hydraulic jump of docs/rivers.md (scripts/bench/rivers.py): a horizontal {L:g} m channel on the
# Manning bed (n = {j['n']:g}) fed at {j['h1']:g} m and Froude {j['froude']:g} (q = {q:.4g} m^2/s); the outlet
# holds {level:.4g} m, which puts the jump at {j['toe']:g} m by gradually varied flow and Belanger (h2 = {h2:.4g} m).
name = "hydraulic_jump"
description = "jump on a horizontal bed, Froude {j['froude']:g}"
effects = ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls", "manning_friction", "inflow", "outflow"]

[domain]
x_min_m = -0.5
x_max_m = {L + 1:g}
y_min_m = {-2 * dx:g}
y_max_m = {3 * h2 + 0.5:.4g}
periodic_x = false

[particles]
dx_m = {dx:g}
h_over_dx = 2
kernel = "wendland_c2"
pair_float = "float32"

[physics]
slope = 0.0
alpha = 0.01
max_speed_m_s = {1.3 * q / (rows * dx):.4g}
sound_speed_factor = 10

[walls]
dxc_m = {0.4 * dx:g}
d0_m2_s2 = 10.0
manning_n = {j['n']:g}
segments = [[-0.5, 0.0, {L + 1:g}, 0.0]]

[[fluid]]
x_min_m = {0.5 * dx:g}
x_max_m = {j['toe']:g}
y_min_m = {0.5 * dx:g}
y_max_m = {0.5 * dx + rows * dx:.6g}
vx_m_s = {q / (rows * dx):.4g}

[[fluid]]
x_min_m = {j['toe']:g}
x_max_m = {x_c:g}
y_min_m = {0.5 * dx:g}
y_max_m = {0.5 * dx + round(level / dx) * dx:.6g}
vx_m_s = {q / level:.4g}

[inflow]
x_m = 0.0
discharge_m2s = {q:.6g}
depth_m = {rows * dx:.6g}
bed_y_m = 0.0
controlled_zone_dx = 0

[outflow]
x_m = {L:g}
buffer_m = {buffer:.6g}
stage = "level"
level_m = {level:.6g}

[profiles]
interval_s = 0.25
dx_m = 0.25
x_start_m = 0.0
x_end_m = {L:g}
bed_y_m = 0.0
vertical_x_m = [{j['toe'] + 6 * h2:.4g}]

[time]
end_s = {j['end']:g}
cfl = 0.3

[checkpoint]
interval_s = 10

[output]
folder = "runs/rivers/hydraulic_jump"
snapshot_interval_s = 10
"""


def flood_series():
    f = FLOOD
    return [[0.0, f["q_base"]], [f["rise"], f["q_peak"]], [2 * f["rise"], f["q_base"]]]


def scene_texts():
    s, f = SUB, FLOOD
    sub = design_text(s["q"], s["n"], s["slope"], s["length"], s["end"], s["ratio"])
    h = normal_depth(s["q"], s["n"], s["slope"])
    m1 = renamed(with_settings(sub, ["outflow.stage='level'", f"outflow.level_m={1.5 * h:.6g}",
                                     f"time.end_s={M1_END_S:g}", f"checkpoint.interval_s={M1_END_S / 8:g}"],
                               "scripts/bench/rivers.py"), "backwater_m1")
    # the flood channel is designed at its peak (dx from the peak's depth), then fed the hydrograph
    flood = design_text(f["q_peak"], f["n"], f["slope"], f["length"], f["end"], 1.0)
    h_base = normal_depth(f["q_base"], f["n"], f["slope"])
    import tomllib
    dx = tomllib.loads(flood)["particles"]["dx_m"]
    rows = max(1, round(h_base / dx))
    flood = renamed(with_settings(flood, [f"inflow.depth_m={rows * dx:.6g}", "profiles.interval_s=1.0"],
                                  "scripts/bench/rivers.py"), "flood_wave")
    d = tomllib.loads(flood)
    del d["inflow"]["discharge_m2s"]
    d["inflow"]["discharge_series"] = flood_series()
    d["fluid"] = [{"x_min_m": 0.5 * dx, "x_max_m": f["length"], "y_min_m": 0.5 * dx,
                   "y_max_m": 0.5 * dx + rows * dx, "vx_m_s": f["q_base"] / (rows * dx)}]
    import tomli_w
    head = "".join(line + "\n" for line in flood.splitlines() if line.startswith("#"))
    flood = head + "# then fed the triangular hydrograph inflow.discharge_series from its base flow\n" + tomli_w.dumps(d)
    out = {"subcritical_uniform": renamed(sub, "subcritical_uniform"), "backwater_m1": m1,
           "hydraulic_jump": jump_text(), "flood_wave": flood}
    v = s["q"] / h
    start = design_text(s["q"], s["n"], s["slope"], s["length"], s["end"], SOUND_RATIO)
    for name, rule in SOUND.items():
        out[name] = renamed(with_settings(start, [f"physics.max_speed_m_s={rule(v, math.sqrt(G * h)):.4g}"],
                                          "scripts/bench/rivers.py"), name)
    return out


def renamed(text, name):
    """The scene text with its top-level name set to ``name``."""
    import re
    return re.sub(r'^name = ".*"$', f'name = "{name}"', text, count=1, flags=re.M)


def folder_key(text, name):
    import tomllib
    d = tomllib.loads(text)
    return with_settings(text, [f"output.folder='runs/rivers/{name}'"], "scripts/bench/rivers.py") \
        if d["output"]["folder"] != f"runs/rivers/{name}" else text


def design(only):
    OUT.mkdir(parents=True, exist_ok=True)
    for name, text in scene_texts().items():
        if only and name not in only:
            continue
        path = OUT / f"{name}.toml"
        path.write_text(folder_key(text, name))
        r = subprocess.run([python(), "-m", "mpisph", "check", str(path)], cwd=ROOT, capture_output=True, text=True,
                           check=True)
        (OUT / f"{name}.check").write_text(r.stdout)
        cost = [line for line in r.stdout.splitlines() if line.startswith("cost")]
        print(f"{name}: {cost[0] if cost else r.stdout}")


def run(only, code):
    env = dict(os.environ, NUMBA_NUM_THREADS="1", UCX_TLS=os.environ.get("UCX_TLS", "tcp,sm,self"),
               HYDRA_LAUNCHER="fork")
    if code:
        env["PYTHONPATH"] = str(Path(code).resolve())
    for name in CASES + tuple(SOUND):
        if only and name not in only:
            continue
        cmd = [str(ROOT / ".venv" / "bin" / "mpiexec"), "-n", "2", python(), "-m", "mpi4py", "-m", "mpisph", "run",
               str(OUT / f"{name}.toml"), "--force", "--out", str(OUT / name)]
        t0 = time.perf_counter()
        with open(OUT / f"{name}.log", "w") as log:
            rc = subprocess.run(cmd, cwd=code or ROOT, env=env, stdout=log, stderr=subprocess.STDOUT).returncode
        wall = time.perf_counter() - t0
        (OUT / f"{name}.wall").write_text(json.dumps(dict(wall_s=round(wall, 1), rc=rc, code=code or str(ROOT),
                                                          end=time.strftime("%Y-%m-%d %H:%M:%S"))) + "\n")
        print(f"{name}: rc {rc}, {wall:.0f} s")


def wall_h(name):
    return json.loads((OUT / f"{name}.wall").read_text())["wall_s"] / 3600.0


def pct(sim, ref):
    return 100.0 * (sim / ref - 1.0)


def read_subcritical(name, d):
    s = SUB
    t1 = float(d["time"][-1])
    tab = station_table(d, (t1 - 60.0, t1))[0]
    r = reach_n(tab, 0.1 * s["length"], 0.9 * s["length"], s["slope"])
    h = normal_depth(s["q"], s["n"], s["slope"])
    return [("depth_m", h, r["depth"]), ("manning_n", s["n"], r["n_e8"]), ("q_m2s", s["q"], r["q"])], tab


def read_backwater(name, d):
    s = SUB
    sc = d["scene"]
    t1 = float(d["time"][-1])
    tab = station_table(d, (t1 - M1_WINDOW_S, t1))[0]
    x_c = sc["outflow"]["x_m"] - sc["outflow"]["buffer_m"]
    level = sc["outflow"]["level_m"]
    x = tab["x_m"]
    sel = (x >= 30.0) & (x <= x_c - 10.0)
    xs = np.r_[x_c, x[sel][::-1]]
    ref = normal_depth_profile(s["q"], s["n"], s["slope"], xs, level)[1:][::-1]
    err = tab["depth_m"][sel] / ref - 1.0
    k = int(np.argmax(np.abs(err)))
    tab["gvf_m"] = np.full(len(x), np.nan)
    tab["gvf_m"][sel] = ref
    return [("depth_at_worst_station_m", float(ref[k]), float(tab["depth_m"][sel][k])),
            ("depth_mean_over_reach_m", float(np.mean(ref)), float(np.mean(tab["depth_m"][sel]))),
            ("depth_at_30m_m", float(ref[0]), float(tab["depth_m"][sel][0]))], tab


def read_jump(name, d):
    j = JUMP
    q, level, x_c = jump_level()
    h2p = sequent(j["h1"], q)
    x = d["x"]
    t = d["time"]
    rec = t >= t[-1] - 20.0 - 1e-9
    toes = []
    for row in d["depth"][rec]:
        deep = np.flatnonzero((x > 2.0) & (np.nan_to_num(row) > 0.5 * (j["h1"] + h2p)))
        toes.append(float(x[deep[0]]) if len(deep) else math.nan)
    toes = np.array(toes)
    tab = station_table(d, (float(t[-1]) - 20.0, float(t[-1])))[0]
    toe = float(np.nanmean(toes))
    xs, hs = tab["x_m"], tab["depth_m"]
    h1 = float(np.mean(hs[(xs >= toe - 3.0) & (xs < toe - 1.0)]))
    h2 = float(np.mean(hs[(xs >= toe + 6 * h2p - 0.5) & (xs < toe + 6 * h2p + 0.5)]))
    ratio_ref = sequent(h1, q) / h1
    return [("sequent_ratio_h2_h1", ratio_ref, h2 / h1),
            ("toe_drift_last_20s_m", 2 * h2p, float(np.nanmax(toes) - np.nanmin(toes))),
            ("toe_position_m", j["toe"], toe), ("h1_m", j["h1"], h1), ("h2_m", h2p, h2)], tab


def apex(t, q, window):
    """(time, q) of the apex of the two lines meeting there fitted to q(t)
    over ``window`` by least squares (the apex on a 0.5 s grid)."""
    w = (t >= window[0]) & (t <= window[1])
    best = None
    for ta in np.arange(window[0] + 50.0, window[1] - 50.0, 0.5):
        a = np.c_[np.ones(w.sum()), np.minimum(t[w] - ta, 0.0), np.maximum(t[w] - ta, 0.0)]
        c = np.linalg.lstsq(a, q[w], rcond=None)[0]
        r = float(np.sum((a @ c - q[w]) ** 2))
        if best is None or r < best[0]:
            best = (r, float(ta), float(c[0]))
    return best[1], best[2]


def read_flood(name, d):
    """The flood wave.  The reading fixed before the run (the midpoint of the
    90 % crossings of each station's q) failed: a station's q jumps by
    0.75 m^2/s from record to record.  Read after the run instead (docs/rivers.md):
    q averaged over 20 m around each station, the apex of a triangle fitted
    over FLOOD_WINDOW_S."""
    f = FLOOD
    x, t = d["x"], d["time"]
    out = []
    for xs in f["stations"]:
        sel = (x >= xs - 10.0) & (x < xs + 10.0)
        out.append(apex(t, np.nanmean(d["discharge"][:, sel], 1), FLOOD_WINDOW_S))
    (t_a, q_a), (t_b, q_b) = out
    h = normal_depth(f["q_peak"], f["n"], f["slope"])
    c_ref = 5.0 / 3.0 * f["q_peak"] / h
    b = d["balance"]
    residual = b["fluid_mass"] + b["left_mass"] - b["injected_mass"]
    closure = float(np.max(np.abs(residual - residual[0])) / residual[0])
    dist = f["stations"][1] - f["stations"][0]
    return [("peak_celerity_m_s", c_ref, dist / (t_b - t_a)), ("peak_q_downstream_over_upstream", 1.0, q_b / q_a),
            ("peak_q_upstream_m2s", f["q_peak"], q_a), ("mass_balance_max_relative", 0.0, closure)], None


def read_sound(csv_path):
    """The sound-speed ladder: c_s, the depth and n errors, the spread of the
    time-mean station density over the reach (max - min, per cent of rho0),
    and the wall time, for design's c_s and the SOUND variants."""
    rows = []
    for name in ("subcritical_cs13v", "subcritical_csdesign", "subcritical_cs2x"):
        if not (OUT / f"{name}.wall").exists():
            continue
        d = read(OUT / name / "profiles.h5")
        values, tab = read_subcritical(name, d)
        t1 = float(d["time"][-1])
        rec = d["time"] >= t1 - 60.0 - 1e-9
        x = d["x"]
        sel = (x >= 0.1 * SUB["length"]) & (x < 0.9 * SUB["length"])
        rho = np.nanmean(d["density"][rec][:, sel], 0)
        sc = d["scene"]
        c_s = sc["physics"]["sound_speed_factor"] * sc["physics"]["max_speed_m_s"]
        (_, h_ref, h), (_, n_ref, n), _ = values
        rows.append(dict(case=name, c_s_m_s=f"{c_s:.4g}", depth_err_pct=f"{pct(h, h_ref):+.2f}",
                         n_err_pct=f"{pct(n, n_ref):+.2f}",
                         density_spread_pct=f"{100 * (np.nanmax(rho) - np.nanmin(rho)) / 1000.0:.3f}",
                         wall_h=f"{wall_h(name):.3f}"))
        print(rows[-1])
    if csv_path and rows:
        with open(csv_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, list(rows[0]))
            w.writeheader()
            w.writerows(rows)


READERS = {"subcritical_uniform": read_subcritical, "backwater_m1": read_backwater, "hydraulic_jump": read_jump,
           "flood_wave": read_flood}


def read_all(csv_path, png_dir):
    rows = []
    for name in CASES:
        if not (OUT / f"{name}.wall").exists():
            continue
        d = read(OUT / name / "profiles.h5")
        values, tab = READERS[name](name, d)
        for quantity, ref, sim in values:
            err = pct(sim, ref) if ref else sim * 100.0
            rows.append(dict(case=name, quantity=quantity, reference=f"{ref:.5g}", simulated=f"{sim:.5g}",
                             error_pct=f"{err:+.2f}", wall_h=f"{wall_h(name):.3f}"))
            print(f"{name:20s} {quantity:34s} ref {ref:10.5g} sim {sim:10.5g} {err:+7.2f} %")
        if png_dir:
            draw(name, d, tab, Path(png_dir) / f"rivers_{name}.png")
    if csv_path:
        with open(csv_path, "w", newline="") as fh:
            w = csv.DictWriter(fh, COLUMNS)
            w.writeheader()
            w.writerows(rows)


def bin5(x, v, width=5.0):
    """Means of v in bins of ``width`` m along x (the stations' 0.5 m alias the particle spacing)."""
    k = np.floor(x / width).astype(int)
    ok = np.isfinite(v)
    n = np.bincount(k[ok])
    keep = n > 0
    return ((np.arange(len(n)) + 0.5) * width)[keep], (np.bincount(k[ok], v[ok]) / np.maximum(n, 1))[keep]


def draw(name, d, tab, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 3.6))
    if name == "flood_wave":
        x = d["x"]
        for xs in FLOOD["stations"]:
            k = int(np.argmin(np.abs(x - xs)))
            ax.plot(d["time"], d["discharge"][:, k], label=f"q at {xs:g} m")
        if "inlet_q" in d["balance"]:
            ax.plot(d["time"], d["balance"]["inlet_q"], "k:", label="inflow q")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("q (m$^2$/s)")
    else:
        xb, hb = bin5(tab["x_m"], tab["depth_m"])
        ax.plot(xb, hb, label="SPH depth (time mean, 5 m bins)")
        if "gvf_m" in tab:
            ax.plot(tab["x_m"], tab["gvf_m"], "k--", label="GVF from the control")
        if name == "subcritical_uniform":
            ax.axhline(normal_depth(SUB["q"], SUB["n"], SUB["slope"]), color="k", ls="--", label="normal depth")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("depth (m)")
    ax.set_title(name.replace("_", " "))
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("design", "run", "read"))
    ap.add_argument("--only", nargs="+", choices=CASES + tuple(SOUND))
    ap.add_argument("--sound-csv", help="write the sound-speed ladder's table here (read)")
    ap.add_argument("--code", metavar="DIR", help="run the mpisph package of this checkout (a frozen worktree)")
    ap.add_argument("--csv", help="write the table here (read)")
    ap.add_argument("--png-dir", help="draw one figure per case here (read)")
    a = ap.parse_args(argv)
    if a.what == "design":
        design(a.only)
    elif a.what == "run":
        run(a.only, a.code)
    else:
        read_all(a.csv, a.png_dir)
        read_sound(a.sound_csv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
