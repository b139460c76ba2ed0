"""``mpisph design``: from a channel's discharge, slope and Manning n to the SPH
settings that reproduce it, their cost, and a ready scene file.

:func:`command` is the whole command (``mpisph.cli`` only parses): it picks
dx and the kernel from the fed-channel ladder (:data:`LADDER`) for the
tolerance asked for (:func:`choose`), prints the plain summary
(:func:`summary`; ``--verbose`` adds :func:`report`, the calibration chain
with its equation numbers, docs/method.md) and writes the scene.

Cost: the channel scene that ``--write-scene --scene-kind channel`` would
write for a length L (fed at the inflow depth ratio, run for two residence
times 2 L / V; c_s = 10 V_max, V_max = 1.3 V), priced by
:func:`mpisph.cost.estimate`, the model ``mpisph check`` prints: the two give
the same figures for the same scene.
"""
import math
import tomllib
from typing import NamedTuple

from . import calibration as cal
from .cost import SPEEDUP_2RANKS, estimate

# Ranges the paper calibrated (Table 1 and Table 2 of the source paper; cases/reference)
CALIBRATED = {"q": (1.0, 120.0), "d_a": (0.016, 0.28), "c_rough": (0.0005, 0.008), "alpha": (0.0, 0.03)}
SIMILARITY_OK = (0.7, 1.4)          # E30: how far from 1 before we warn
KS_RELIABLE = (1e-4, 0.1)           # m; E12/E31 fail badly outside (docs/method.md section 7)

# h/dx, the one model parameter the simulated Manning n is most sensitive to
# (docs/method.md section 9): settled once against Table 1 (docs/log/table1.md), where
# h = 1.2 dx gave n 11-17 % low on every row and h = 1.5 dx brings the rows to
# the paper's n
H_OVER_DX = 1.5
# the outlet buffer design writes into its channel scenes, in kernel supports (3 h);
# 0 writes none (effects.outflow, docs/log/channels.md)
OUTFLOW_BUFFER_SUPPORTS = 0
# the Courant coefficient design writes into its scenes (time.cfl; the scene default stays 0.2):
# the ladder of docs/log/accuracy_cost.md found 0.3 within the noise of every measure, 0.4 not
CFL = 0.3
# the pair loop's arithmetic design writes into its scenes (particles.pair_float; the scene default stays
# float64): the ladder of docs/log/accuracy_cost.md found float32 within the noise of every measure
PAIR_FLOAT = "float32"
SPEED_MARGIN = 1.3                  # V_max = 1.3 V sets c_s
# A subcritical channel (Froude < 1) is written with the subcritical inlet (q only) and an outlet holding the
# normal depth in a buffer of STAGE_BUFFER_SUPPORTS kernel supports (effects.inflow, effects.outflow).  Its
# fastest signal is the gravity wave V + sqrt(g H), not V: the sound speed is set by
# SIGNAL_MARGIN x (V + sqrt(g H)) where that exceeds SPEED_MARGIN x V (docs/rivers.md, the sound-speed ladder).
STAGE_BUFFER_SUPPORTS = 2
SIGNAL_MARGIN = 1.0


# What the fed channels of docs/log/channels.md showed (2026-12-20/23), printed with every design
CHANNEL_READINGS = ("within 0.5 % of n from 30-50 m below the inlet at D_a 0.27 (rough and smooth), "
                    "within 0.8 % from about 110 m at D_a 0.2, and at D_a 0.1 within 0.5 % over 100-270 m as "
                    "a 40 s mean, with long waves of 8-12 % in depth passing; at D_a 0.068 2.0 % low over "
                    "100-370 m of a 400 m channel as a 40 s mean at 170 s, its velocity profile still settling")


def cost(d, length_m, st=None, inflow_ratio=1.0):
    """Particles, simulated time, dt, steps and hours (1 core, 2 ranks) of the
    designed channel of length L (with the kernel and h/dx of the settings
    ``st`` of :func:`plan`, if given): :func:`mpisph.cost.estimate` of its scene."""
    from .scene import from_dict
    model = dict(kernel=st["kernel"], h_over_dx=st["h_over_dx"]) if st else {}
    inflow_ratio = st.get("inflow_ratio", inflow_ratio) if st else inflow_ratio
    scene = from_dict(tomllib.loads(scene_body(d, "channel", length_m, inflow_ratio=inflow_ratio, **model)[0]),
                      "<mpisph design>")
    e = estimate(scene)
    return dict(length=length_m, particles=e["n_fluid"], t_end=scene.time.end_s, dt=e["dt"], steps=e["steps"],
                hours=e["est_seconds_1core"] / 3600.0, hours_2ranks=e["est_seconds_2ranks"] / 3600.0, c_s=e["c_s"])


def source(d):
    """Where the design's C_rough comes from, in words."""
    if d.get("c_rough_from") == "balance":
        return "the calibrated model's band balance, mpisph.calibration.c_rough_balance"
    return "E31"


def paper_warnings(d):
    """The warnings about the paper's wall: its C_rough (where it comes from
    and how far it reaches) and the E30 similarity number it was calibrated
    at; the plain summary adds them for ``--model paper``."""
    out = _c_rough_warnings(d)
    lo, hi = SIMILARITY_OK
    s = d["similarity"]
    if not lo <= s <= hi:
        kind = "too turbulent (coarse particles: the profile flattens too early)" if s > hi else \
            "too viscous-smooth (the velocity profile is steeper than the log law)"
        out.append(f"E30 similarity number C_alpha D_a / kappa = {s:.2f} is far from 1: {kind}; "
                   f"dx = {cal.dx_for_similarity(d['depth'], d['alpha']):.3g} m brings it to 1 at alpha = {d['alpha']:g}")
    return out


def _c_rough_warnings(d):
    out = []
    lo_a, hi_a = cal.BAND_FIT_RANGE["alpha"]
    lo_d, hi_d = cal.BAND_FIT_RANGE["d_a"]
    if d.get("c_rough_from") != "balance":
        out.append("the band balance gives no C_rough here (the band would not move forwards): "
                   "C_rough is E31's; calibrate with `mpisph calibrate`")
    elif not (lo_a <= d["alpha"] <= hi_a and lo_d * 0.9 <= d["d_a"] <= hi_d * 1.1):
        out.append(f"the band balance was measured at D_a {lo_d:g}-{hi_d:g} and alpha {lo_a:g}-{hi_a:g} "
                   f"(here D_a {d['d_a']:.3g}, alpha {d['alpha']:.3g}): check C_rough with `mpisph calibrate`")
    elif d["d_a"] < cal.BAND_CHECKED_D_A_MIN:
        out.append(f"D_a = {d['d_a']:.3g}: below D_a {cal.BAND_CHECKED_D_A_MIN:g} the band balance missed most "
                   f"of the reaches it was checked on (docs/log/calibrate.md); check C_rough with `mpisph calibrate`")
    for key, label in (("q", "q"), ("d_a", "D_a"), ("c_rough", "C_rough"), ("alpha", "alpha")):
        lo, hi = CALIBRATED[key]
        if not lo <= d[key] <= hi:
            out.append(f"{label} = {d[key]:.4g} is outside the range the paper calibrated [{lo:g}, {hi:g}]: "
                       f"C_rough is an extrapolation; check it with `mpisph calibrate`")
    lo, hi = KS_RELIABLE
    if not lo <= d["ks"] <= hi:
        out.append(f"E12 gives k_s = {d['ks']:.3g} m, where E31 is unreliable (it misses the paper's own "
                   f"C_rough by a factor of 2 or more there); calibrate with `mpisph calibrate`")
    return out


def report(d, lengths=(400.0, 1500.0), model="manning", st=None):
    """What ``mpisph design --verbose`` adds: the calibration chain with its
    equation numbers (docs/method.md); ``model`` is the bed of the scene it
    writes, ``st`` the kernel settings of :func:`plan`."""
    lines = [
        f"channel        q = {d['q']:g} m^2/s, Manning n = {d['n']:g}, S0 = {d['slope']:g}",
        f"normal flow    H = {d['depth']:.4g} m, V = {d['velocity']:.4g} m/s, Froude {d['froude']:.3g}, "
        f"v* = {d['u_star']:.4g} m/s (E8, E10)",
        f"particles      dx = {d['dx']:.4g} m, D_a = dx/H = {d['d_a']:.4g} (E13), alpha = {d['alpha']:.4g}, "
        f"h = {st['h_over_dx'] if st else H_OVER_DX:g} dx",
        f"similarity     C_alpha D_a / kappa = {d['similarity']:.3g} (E30; C_alpha = {cal.c_alpha(d['alpha']):.4g}, E29)",
        f"log law        k_s = {d['ks']:.3g} m (E12), a = {d['a']:.4g} m/s (E28), b = {d['b']:.4g} m/s (E23)",
        f"Manning bed    n_in = {d['manning_in']:.4g} (the target's n; mpisph.effects.manning: tau_b = rho g n^2 "
        f"|U| U / H^(1/3) per unit bed length, whatever the band next to the bed holds)"
        + ("  <- the written scene" if model == "manning" else ""),
        f"  in channels  a fed channel flows at its n only where its velocity profile has developed and 30 m "
        f"or more above the outlet (docs/log/channels.md, fed 18 % below normal depth): {CHANNEL_READINGS}; "
        f"here D_a = {d['d_a']:.3g}.  Read n there (scripts/channels.py: push and release near 0, --trend "
        f"steady) and make the channel that much longer than the reach you study",
        f"paper's wall   C_rough = {d['c_rough']:.4g} ({source(d)}, r0 = dx); "
        f"E31 (the paper's relation, C_e = {d['c_e']:g}) gives {d['c_rough_e31']:.4g}"
        + ("  <- the written scene (--model paper)" if model == "paper" else ""),
        "  with E17    C_rough gives n on periodic reaches started from a lattice; the fed channels "
        "run so far settled 8-16 % smoother in n on three rows, and one row needed 2.1-2.6 x C_rough "
        "in a channel (docs/log/developing_channel.md)",
    ]
    c0 = cost(d, lengths[0], st)
    lines.append(f"sound speed    c_s = {c0['c_s']:.4g} m/s (10 x 1.3 V), dt = {c0['dt']:.3e} s (Courant {CFL})")
    for length in lengths:
        c = cost(d, length, st)
        lines.append(f"cost {length:6.0f} m  {c['particles']:.3g} particles, {c['t_end']:.0f} s simulated "
                     f"(2 L/V), {c['steps']:.3g} steps: about {c['hours']:.3g} h on 1 core, "
                     f"{c['hours_2ranks']:.3g} h on 2 ranks (mpisph check of the channel scene says the same)")
    return "\n".join(lines)


def scene_text(d, kind="periodic", length_m=None, name=None, end_s=None, h_over_dx=H_OVER_DX, **model):
    """A ready scene (TOML) for the design: a periodic reach (default) or a
    channel with inflow, friction and outflow, headed by what it is and costs.
    ``model``: see scene_body."""
    from .scene import from_dict
    body, info = scene_body(d, kind, length_m, name, end_s, h_over_dx, **model)
    e = estimate(from_dict(tomllib.loads(body), "<mpisph design>"))
    hours = e["est_seconds_1core"] / 3600.0
    head = [
        f"# Written by mpisph design: q = {d['q']:g} m^2/s, Manning n = {d['n']:g}, S0 = {d['slope']:g}.",
        f"#   Normal depth {d['depth']:.4g} m, V = {d['velocity']:.4g} m/s (E8); dx = {d['dx']:.4g} m "
        f"(D_a = {d['d_a']:.3g}), alpha = {d['alpha']:.4g} (E30 number {d['similarity']:.3g}); "
        + (f"the Manning bed at n = {d['manning_in']:.4g}." if model.get("bed_model") == "manning"
           else f"C_rough = {d['c_rough']:.4g} ({source(d)})."),
        f"# {info}, {e['n_fluid']} fluid particles, {e['steps']} steps.",
        f"# Expected run time: about {hours:.2g} h on 1 core, {hours / SPEEDUP_2RANKS:.2g} h on 2 ranks "
        f"(mpisph check).",
    ]
    return "\n".join(head) + "\n" + body


def scene_body(d, kind="periodic", length_m=None, name=None, end_s=None, h_over_dx=H_OVER_DX,
               extra_effects=(), sound_speed_factor=10.0, friction_count="particle", kernel="gaussian",
               bed_model="paper", inflow_ratio=1.0, row_speeds=None, outflow_buffer_m=0.0, reinit_every_s=0.0):
    """(TOML text, one-line description) of the designed scene, without its header.

    For experiments on the model (scripts/paper/table1.py): ``extra_effects`` are
    appended to the effects (e.g. the density filter and the hydrostatic
    re-initialisation, docs/method.md section 4), ``sound_speed_factor`` sets
    c_s = factor x max_speed (max_speed = SPEED_MARGIN x V), ``friction_count``
    is walls.friction_count (E17 once per particle, or once per wall pair),
    ``kernel`` is particles.kernel; ``bed_model`` "paper" is E17 with the
    design's C_rough, "manning" the Manning bed (mpisph.effects.manning) with
    the design's ``manning_in``; a channel is fed at ``inflow_ratio`` times
    the normal depth (whole particle rows), and checkpoints every eighth of
    its run; ``row_speeds`` (one per inflow row) is the inflow's velocity
    profile, scaled to carry q (mpisph.channel.row_speeds); a channel's
    outlet has a buffer of ``outflow_buffer_m`` (effects.outflow; 0: none)."""
    dx, depth, v = d["dx"], d["depth"], d["velocity"]
    periodic = kind == "periodic"
    rows_in = max(1, round(inflow_ratio * depth / dx))
    u_in = d["q"] / (rows_in * dx) * (max(row_speeds) / (sum(row_speeds) / len(row_speeds)) if row_speeds else 1.0)
    v_max = SPEED_MARGIN * (v if periodic else max(v, u_in))
    subcritical = not periodic and d["froude"] < 1.0
    if subcritical:
        v_max = max(v_max, SIGNAL_MARGIN * (v + math.sqrt(9.81 * depth)))
        outflow_buffer_m = outflow_buffer_m or STAGE_BUFFER_SUPPORTS * support_of(kernel, h_over_dx, dx)
    if length_m is None:
        length_m = max(10.0, 4.0 * depth) if periodic else 400.0
    length_m = max(1, round(length_m / dx)) * dx
    if end_s is None:
        end_s = 4.0 * v / (2 * 9.81 * d["slope"]) if periodic else 2.0 * length_m / v
    name = name or (f"{'reach' if periodic else 'channel'}_q{d['q']:g}_n{d['n']:g}")
    info = f"{'Periodic reach' if periodic else 'Channel'} {length_m:g} m long, {end_s:.0f} s simulated"
    manning = bed_model == "manning"
    effects = ["pressure", "artificial_viscosity", "gravity", "lennard_jones_walls",
               "manning_friction" if manning else "friction"]
    if not periodic:
        effects += ["inflow", "outflow"]
    effects += [e for e in extra_effects if e not in effects]
    if reinit_every_s > 0 and "hydrostatic_reinit" not in effects:
        effects.append("hydrostatic_reinit")
    x0, x1 = (0.0, length_m) if periodic else (-0.5, length_m + 1.0)
    body = [
        f'name = "{name}"',
        f'description = "designed for q = {d["q"]:g}, n = {d["n"]:g}, S0 = {d["slope"]:g}"',
        "effects = [" + ", ".join(f'"{e}"' for e in effects) + "]",
        "",
        *_medium_lines(d, periodic, x0, x1, v_max, h_over_dx, kernel, sound_speed_factor, friction_count, manning,
                       top_m=max(2.5, inflow_ratio + 1.0) * d["depth"] + 1.0),
        *(_fill_lines(d, length_m) if periodic else
          _feed_lines(d, length_m, rows_in, row_speeds, outflow_buffer_m, subcritical, manning)),
        *_record_lines(name, periodic, length_m, end_s),
    ]
    if reinit_every_s > 0:
        from .scene import from_dict
        dt = estimate(from_dict(tomllib.loads("\n".join(body)), "<mpisph design>"))["dt"]     # the Courant step
        body += ["[hydrostatic_reinit]", f"period_steps = {max(1, round(reinit_every_s / dt))}", "level_weight = 0", ""]
    return "\n".join(body), info


def _medium_lines(d, periodic, x0, x1, v_max, h_over_dx, kernel, sound_speed_factor, friction_count, manning,
                  top_m):
    """[domain] (its top at ``top_m``), [particles], [physics] and [walls] of a designed scene."""
    from .scene import gravity_of_slope
    dx = d["dx"]
    gx, gy = gravity_of_slope(d["slope"])
    return [
        "[domain]",
        f"x_min_m = {x0:g}", f"x_max_m = {x1:g}", f"y_min_m = {-2 * dx:g}", f"y_max_m = {top_m:.4g}",
        f"periodic_x = {'true' if periodic else 'false'}",
        "",
        "[particles]", f"dx_m = {dx:.6g}", f"h_over_dx = {h_over_dx:g}", f'pair_float = "{PAIR_FLOAT}"',
        *([f'kernel = "{kernel}"'] if kernel != "gaussian" else []),
        "",
        "[physics]", f"gravity_m_s2 = [{gx:.7g}, {gy:.8g}]", f"alpha = {d['alpha']:.6g}",
        f"max_speed_m_s = {v_max:.4g}", f"sound_speed_factor = {sound_speed_factor:g}",
        "",
        "[walls]", f"dxc_m = {0.4 * dx:.6g}", "d0_m2_s2 = 10.0",
        f"manning_n = {d['manning_in']:.6g}" if manning else f"c_rough = {d['c_rough']:.6g}",
        *([f'friction_count = "{friction_count}"'] if friction_count != "particle" and not manning else []),
        f"segments = [[{x0:g}, 0.0, {x1:g}, 0.0]]",
        "",
    ]


def _fill_lines(d, length_m):
    """A periodic reach's lattice: whole rows to the normal depth, moving at V."""
    dx = d["dx"]
    top = 0.5 * dx + max(1, round(d["depth"] / dx)) * dx
    return ["[[fluid]]", "x_min_m = 0.0", f"x_max_m = {length_m:g}", f"y_min_m = {0.5 * dx:.6g}",
            f"y_max_m = {top:.6g}", f"vx_m_s = {d['velocity']:.4g}", ""]


def _feed_lines(d, length_m, rows_in, row_speeds, buffer_m=0.0, subcritical=False, manning=True):
    """A channel's [inflow] (rows_in rows, the row speeds if given) and [outflow] (its buffer if > 0).
    A subcritical channel: the subcritical inlet, starting at rows_in rows, the channel full at that depth
    and moving at the inlet's speed, and the outlet holding the normal depth (the Manning bed's for the
    q arriving; on the paper's wall, the design's normal depth as a fixed level)."""
    dx = d["dx"]
    start = ["[[fluid]]", "x_min_m = 0.0", f"x_max_m = {length_m:g}", f"y_min_m = {0.5 * dx:.6g}",
             f"y_max_m = {0.5 * dx + rows_in * dx:.6g}", f"vx_m_s = {d['q'] / (rows_in * dx):.4g}", ""]
    return [*(start if subcritical else []),
            "[inflow]", "x_m = 0.0", f"discharge_m2s = {d['q']:g}", f"depth_m = {rows_in * dx:.6g}",
            "bed_y_m = 0.0", f"controlled_zone_dx = {10 if d['froude'] < 1 else 0}",
            *(['control = "subcritical"'] if subcritical else []),
            *([f"row_speeds_m_s = [{', '.join(f'{v:g}' for v in row_speeds)}]"] if row_speeds else []), "",
            "[outflow]", f"x_m = {length_m:g}", *([f"buffer_m = {buffer_m:.6g}"] if buffer_m > 0 else []),
            *((['stage = "normal"'] if manning else ['stage = "level"', f"level_m = {d['depth']:.6g}"])
              if subcritical else []), ""]


def support_of(kernel, h_over_dx, dx):
    """The kernel support (m) of ``kernel`` at h = h_over_dx dx."""
    from .kernels.smoothing import KERNELS, SUPPORT_OVER_H
    return SUPPORT_OVER_H[KERNELS[kernel]] * h_over_dx * dx


def _record_lines(name, periodic, length_m, end_s):
    """[profiles], [time], [checkpoint] (a channel's: every eighth of its run) and [output]."""
    return ["[profiles]", f"interval_s = {max(0.5, round(end_s / 200, 1)):g}", "dx_m = 0.5",
            "x_start_m = 0.0", f"x_end_m = {length_m:g}", "bed_y_m = 0.0",
            f"vertical_x_m = [{0.5 * length_m if periodic else 0.75 * length_m:g}]", "",
            "[time]", f"end_s = {end_s:.4g}", f"cfl = {CFL:g}", "",
            *([] if periodic else ["[checkpoint]", f"interval_s = {end_s / 8:.4g}", ""]),
            "[output]", f'folder = "runs/{name}"', f"snapshot_interval_s = {end_s / 4:.4g}", ""]


# --- the choice of dx and kernel from the fed-channel ladder ----------------------------------------------

class Rung(NamedTuple):
    """One measured fed channel of the ladder: its settings, its n and depth
    against the target (per cent, 40 s means over 100-370 m) and its wall time
    on 2 ranks (h)."""
    name: str
    kernel: str
    h_over_dx: float
    d_a: float
    n_err_pct: float
    depth_err_pct: float
    wall_h: float


# The ladder (docs/channel_accuracy_cost.csv, read by scripts/bench/channel_ladder.py; docs/log/accuracy_cost.md
# "Fed channels"): 400 m channels fed at 0.82 H, q 7.26, n 0.026, S0 0.01, Courant 0.3, float32; M4L is the
# D_a 0.068 channel of docs/log/channels.md (float64, its reach's inflow profile). tests/test_design.py holds
# this table to the CSV.
LADDER = (
    Rung("L027_g15", "gaussian", 1.5, 0.2698, -3.23, -2.12, 0.042),
    Rung("L027_w20", "wendland_c2", 2, 0.2698, -2.72, -2.42, 0.035),
    Rung("L027_w15", "wendland_c2", 1.5, 0.2698, -6.39, -4.82, 0.035),
    Rung("L02_g15", "gaussian", 1.5, 0.2001, -5.19, -3.67, 0.107),
    Rung("L02_w20", "wendland_c2", 2, 0.2001, -5.57, -4.17, 0.076),
    Rung("L02_w15", "wendland_c2", 1.5, 0.2001, -4.29, -3.19, 0.072),
    Rung("L014_g15", "gaussian", 1.5, 0.14, -2.62, -2.17, 0.303),
    Rung("L014_w20", "wendland_c2", 2, 0.14, -2.63, -1.84, 0.207),
    Rung("L01_w20", "wendland_c2", 2, 0.0997, -1.45, -0.96, 0.576),
    Rung("M4L", "gaussian", 1.5, 0.0683, -2.01, -1.34, 5.584),
)
# the default error in n accepted: the bar the flagship channels are held to (n within 3 %, issue 45) and the
# fed channels' median bar (docs/log/channels.md)
DEFAULT_TOLERANCE_PCT = 3.0
VALIDATED_ALPHA = 0.01              # the alpha every fed channel ran at
DEFAULT_H_OVER_DX = {"gaussian": H_OVER_DX, "wendland_c2": 2.0}   # Wendland's h = 2 dx: the Gaussian's moment
WIDTH = 100                         # the plain summary's line length


def measured_range():
    """(smallest, largest) D_a of the ladder."""
    return min(r.d_a for r in LADDER), max(r.d_a for r in LADDER)


def choose(tolerance_pct, kernel=None):
    """(rung, met): the cheapest rung (by its wall time) whose n is within
    ``tolerance_pct`` of the target's, of ``kernel`` if given; when none is,
    the most accurate one and ``met`` False.  (In uniform flow the depth's
    error is 3/5 of n's, E8.)"""
    pool = [r for r in LADDER if kernel in (None, r.kernel)] or list(LADDER)
    err = lambda r: abs(r.n_err_pct)                                       # noqa: E731
    ok = [r for r in pool if err(r) <= tolerance_pct]
    if ok:
        return min(ok, key=lambda r: r.wall_h), True
    return min(pool, key=err), False


def nearest(d_a, kernel):
    """The rung nearest to ``d_a`` (in log D_a) of ``kernel`` (any kernel when it has none)."""
    pool = [r for r in LADDER if r.kernel == kernel] or list(LADDER)
    return min(pool, key=lambda r: abs(math.log(r.d_a / d_a)))


def plan(q, n, slope, tolerance_pct=DEFAULT_TOLERANCE_PCT, dx=None, alpha=None, kernel=None, h_over_dx=None,
         inflow_ratio=0.82):
    """The design and how it was chosen: (d, settings), settings holding the
    kernel, h/dx, the rung that backs them, whether it meets the tolerance,
    and the inflow depth ratio its channels are priced at."""
    alpha = VALIDATED_ALPHA if alpha is None else alpha
    depth = float(cal.normal_depth(q, n, slope))
    if dx is None:
        rung, met = choose(tolerance_pct, kernel)
        kernel = rung.kernel
        h_over_dx = h_over_dx or rung.h_over_dx
        dx = float(f"{rung.d_a * depth:.3g}")
    else:
        kernel = kernel or "gaussian"
        rung, met = nearest(dx / depth, kernel), None
    h_over_dx = h_over_dx or DEFAULT_H_OVER_DX[kernel]
    d = cal.design(q, n, slope, alpha=alpha, dx=dx)
    return d, dict(kernel=kernel, h_over_dx=h_over_dx, rung=rung, met=met, tolerance=tolerance_pct,
                   inflow_ratio=inflow_ratio)


def regime(froude):
    if froude < 1.0:
        return "subcritical (its depth is set from downstream)"
    if froude < 1.5:
        return "supercritical (set from upstream)"
    return "supercritical, above the roll-wave limit Fr 1.5 (long depth waves grow)"


def _line(label, text):
    """One summary entry, wrapped to WIDTH with its continuation indented."""
    import textwrap
    return "\n".join(textwrap.wrap(text, WIDTH, initial_indent=f"{label:<13}", subsequent_indent=" " * 13))


def plain_warnings(d, st, model):
    """One line each, with its fix."""
    out = []
    lo, hi = measured_range()
    if not lo * 0.95 <= d["d_a"] <= hi * 1.05:
        out.append(f"D_a {d['d_a']:.3g} lies outside the measured {lo:g}-{hi:g}: n may be off by more than "
                   f"the ladder's; choose dx in {lo * d['depth']:.3g}-{hi * d['depth']:.3g} m")
    if st["met"] is False:
        out.append(f"no measured rung is within {st['tolerance']:g} %: the closest is {st['rung'].name}; "
                   f"loosen --tolerance or read n in your channel")
    if d["alpha"] != VALIDATED_ALPHA:
        out.append(f"alpha {d['alpha']:g}: the fed channels were validated at alpha {VALIDATED_ALPHA:g} only; "
                   f"omit --alpha")
    if d["froude"] < 1.0:
        out.append("subcritical: the scene's inlet sets q only and its outlet holds the normal depth "
                   "(outflow.stage = \"normal\"); set outflow.stage = \"level\" or a rating curve for the "
                   "control you have downstream")
    elif d["froude"] >= 1.5:
        out.append("roll waves are physical here: read n and depth as 40 s means over 200 m or more "
                   "(scripts/channel_windows.py)")
    if model == "paper":
        out += paper_warnings(d)
    return out


def summary(d, st, lengths, model, scene_hours=None):
    """The plain summary: about ten lines of at most WIDTH characters."""
    yc = (d["q"] ** 2 / 9.81) ** (1 / 3)
    rung = st["rung"]
    backing = (f"ladder rung {rung.name} (n {rung.n_err_pct:+.1f} %, depth {rung.depth_err_pct:+.1f} % in a "
               f"400 m fed channel)")
    how = (f"chosen for --tolerance {st['tolerance']:g} % of n: {backing}" if st["met"] is not None
           else f"given; nearest measured: {backing}")
    kernel = {"gaussian": "Gaussian", "wendland_c2": "Wendland C2"}[st["kernel"]]
    c0 = cost(d, lengths[0], st)
    bed = f"Manning bed n {d['manning_in']:.4g}" if model == "manning" else \
        f"the paper's wall C_rough {d['c_rough']:.4g}"
    lines = [
        _line("channel", f"q {d['q']:g} m^2/s, Manning n {d['n']:g}, bed slope {d['slope']:g}"),
        _line("flow", f"normal depth {d['depth']:.3f} m, velocity {d['velocity']:.3f} m/s, Froude "
                      f"{d['froude']:.2f}; critical depth {yc:.3f} m: {regime(d['froude'])}"),
        _line("resolution", f"dx {d['dx']:.3g} m, {d['depth'] / d['dx']:.1f} particles across the depth "
                            f"(D_a {d['d_a']:.3g}); {how}"),
        _line("model", f"{bed}, {kernel} kernel h = {st['h_over_dx']:g} dx, alpha {d['alpha']:g}, "
                       f"sound speed {c0['c_s']:.3g} m/s"),
    ]
    costs = ", ".join(f"{c['length']:g} m {_hours(c['hours_2ranks'])}" for c in (cost(d, L, st) for L in lengths))
    scene = f"the scene written {_hours(scene_hours)}; " if scene_hours is not None else ""
    lines.append(_line("cost", f"{scene}fed channels {costs} (2 ranks, 2 L/V simulated, mpisph check)"))
    w = plain_warnings(d, st, model)
    lines += [_line("warning", x) for x in w] or [_line("warnings", "none")]
    return "\n".join(lines)


def _hours(h):
    return f"{h * 60:.0f} min" if h < 2 else f"{h:.1f} h"


# --- the command ----------------------------------------------------------------------------------------

class DesignError(Exception):
    """Bad input to ``mpisph design``: its message names the option (exit 2)."""


def _check_args(a):
    for name in ("discharge", "manning", "slope", "tolerance"):
        if not getattr(a, name) > 0:
            raise DesignError(f"--{name} must be > 0 (got {getattr(a, name)})")
    for name, v in (("dx", a.dx), ("scene-end", a.scene_end), ("h-over-dx", a.h_over_dx)):
        if v is not None and not v > 0:
            raise DesignError(f"--{name} must be > 0 (got {v})")
    for name, v in (("alpha", a.alpha), ("reinit-every", a.reinit_every), ("outflow-buffer", a.outflow_buffer)):
        if v is not None and not v >= 0:
            raise DesignError(f"--{name} must be >= 0 (got {v})")
    if not 0.2 <= a.inflow_depth_ratio <= 5:
        raise DesignError(f"--inflow-depth-ratio must lie in [0.2, 5] (got {a.inflow_depth_ratio})")


def outflow_buffer(a, d, st):
    """The outlet buffer of a designed channel (m): --outflow-buffer, or by
    default OUTFLOW_BUFFER_SUPPORTS kernel supports of the scene's kernel."""
    if a.outflow_buffer is not None:
        return a.outflow_buffer
    return OUTFLOW_BUFFER_SUPPORTS * support_of(st["kernel"], st["h_over_dx"], d["dx"])


def _row_speeds(a, d):
    """The inflow's row speeds from --inflow-profile (None without it)."""
    if not a.inflow_profile:
        return None
    from pathlib import Path
    from .channel import ProfileError, layer_profile, row_speeds
    try:
        z, u = layer_profile(Path(a.inflow_profile) / "snapshots.h5")
    except ProfileError as exc:
        raise DesignError(f"--inflow-profile: {exc}") from None
    return row_speeds(z, u, max(1, round(a.inflow_depth_ratio * d["depth"] / d["dx"])), d["dx"])


def write_scene(a, d, st):
    """Write the designed scene to --write-scene (valid, or nothing written); its 2-rank hours."""
    from pathlib import Path
    from .scene import SceneError, from_dict, load
    text = scene_text(d, a.scene_kind, a.scene_length, end_s=a.scene_end, bed_model=a.model,
                      inflow_ratio=a.inflow_depth_ratio, row_speeds=_row_speeds(a, d),
                      outflow_buffer_m=outflow_buffer(a, d, st), reinit_every_s=a.reinit_every,
                      kernel=st["kernel"], h_over_dx=st["h_over_dx"])
    path = Path(a.write_scene)
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        tmp.write_text(text)
        load(tmp)                                   # the written scene must itself be valid
        tmp.replace(path)
    except OSError as exc:
        raise DesignError(f"cannot write {path}: {exc.strerror}") from None
    except SceneError as exc:
        tmp.unlink(missing_ok=True)
        raise RuntimeError(f"the designed scene is not valid ({exc}); this is a bug") from None
    return estimate(from_dict(tomllib.loads(text), str(path)))["est_seconds_2ranks"] / 3600.0


def command(a):
    """``mpisph design``: check the options, plan, print, write the scene."""
    _check_args(a)
    d, st = plan(a.discharge, a.manning, a.slope, a.tolerance, a.dx, a.alpha, a.kernel, a.h_over_dx,
                 a.inflow_depth_ratio)
    if not (d["c_rough"] > 0 and d["c_rough"] == d["c_rough"]) and a.model == "paper":
        raise DesignError(f"neither the band balance nor E31 gives a positive C_rough for q = {a.discharge}, "
                          f"n = {a.manning}, S0 = {a.slope} at dx = {d['dx']:.3g} m")
    hours = write_scene(a, d, st) if a.write_scene else None
    print(summary(d, st, a.lengths, a.model, hours))
    if a.verbose:
        print("\n" + report(d, a.lengths, a.model, st))
    if a.write_scene:
        print(_line("scene", f"{a.write_scene} (mpisph check {a.write_scene}; then mpisph run --ranks 2 "
                             f"{a.write_scene})"))
    return 0
