"""Uniform-flow analysis of a run's ``profiles.h5`` (used by scripts/uniform_flow.py
and ``mpisph calibrate``).  numpy over mpisph.readers.

1. The uniform reach: over the last ``window`` fraction of the records, the
   stations whose depth and velocity vary in time by at most ``tol_time``
   (relative range); among them, the longest run of contiguous stations
   whose time-mean depth and velocity stay within ``tol_x`` of each other
   (relative range).
2. Its depth H, velocity V (discharge-weighted: V = q / H), q, Manning n
   (E8), k_s (E12), v* (E10), D_a (E13).
3. The vertical profile at the profile station(s) inside the reach, averaged
   over the window: a and b of E19 by least squares on v = a ln(z/k_s) + b,
   z measured from the water's volume bed (``datum = "volume"``, below) or
   from the wall row (``"wall"``, the figures before 2026-12-20),
   C_e by E24 with the scene's C_rough, and the eddy viscosity: the
   parabola of E22 and the one measured from the profile's own gradient,
   nu_t = g S0 (H - z) / (dv/dz) (E20, E21).
4. On a periodic reach whose file records the wall impulses: the bed shear
   stress by wall over the window, the friction wall's share and
   tau_b / (rho g H S0) (E7; ``bed_shear``).
"""
import math
import warnings
from pathlib import Path

import numpy as np

from . import calibration as cal
from . import readers
from .readers import sound_speed_of


class AnalysisError(Exception):
    """The file cannot be analysed (unreadable, no records, no uniform reach)."""


def read(path):
    """Datasets and scene of a profiles file, the valid records only (mpisph.readers.profiles)."""
    try:
        out = readers.profiles(path)
    except (OSError, KeyError, ValueError) as exc:
        raise AnalysisError(f"{path} is not a readable mpisph profiles file ({exc})") from None
    if "density" not in out:                  # the analysis needs it (files since 2026-12-17)
        raise AnalysisError(f"{path} is not a readable mpisph profiles file (no dataset 'density')")
    if out["n"] < 1:
        raise AnalysisError(f"{path} holds no records")
    return out


def slope_and_g(scene):
    gx, gy = scene["physics"]["gravity_m_s2"]
    g = math.hypot(gx, gy)
    return gx / -gy, g              # S0 = tan(theta), |g|


def uniform_reach(depth, velocity, tol_time=0.02, tol_x=0.02):
    """(first, last+1) station indices of the uniform reach, or None.

    ``depth`` and ``velocity`` are records x stations over the window."""
    with np.errstate(invalid="ignore", divide="ignore"):
        hm, vm = np.nanmean(depth, 0), np.nanmean(velocity, 0)
        wet = np.all(np.isfinite(depth), 0) & np.all(np.isfinite(velocity), 0) & (hm > 0)
        steady = wet & (np.ptp(depth, 0) <= tol_time * hm) & (np.ptp(velocity, 0) <= tol_time * np.abs(vm))
    best = None
    ns = len(hm)
    for i in np.flatnonzero(steady):
        if best is not None and ns - i <= best[1] - best[0]:
            break
        stop = i + np.argmin(steady[i:]) if not steady[i:].all() else ns
        h, v = hm[i:stop], vm[i:stop]
        hmax, hmin = np.maximum.accumulate(h), np.minimum.accumulate(h)
        vmax, vmin = np.maximum.accumulate(v), np.minimum.accumulate(v)
        ok = ((hmax - hmin) <= tol_x * 0.5 * (hmax + hmin)) & ((vmax - vmin) <= tol_x * 0.5 * np.abs(vmax + vmin))
        length = int(np.argmin(ok)) if not ok.all() else len(ok)
        if length and (best is None or length > best[1] - best[0]):
            best = (int(i), int(i + length))
    return best


def bed_shear(d, sc, rec, s0, g):
    """The bed shear stress of a periodic reach over the records ``rec``, by wall
    (N/m^2): each wall effect's streamwise impulse increase over the bed length
    and the window's duration, sign turned so that a drag is positive, and
    the friction wall's share of their sum.  ``e7`` is their sum over the pull
    of gravity along the bed, rho g H S0 with the reach's own mass per metre
    (E7: 1 in steady uniform flow).  None without impulse records."""
    imp = d["impulse"]
    t = d["time"][rec]
    if not imp or len(t) < 2:
        return None
    dom = sc["domain"]
    length, span = dom["x_max_m"] - dom["x_min_m"], t[-1] - t[0]
    tau = {k: float(-(v[rec][-1] - v[rec][0]) / (length * span)) for k, v in imp.items()}
    with np.errstate(invalid="ignore"):
        mass_per_m = float(np.nanmean(np.nanmean(d["depth"][rec] * d["density"][rec], 1)))
    pull = mass_per_m * g * s0 / math.hypot(1.0, s0)       # rho g H sin(theta), per metre of bed
    total = sum(tau.values())
    return dict(tau=tau, total=total, pull=pull, e7=total / pull,
                friction_share=tau.get("friction_x", 0.0) / total if total else math.nan)


def fit_log_law(z, u, ks):
    """E19 by least squares: u = a ln(z / k_s) + b.  Returns (a, b, rms)."""
    A = np.stack([np.log(z / ks), np.ones_like(z)], 1)
    (a, b), *_ = np.linalg.lstsq(A, u, rcond=None)
    return float(a), float(b), float(np.sqrt(np.mean((A @ [a, b] - u) ** 2)))


DATUMS = ("volume", "wall")


def analyse(path, window=0.25, tol_time=0.02, tol_x=0.02, fit_z=(0.0, 0.9), datum="volume"):
    """The uniform-flow figures of a run, as a dict (see the module doc).

    ``datum``, the height z = 0 of E19-E23: "volume", the bottom of the
    water column whose depth is H (the station's surface minus its volume
    depth, median over the reach and the window), or "wall", the profiles'
    bed_y (the wall row).  E20-E21 take the stress at height z as the
    weight of the water above it, rho g S0 (H - z), and E22's parabola
    vanishes at z = H: both hold with z = H at the free surface, which only
    the volume datum gives.  The profile reports the other datum's a/v* too."""
    if datum not in DATUMS:
        raise ValueError(f"datum must be one of {DATUMS}, not {datum!r}")
    d = read(path)
    sc = d["scene"]
    s0, g = slope_and_g(sc)
    n = d["n"]
    k0 = min(n - 1, int(math.floor(n * (1 - window))))
    rec = slice(k0, n)
    if n - k0 < 2:
        raise AnalysisError(f"{path}: {n} records are too few for a time window (need 2 in the last "
                            f"{window:g} of the run)")
    depth, disch = d["depth"][rec], d["discharge"][rec]
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = disch / depth
    periodic = bool(sc.get("domain", {}).get("periodic_x"))
    if periodic:
        reach = _steady_reach(path, d, rec, depth, disch, window, tol_time)
    else:
        reach = uniform_reach(depth, vel, tol_time, tol_x)
    if reach is None:
        raise AnalysisError(f"{path}: no station is steady within {tol_time:g} over the last {window:g} of the run "
                            f"(t = {d['time'][k0]:.4g} .. {d['time'][-1]:.4g} s); run longer or loosen --tol-time")
    a_, b_ = reach
    H = float(np.mean(depth[:, a_:b_]))
    q = float(np.mean(disch[:, a_:b_]))
    V = q / H
    dx = sc["particles"]["dx_m"]
    n_man = float(cal.manning_n(H, V, s0))
    half = 0.5 * (d["x"][1] - d["x"][0]) if len(d["x"]) > 1 else 0.0
    out = dict(path=str(path), t0=float(d["time"][k0]), t1=float(d["time"][-1]), records=n - k0,
               x0=float(d["x"][a_] - half), x1=float(d["x"][b_ - 1] + half),
               stations=b_ - a_, depth=H, velocity=V, q=q, slope=s0, manning_n=n_man,
               ks=float(cal.ks_from_n(n_man, H, g)), u_star=float(cal.shear_velocity(H, s0, g)),
               d_a=dx / H, density=float(np.nanmean(d["density"][rec][:, a_:b_])),
               c_rough=sc["walls"]["c_rough"], alpha=sc["physics"]["alpha"], dx=dx,
               depth_time_range=float(np.max(np.ptp(depth[:, a_:b_], 0)) / H),
               velocity_x_range=float(np.ptp(np.nanmean(vel[:, a_:b_], 0)) / V))
    out["bed"] = bed_shear(d, sc, rec, s0, g) if periodic else None
    out["profile"] = vertical_profile(d, sc, rec, out, fit_z, s0, g, datum, (a_, b_))
    return out


def _steady_reach(path, d, rec, depth, disch, window, tol_time):
    """A periodic reach is uniform along x by construction: the whole reach is
    one station, and "steady" is judged on its mean velocity's trend over the
    window (a reach of a few hundred particles fluctuates by a few % about its
    mean; see cases/uniform_reach_tiny.toml).  Raises AnalysisError if not."""
    with np.errstate(invalid="ignore"):
        h_t, q_t = np.nanmean(depth, 1), np.nanmean(disch, 1)
    v_t = q_t / h_t
    t = d["time"][rec]
    trend = abs(np.polyfit(t, v_t, 1)[0]) * (t[-1] - t[0])
    if not np.all(np.isfinite(v_t)) or trend > tol_time * abs(np.mean(v_t)):
        raise AnalysisError(f"{path}: the reach's mean velocity changes by {trend:.3g} m/s "
                            f"({100 * trend / abs(np.mean(v_t)):.2g} %) over the last {window:g} of the run "
                            f"(t = {t[0]:.4g} .. {t[-1]:.4g} s), more than --tol-time {tol_time:g}: "
                            f"not steady; run longer or loosen --tol-time")
    return 0, depth.shape[1]


def volume_bed(d, rec, stations):
    """Height (m above the profiles' bed_y) of the bottom of the water column
    whose depth is the volume depth: surface - depth, the median over the
    ``stations`` slice and the records ``rec``; 0 where a file has no surface."""
    if "surface" not in d:
        return 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        z = np.nanmedian((d["surface"][rec] - d["depth"][rec])[:, stations])
    return float(z) if np.isfinite(z) else 0.0


def vertical_profile(d, sc, rec, out, fit_z, s0, g, datum="volume", reach=None):
    """The first vertical profile inside the reach [out x0, x1]: the window's
    mean u(z), its log-law fit (E19-E23) with z from ``datum`` (see
    :func:`analyse`) and eddy viscosities; None if none."""
    H, dx = out["depth"], out["dx"]
    z_bed = volume_bed(d, rec, slice(*reach) if reach else slice(None))
    shift = {"volume": z_bed, "wall": 0.0}
    for vp in d["vertical"]:
        if not out["x0"] <= vp["x"] <= out["x1"]:
            continue
        with warnings.catch_warnings():                 # empty layers above the surface
            warnings.simplefilter("ignore", RuntimeWarning)
            u = np.nanmean(vp["u"][rec], 0)
            z_wall = np.nanmean(vp["z_mean"][rec], 0) if vp["z_mean"] is not None else vp["z"]
        fits = {}
        for name, dz in shift.items():
            z = z_wall - dz
            ok = np.isfinite(u) & np.isfinite(z) & (z > fit_z[0] * H) & (z < fit_z[1] * H)
            fits[name] = (z, ok, fit_log_law(z[ok], u[ok], out["ks"]) if ok.sum() >= 2 else None)
        z, ok, fit = fits[datum]
        if fit is None:
            continue
        a, b, rms = fit
        other = fits["wall" if datum == "volume" else "volume"][2]
        prof = dict(x=vp["x"], datum=datum, z_bed=z_bed, z=z[ok].tolist(), u=u[ok].tolist(), a=a, b=b, rms=rms,
                    a_over_u_star=a / out["u_star"],
                    a_over_u_star_other=other[0] / out["u_star"] if other else math.nan)
        prof.update(log_law_terms(sc, out, z[ok], u[ok], a, b, s0, g))
        return prof
    return None


def log_law_terms(sc, out, z, u, a, b, s0, g):
    """E24's C_e, the eddy viscosities (E20-E22, measured and of the log law)
    and the viscous regime, for a profile u(z) fitted by a, b (E19)."""
    H, ks = out["depth"], out["ks"]
    r0 = sc["walls"].get("r0_over_dx", 1.0) * out["dx"]
    c_e = cal.effective_coefficient(out["c_rough"], H, s0, a, b, ks, r0, g) if out["c_rough"] > 0 else math.nan
    with np.errstate(invalid="ignore", divide="ignore"):
        dudz = np.gradient(u, z) if len(z) >= 3 else np.full(len(z), np.nan)
        nu_measured = g * s0 * (H - z) / dudz
    terms = dict(c_e=float(c_e), nu_e22=cal.eddy_viscosity(z, H, s0, a, g).tolist(),
                 nu_measured=nu_measured.tolist(),
                 nu_log_law=(cal.KAPPA * out["u_star"] * z * (1 - z / H)).tolist(),
                 u_log_law=(out["u_star"] * (np.log(z / ks) / cal.KAPPA + cal.LOG_LAW_B)).tolist())
    terms.update(viscous_regime(sc, z, nu_measured, H))
    return terms


def viscous_regime(sc, z, nu_measured, H):
    """The measured eddy viscosity against the artificial viscosity's own
    shear viscosity nu_art = alpha c_s h / 16: E4 acts on approaching pairs
    only, half of Monaghan's 2D alpha c_s h / 8 for every pair, and a
    decaying shear wave measures that (tests/test_viscosity.py, alpha 0.03-0.2).
    Returns nu_art and the median of nu_measured over 0.2 H < z < 0.8 H
    divided by it: near 1, the artificial viscosity alone carries the
    momentum above the friction band (a laminar flow, E30's viscous-smooth
    side); above 1, particle disorder carries the rest."""
    ph, pa = sc.get("physics", {}), sc.get("particles", {})
    try:
        c_s = sound_speed_of(sc)
        nu_art = ph["alpha"] * c_s * pa["h_over_dx"] * pa["dx_m"] / 16.0
    except KeyError:
        return dict(nu_artificial=math.nan, nu_ratio=math.nan)
    mid = (z > 0.2 * H) & (z < 0.8 * H) & np.isfinite(nu_measured)
    ratio = float(np.median(nu_measured[mid]) / nu_art) if mid.any() and nu_art > 0 else math.nan
    return dict(nu_artificial=float(nu_art), nu_ratio=ratio)


def band(folder, x0, x1, last=2):
    """The friction band of a run's last ``last`` snapshots over x0 <= x < x1
    (a straight bed at y = 0): per snapshot a dict of the area of water per
    metre (depth), the mean velocity, k_b (fluid particles within r0 of the
    bed x dx^2 / r0), the band's r.m.s. speed v_b and mean height z_b, its
    deficit (V - v_b) / v*, D_a, and the balance C_rough k_b <v_b^2> / (g H S0),
    which is 1 in steady uniform flow (E7 with E17; mpisph.calibration);
    on a level bed (no slope) those two are NaN."""
    folder = Path(folder)
    try:
        sc = readers.scene_of(folder / "profiles.h5")
        s0, g = slope_and_g(sc)
        dx = sc["particles"]["dx_m"]
        r0, c = sc["walls"].get("r0_over_dx", 1.0) * dx, sc["walls"]["c_rough"]
        out = []
        for t_snap, p in readers.snapshots(folder / "snapshots.h5", ("x", "y", "vx", "vy"), last):
            x, y, vx, vy = (p[k] for k in ("x", "y", "vx", "vy"))
            water = (x >= x0) & (x < x1) & (y >= 0)
            inside = water & (y < r0)
            if not inside.any():
                raise AnalysisError(f"{folder}: no fluid particle within r0 of the bed at {x0:g} <= x < {x1:g} m")
            depth = water.sum() * dx * dx / (x1 - x0)
            v, v_b2 = float(vx[water].mean()), float(np.mean(vx[inside] ** 2 + vy[inside] ** 2))
            k_b = inside.sum() * dx * dx / (r0 * (x1 - x0))
            pull = g * depth * s0                    # zero on a level bed (water at rest)
            us = math.sqrt(pull)
            out.append(dict(time=t_snap, depth=depth, velocity=v, k_b=k_b,
                            v_b=math.sqrt(v_b2), z_b=float(y[inside].mean()),
                            deficit=(v - math.sqrt(v_b2)) / us if us > 0 else math.nan, d_a=dx / depth,
                            balance=c * k_b * v_b2 / pull if pull > 0 else math.nan, c_rough=c, dx=dx,
                            slope=s0))
    except (OSError, KeyError, ValueError) as exc:
        raise AnalysisError(f"{folder} holds no readable profiles.h5 and snapshots.h5 ({exc})") from None
    if not out:
        raise AnalysisError(f"{folder}/snapshots.h5 holds no snapshots")
    return out


def text(r):
    """A readable report of :func:`analyse`'s dict."""
    lines = [
        f"file           {r['path']}  (t = {r['t0']:.4g} .. {r['t1']:.4g} s, {r['records']} records)",
        f"uniform reach  x = {r['x0']:.4g} .. {r['x1']:.4g} m ({r['stations']} stations); depth varies "
        f"{100 * r['depth_time_range']:.2g} % in time, velocity {100 * r['velocity_x_range']:.2g} % along x",
        f"flow           H = {r['depth']:.4g} m, V = {r['velocity']:.4g} m/s, q = {r['q']:.4g} m^2/s, "
        f"mean density {r['density']:.6g} kg/m^3",
        f"friction       n = {r['manning_n']:.4g} (E8), k_s = {r['ks']:.3g} m (E12), v* = {r['u_star']:.4g} m/s "
        f"(E10), D_a = {r['d_a']:.4g} (E13)",
    ]
    b = r.get("bed")
    if b:
        parts = ", ".join(f"{k.replace('_x', '')} {v:.4g}" for k, v in b["tau"].items())
        lines.append(f"bed shear      tau_b = {b['total']:.4g} N/m^2 ({parts}); friction share {b['friction_share']:.3g}; "
                     f"tau_b / (rho g H S0) = {b['e7']:.4g} (E7)")
    p = r.get("profile")
    if p:
        lines.append(f"log law E19    at x = {p['x']:g} m: a = {p['a']:.4g} m/s, b = {p['b']:.4g} m/s "
                     f"(rms {p['rms']:.3g} m/s over {len(p['z'])} layers), a/v* = {p['a_over_u_star']:.3g} "
                     f"(theory 1/kappa = 2.5), C_e = {p['c_e']:.3g} (E24, E25)")
        other = "wall" if p["datum"] == "volume" else "volume"
        lines.append(f"               z from the {p['datum']} datum ({p['z_bed']:.3g} m above the wall row for "
                     f"the volume bed); from the {other} datum a/v* = {p['a_over_u_star_other']:.3g}")
        if math.isfinite(p.get("nu_ratio", math.nan)):
            lines.append(f"eddy viscosity at mid-depth (0.2-0.8 H) {p['nu_ratio']:.3g} x alpha c_s h / 16 = "
                         f"{p['nu_artificial']:.3g} m^2/s, E4's own (near 1: the artificial viscosity alone)")
    else:
        lines.append("log law E19    no vertical profile station inside the uniform reach")
    return "\n".join(lines)


def plot(r, png):
    """Vertical velocity and eddy-viscosity profiles against the log law (like
    the paper's Figure 8)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p = r["profile"]
    if not p:
        raise AnalysisError("no vertical profile inside the uniform reach to draw")
    z = np.array(p["z"])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 4.5), sharey=True)
    ax1.plot(p["u"], z, "o", label="SPH")
    zz = np.linspace(z.min(), r["depth"], 100)
    ax1.plot(p["a"] * np.log(zz / r["ks"]) + p["b"], zz, "-", label=f"E19 fit a = {p['a']:.3g}, b = {p['b']:.3g}")
    ax1.plot(r["u_star"] * (np.log(zz / r["ks"]) / cal.KAPPA + cal.LOG_LAW_B), zz, "--", label="log law E9")
    ax1.set_xlabel("u (m/s)")
    ax1.set_ylabel("z above bed (m)")
    ax1.legend(fontsize=8)
    ax2.plot(p["nu_measured"], z, "o", label="SPH, g S0 (H - z) / (du/dz)")
    ax2.plot(cal.eddy_viscosity(zz, r["depth"], r["slope"], p["a"]), zz, "-", label="E22 with fitted a")
    ax2.plot(cal.KAPPA * r["u_star"] * zz * (1 - zz / r["depth"]), zz, "--", label="log law: kappa v* z (1 - z/H)")
    ax2.set_xlabel("eddy viscosity (m^2/s)")
    ax2.legend(fontsize=8)
    fig.suptitle(f"H = {r['depth']:.3g} m, V = {r['velocity']:.3g} m/s, n = {r['manning_n']:.3g}, "
                 f"D_a = {r['d_a']:.3g}, C_rough = {r['c_rough']:g}")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
