"""A fed channel's longitudinal profile as an engineer reads it, and its Manning n.

numpy over mpisph.readers, for ``profiles.h5`` of a channel with inflow and
outflow (scripts/profiles.py draws it, scripts/channels.py tabulates runs):

* :func:`station_table`: per station, the time mean and spread over a window
  of depth, velocity, discharge, Froude number, bed and water-surface
  elevation, the energy grade line and the momentum coefficient beta (NaN
  in files from before it was recorded; the columns of ``COLUMNS``);
* :func:`uniform_reach`: the longest reach ending at a given station whose
  10 m sub-reaches all hold the reach's mean depth within a tolerance;
* :func:`reach_n`: over a reach, the depth, velocity and discharge, Manning n
  by E8 with the bed slope (the uniform-flow reading) and with the energy
  grade line's slope (the gradually-varied one), and the largest departure
  of a sub-reach's n from the reach's;
* :func:`pressure_push` and :func:`momentum_release`: what the density
  field's pressure gradient and the fall of the momentum flux (a velocity
  profile flattening downstream) add to the pull of gravity over a reach,
  as fractions of it: in steady flow the bed takes the pull plus both;
* :func:`layer_profile` and :func:`row_speeds`: a periodic reach's mean
  velocity in layers of dx above the bed (its last snapshots), and the
  speeds of an inflow's rows taken from it (``inflow.row_speeds_m_s``: a
  channel fed with the profile its reach developed);
* :func:`trend` and :func:`bin_means`: n over a reach in successive windows
  (is it still drifting?), and depth, n and beta in bins along the channel;
* :func:`normal_depth_profile`: the depth a 1D gradually-varied-flow model
  with Manning's n gives along the channel from the inlet's depth
  (dH/dx = (S0 - S_f) / (cos(theta) - Fr^2), S_f = n^2 q^2 / H^(10/3)), the
  reference a channel fed off its normal depth should follow.

Depth is the liquid area per unit length of channel, sum(m / rho) / dx_bin,
normal to the bed (``profiles.h5``); the bed is along x, tilted by theta.
"""
import math
import warnings

import numpy as np

from . import readers
from .readers import sound_speed_of

COLUMNS = ("x_m", "bed_m", "wse_m", "wse_sd_m", "egl_m", "egl_sd_m", "depth_m", "depth_sd_m",
           "velocity_m_s", "velocity_sd_m_s", "q_m2_s", "q_sd_m2_s", "froude", "froude_sd", "beta", "records")
SUB_REACH_M = 10.0          # sub-reach length of the uniformity test and the spread
# where a channel is read, it ends this far above the outlet: the outlet's free end pushes the
# water over its last 20-30 m (docs/log/channels.md, 2026-12-20)
OUTLET_CLEARANCE_M = 30.0


class ProfileError(Exception):
    """The file or the window cannot give a table (the message says why)."""


def read(path):
    """Time, stations, scene and the records of depth, velocity, discharge, Froude number
    (and momentum, density, beta where the file has them): mpisph.readers.profiles."""
    try:
        out = readers.profiles(path)
    except (OSError, KeyError, ValueError) as exc:
        raise ProfileError(f"{path} is not a readable mpisph profiles file: {exc}") from None
    missing = [k for k in ("depth", "velocity", "discharge", "froude") if k not in out]
    if missing:
        raise ProfileError(f"{path} is not a readable mpisph profiles file: no dataset {missing[0]!r}")
    if out["n"] == 0:
        raise ProfileError(f"{path} holds no records")
    return out


def bed_angle(d):
    """theta, the bed's angle below the horizontal, from the scene's gravity."""
    gx, gy = d["scene"]["physics"]["gravity_m_s2"]
    return math.atan2(gx, -gy)


def gravity(d):
    return math.hypot(*d["scene"]["physics"]["gravity_m_s2"])


def bed_and_surface(d, x, depth):
    """(z_b, WSE) at stations x for depths normal to the bed: z_b = -x sin(theta)
    (datum: the bed at x = 0), WSE = z_b + h / cos(theta)."""
    theta = bed_angle(d)
    bed = -x * math.sin(theta)
    return bed, bed + depth / math.cos(theta)


def window_of(d, window=None):
    """(t0, t1): the given window, or the last quarter of the run."""
    t = d["time"]
    t0, t1 = window if window else (t[0] + 0.75 * (t[-1] - t[0]), t[-1])
    if not t0 <= t1:
        raise ProfileError(f"--window {t0:g} {t1:g}: T0 must not exceed T1")
    return float(t0), float(t1)


def station_table(d, window=None):
    """Per-station means and spreads over the window: a dict of arrays named as
    COLUMNS (stations dry throughout dropped), the window, the record count."""
    t = d["time"]
    t0, t1 = window_of(d, window)
    rec = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    if not rec.any():
        raise ProfileError(f"--window {t0:g} {t1:g} holds no record (records from t = {t[0]:.4g} to {t[-1]:.4g} s)")
    g, theta = gravity(d), bed_angle(d)
    h, v, q, fr = (d[k][rec] for k in ("depth", "velocity", "discharge", "froude"))
    wet = np.isfinite(h).any(0)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # stations dry for part of the window
        m = {k: np.nanmean(a, 0)[wet] for k, a in (("h", h), ("v", v), ("q", q), ("fr", fr))}
        s = {k: np.nanstd(a, 0)[wet] for k, a in (("h", h), ("v", v), ("q", q), ("fr", fr))}
        egl_sd = np.nanstd(h / math.cos(theta) + v * v / (2 * g), 0)[wet]
        beta = np.nanmean(d["beta"][rec], 0)[wet] if "beta" in d else np.full(int(wet.sum()), np.nan)
    x = d["x"][wet]
    bed, wse = bed_and_surface(d, x, m["h"])
    tab = dict(x_m=x, bed_m=bed, wse_m=wse, wse_sd_m=s["h"] / math.cos(theta),
               egl_m=wse + m["v"] ** 2 / (2 * g), egl_sd_m=egl_sd, depth_m=m["h"], depth_sd_m=s["h"],
               velocity_m_s=m["v"], velocity_sd_m_s=s["v"], q_m2_s=m["q"], q_sd_m2_s=s["q"],
               froude=m["fr"], froude_sd=s["fr"], beta=beta, records=np.isfinite(h).sum(0)[wet])
    return tab, (t0, t1), int(rec.sum())


def pressure_push(d, window, x_a, x_b):
    """The streamwise push of the density field over [x_a, x_b): -dP/dx with
    P = c_s^2 (rho_mean - rho0) H, the depth integral of the linearised Tait
    pressure (E3) at the station's depth-mean density, as a fraction of the
    pull of gravity along the bed, rho0 g H sin(theta), both over the reach.

    In uniform flow the bed stress meets the pull; a positive push is what the
    bed must take on top of it.  The slope of P is a least-squares line
    through the window's station means.  None if the file has no density."""
    if "density" not in d:
        return None
    t = d["time"]
    t0, t1 = window_of(d, window)
    rec = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    sc = d["scene"]
    rho0 = sc["particles"]["rho0_kg_m3"]
    c_s = sound_speed_of(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        h = np.nanmean(d["depth"][rec], 0)
        rho = np.nanmean(d["density"][rec], 0)
    x = d["x"]
    sel = (x >= x_a) & (x < x_b) & np.isfinite(h) & np.isfinite(rho)
    if sel.sum() < 3:
        return None
    slope = np.polyfit(x[sel], c_s ** 2 * (rho[sel] - rho0) * h[sel], 1)[0]
    return float(-slope / (rho0 * gravity(d) * math.sin(bed_angle(d)) * np.mean(h[sel])))


def momentum_release(d, window, x_a, x_b):
    """The streamwise push of the momentum flux's fall over [x_a, x_b):
    -dF/dx with F = beta rho q V, the depth integral of rho u^2 (the records'
    beta x momentum x velocity), as a fraction of the pull of gravity along
    the bed, rho0 g H sin(theta), both over the reach: E7's balance of a
    reach whose momentum flux changes along it.

    A velocity profile that flattens downstream (beta falling) hands momentum
    to the flow, which the bed must take on top of the pull, as it does the
    push of pressure_push.  The slope of F is a least-squares line through the
    window's station means.  None if the file has no beta (before 2026-12-20)."""
    if "beta" not in d or "momentum" not in d:
        return None
    t = d["time"]
    t0, t1 = window_of(d, window)
    rec = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        h = np.nanmean(d["depth"][rec], 0)
        flux = np.nanmean(d["beta"][rec] * d["momentum"][rec] * d["velocity"][rec], 0)
    x = d["x"]
    sel = (x >= x_a) & (x < x_b) & np.isfinite(h) & np.isfinite(flux)
    if sel.sum() < 3:
        return None
    rho0 = d["scene"]["particles"]["rho0_kg_m3"]
    slope = np.polyfit(x[sel], flux[sel], 1)[0]
    return float(-slope / (rho0 * gravity(d) * math.sin(bed_angle(d)) * np.mean(h[sel])))


def _sub_means(x, values, x0, x1, length=SUB_REACH_M):
    """Means of ``values`` over the sub-reaches [x0 + k L, x0 + (k + 1) L) inside [x0, x1)."""
    edges = np.arange(x0, x1 - 0.5 * length + 1e-9, length)
    out = []
    for a in edges:
        sel = (x >= a) & (x < min(a + length, x1))
        if sel.any():
            out.append(float(np.mean(values[sel])))
    return np.array(out)


def uniform_reach(tab, x_end, tol=0.02, step=SUB_REACH_M):
    """The start of the longest reach [x_a, x_end) whose sub-reaches all hold
    its mean depth within ``tol`` (relative): x_a steps upstream from
    x_end - 2 sub-reaches by one sub-reach while that holds."""
    x, h = tab["x_m"], tab["depth_m"]
    best = None
    x_a = x_end - 2 * step
    while x_a >= x[0] - 1e-9:
        sub = _sub_means(x, h, x_a, x_end, step)
        if len(sub) and np.all(np.abs(sub / sub.mean() - 1) <= tol):
            best = x_a
        else:
            break
        x_a -= step
    return best


def reach_n(tab, x0, x1, slope, g=9.81, theta=None):
    """Over [x0, x1): depth H and velocity V (the means of the stations),
    q = mean discharge, Manning n by E8 with S0 (``n_e8`` = H^(2/3) S0^(1/2) / V)
    and with the slope S_f of the energy grade line (least squares over the
    stations; ``n_energy``), and the largest relative departure of a
    sub-reach's E8 n from the reach's (``spread``)."""
    x = tab["x_m"]
    sel = (x >= x0) & (x < x1)
    if sel.sum() < 2:
        raise ProfileError(f"reach {x0:g}-{x1:g} m holds fewer than two wet stations")
    h, v, q = tab["depth_m"][sel], tab["velocity_m_s"][sel], tab["q_m2_s"][sel]
    depth, vel = float(h.mean()), float(v.mean())
    n_e8 = depth ** (2 / 3) * math.sqrt(slope) / vel
    egl = tab["egl_m"][sel]
    s0 = math.sin(theta) if theta is not None else slope / math.hypot(1.0, slope)
    s_f = -float(np.polyfit(x[sel], egl, 1)[0])              # the energy line falls by S_f per metre
    n_energy = depth ** (2 / 3) * math.sqrt(s_f) / vel if s_f > 0 else math.nan
    sub_h, sub_v = _sub_means(x[sel], h, x0, x1), _sub_means(x[sel], v, x0, x1)
    sub_n = sub_h ** (2 / 3) * math.sqrt(slope) / sub_v
    return dict(x0=float(x0), x1=float(x1), depth=depth, velocity=vel, q=float(q.mean()), n_e8=n_e8,
                n_energy=n_energy, s_f=s_f, s0=s0, spread=float(np.max(np.abs(sub_n / n_e8 - 1))),
                sub_n=sub_n.tolist())


def trend(d, x_a, x_b, step_s=10.0, count=8):
    """n by E8 over [x_a, x_b) in the last ``count`` windows of ``step_s``
    seconds of the records ``d`` (:func:`read`): [(window end, n)], oldest
    first; NaN where the reach is not yet wet (a filling channel)."""
    theta, g = bed_angle(d), gravity(d)
    t1 = float(d["time"][-1])
    out = []
    for k in range(count, 0, -1):
        w = (t1 - step_s * k, t1 - step_s * (k - 1))
        if w[0] < float(d["time"][0]) - 1e-9:
            continue
        try:
            n = reach_n(station_table(d, w)[0], x_a, x_b, math.tan(theta), g, theta)["n_e8"]
        except ProfileError:
            n = math.nan
        out.append((w[1], n))
    return out


def bin_means(tab, edges, slope):
    """Per bin [edges[k], edges[k + 1]) of a station table: the centre, the
    mean depth, the E8 n of the bin's mean depth and velocity, and the mean
    beta (NaN where the bin holds no wet station)."""
    x = tab["x_m"]
    out = dict(x_m=[], depth_m=[], n_e8=[], beta=[])
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (x >= a) & (x < b)
        h = float(np.mean(tab["depth_m"][sel])) if sel.any() else math.nan
        v = float(np.mean(tab["velocity_m_s"][sel])) if sel.any() else math.nan
        beta = tab["beta"][sel] if "beta" in tab else np.array([])
        out["x_m"].append(0.5 * (a + b))
        out["depth_m"].append(h)
        out["n_e8"].append(h ** (2 / 3) * math.sqrt(slope) / v if sel.any() else math.nan)
        out["beta"].append(float(np.nanmean(beta)) if np.isfinite(beta).any() else math.nan)
    return {k: np.array(v) for k, v in out.items()}


def normal_depth_profile(q, n, slope, x, h0, g=9.81, theta=None):
    """Depth along x (from x[0], where it is h0) of 1D gradually varied flow
    with Manning's n (module docstring), by fourth-order Runge-Kutta between
    the stations; NaN from where it would pass critical depth."""
    theta = math.atan(slope) if theta is None else theta
    s0, c = math.sin(theta), math.cos(theta)

    def dhdx(h):
        fr2 = q * q / (g * h ** 3)
        return (s0 - n * n * q * q / h ** (10.0 / 3.0)) / (c - fr2)

    out = np.full(len(x), np.nan)
    h = float(h0)
    out[0] = h
    for i in range(1, len(x)):
        dx = float(x[i] - x[i - 1])
        k1 = dhdx(h)
        k2 = dhdx(h + 0.5 * dx * k1)
        k3 = dhdx(h + 0.5 * dx * k2)
        k4 = dhdx(h + dx * k3)
        h = h + dx * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
        if not (h > 0 and math.isfinite(h)) or abs(c - q * q / (g * h ** 3)) < 1e-3:
            break
        out[i] = h
    return out


def layer_profile(snapshots, bed_y=0.0, last=2):
    """(z, u): the mean height above the bed and the mean vx of the particles
    in each layer of dx above ``bed_y``, over the last ``last`` snapshots of
    ``snapshots`` (a periodic reach's ``snapshots.h5``: every particle is in
    its uniform flow); empty layers left out."""
    try:
        dx = readers.scene_of(snapshots)["particles"]["dx_m"]
        snaps = readers.snapshots(snapshots, ("y", "vx"), last)
    except (OSError, KeyError, ValueError) as exc:
        raise ProfileError(f"{snapshots} is not a readable mpisph snapshots file: {exc}") from None
    if not snaps:
        raise ProfileError(f"{snapshots} holds no snapshots")
    y = np.concatenate([s["y"] for _, s in snaps]) - bed_y
    vx = np.concatenate([s["vx"] for _, s in snaps])
    layer = np.floor(y / dx).astype(np.int64)
    ok = layer >= 0
    nz = int(layer[ok].max()) + 1
    count = np.bincount(layer[ok], minlength=nz)
    keep = count > 0
    z = np.bincount(layer[ok], y[ok], nz)[keep] / count[keep]
    u = np.bincount(layer[ok], vx[ok], nz)[keep] / count[keep]
    return z, u


def row_speeds(z, u, rows, dx):
    """The profile (z, u) at an inflow's rows, (k + 1) dx above the bed for
    k = 0 .. rows - 1 (linear between the layers' mean heights, the end
    layers' speeds beyond them), to 4 significant figures."""
    y = (np.arange(rows) + 1.0) * dx
    return [float(f"{v:.4g}") for v in np.interp(y, z, u)]
