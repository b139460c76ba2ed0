"""The Manning bed: a bed shear stress from the water column above the bed,
spread over the fluid particles next to it (mpisph.effects.manning says why).

The bed is cut into stations, vertical strips centred at x_s = x_0 + s D
(D = dx by default).  Each particle belongs to its two nearest stations with
the linear weights l_s(x) = max(0, 1 - |x - x_s| / D), which sum to one.
Four passes per Runge-Kutta stage:

* :func:`bed_distance`: each particle's distance to the nearest bed segment
  and that segment's unit tangent t, from its position alone, so owned and
  halo particles get the same values on any decomposition; the band is the
  particles closer than ``band`` (r0) to the bed;
* :func:`station_tops`: each station's connected water column.  Above the
  bed, layers of height ``layer`` (half the kernel's support) by distance
  to the bed; a layer is occupied where a particle within 2 D of the
  station lies in it; the column is the layers from the bed up to the
  first empty one.  Water beyond an empty layer, out of kernel reach of
  the water below, such as spray above the surface or the water on a deck
  above dry ground, is not part of it.  (No sort: one pass over the
  particles, one over the layers.)
* :func:`deposit`: per station, sum l_s V_j, l_s m_j and l_s V_j (v_j . t_j)
  over the particles of its connected column (V_j = m_j / rho_j), and
  l_s m_j and l_s m_j t_y over the band: the column's vertical depth
  H_s = sum l V / D (the liquid area per unit of horizontal length), its
  mass M_s, its discharge and depth-mean tangential velocity U_s, the band's
  mass B_s and the bed's sin(theta) = -t_y under it;
* :func:`station_forces` and :func:`band_forces`: the station's bed force
  F_s = -D g n^2 |U_s| U_s M_s / (H_s^(4/3) cos^(4/3) theta): the stress
  rho g n^2 |U| U / h^(1/3) at the depth normal to the bed, h = H cos theta,
  over the bed length D / cos theta under the strip (rho = M / (H D)); band
  particle i receives sum_s F_s l_s(x_i) m_i / B_s.  For every station the
  weights l_s(x_i) m_i / B_s sum to one over the band, so the band carries
  exactly sum_s F_s, however many particles it holds.  On a horizontal bed
  (tilted gravity) cos theta is exactly 1 and the force is E8's as before.

:func:`deposit` visits the particles in the lists' grid order (cells column
by column, bottom to top, particles within a cell by global id), so every
station's sums run in the same order whatever the decomposition; a
station's column depends only on the set of its particles' distances.
"""
import math

import numpy as np

from ..jit import jit, pjit, prange


@jit
def bed_distance(n, x, y, seg, x_min, period, dist, tx, ty):
    """``dist[i]``: distance of particle i to the nearest segment of ``seg``
    (rows x0, y0, x1, y1); ``tx, ty``: that segment's unit tangent (from end
    0 to end 1).  With ``period > 0`` x is first wrapped into
    [x_min, x_min + period) (a periodic reach's halo images).  No segment:
    dist is inf and the tangent (1, 0)."""
    nseg = seg.shape[0]
    for i in range(n):
        xi = x[i]
        if period > 0.0:
            xi = x_min + (xi - x_min) % period
        yi = y[i]
        best = math.inf
        bx = 1.0
        by = 0.0
        for s in range(nseg):
            sx = seg[s, 2] - seg[s, 0]
            sy = seg[s, 3] - seg[s, 1]
            ll = sx * sx + sy * sy
            t = min(1.0, max(0.0, ((xi - seg[s, 0]) * sx + (yi - seg[s, 1]) * sy) / ll))
            ex = xi - seg[s, 0] - t * sx
            ey = yi - seg[s, 1] - t * sy
            d = math.sqrt(ex * ex + ey * ey)
            if d < best:
                best = d
                inv = 1.0 / math.sqrt(ll)
                bx = sx * inv
                by = sy * inv
        dist[i] = best
        tx[i] = bx
        ty[i] = by


def _station(x, x0, k0, inv_delta):
    """(k, w1): the local index of particle x's left station and the right one's weight."""
    f = (x - x0) * inv_delta
    fl = np.floor(f)
    return int(fl) - k0, f - fl


_station = jit(inline="always")(_station)


@jit
def station_tops(n, order, x, dist, x0, k0, inv_delta, layer, occupied, top):
    """``top[k]``: how many layers of height ``layer`` above the bed station
    k's connected water fills (module docstring): the layers a particle
    within 2 D of the station occupies, by its distance to the bed, counted
    from the bed up to the first empty one.  ``occupied``: (stations, layers)
    scratch, overwritten."""
    ns, nl = occupied.shape
    occupied[:, :] = 0
    limit = nl * layer
    for m in range(n):
        j = order[m]
        if not dist[j] < limit:
            continue
        lj = int(dist[j] / layer)
        k, w1 = _station(x[j], x0, k0, inv_delta)
        for kk in range(k - 1, k + 2 + (1 if w1 > 0.0 else 0)):
            if 0 <= kk < ns:
                occupied[kk, lj] = 1
    for k in range(ns):
        t = 0
        while t < nl and occupied[k, t]:
            t += 1
        top[k] = t


@jit
def deposit(n, order, x, dist, top, layer, vol, mass, vx, vy, tx, ty, band, x0, k0, inv_delta,
            s_vol, s_mass, s_q, s_band, s_sin):
    """The stations' sums (module docstring) over the particles
    ``order[:n]`` of each station's connected column (fewer than ``top[k]``
    layers above the bed); station k of the arrays sits at x0 + (k0 + k) D
    (``inv_delta`` = 1 / D; x0 the global origin, so that a particle's
    weights are the same numbers on every rank).  Particles beyond the
    arrays' stations add nothing there."""
    ns = len(s_vol)
    s_vol[:] = 0.0
    s_mass[:] = 0.0
    s_q[:] = 0.0
    s_band[:] = 0.0
    s_sin[:] = 0.0
    limit = (top.max() + 1) * layer if len(top) else 0.0       # no int() of a distance beyond every column
    for m in range(n):
        j = order[m]
        lj = int(dist[j] / layer) if dist[j] < limit else -1
        k, w1 = _station(x[j], x0, k0, inv_delta)
        q = vol[j] * (vx[j] * tx[j] + vy[j] * ty[j])
        b = mass[j] if dist[j] < band else 0.0
        if 0 <= k < ns and 0 <= lj < top[k]:
            w = 1.0 - w1
            s_vol[k] += w * vol[j]
            s_mass[k] += w * mass[j]
            s_q[k] += w * q
            s_band[k] += w * b
            s_sin[k] += w * b * ty[j]
        if 0 <= k + 1 < ns and 0 <= lj < top[k + 1]:
            s_vol[k + 1] += w1 * vol[j]
            s_mass[k + 1] += w1 * mass[j]
            s_q[k + 1] += w1 * q
            s_band[k + 1] += w1 * b
            s_sin[k + 1] += w1 * b * ty[j]


@jit
def station_forces(s_vol, s_mass, s_q, s_band, s_sin, delta, g_n2, min_depth, per_band_mass, lost):
    """``per_band_mass[k]`` = F_k / B_k, the acceleration station k gives
    the band (before its weight l_k); 0 where the column is shallower than
    ``min_depth`` or the station has no band.  ``lost[k]`` is 1 where a
    station has water (``min_depth`` or more) but no band particle: its
    force is lost."""
    for k in range(len(s_vol)):
        per_band_mass[k] = 0.0
        lost[k] = 0
        depth = s_vol[k] / delta
        if depth < min_depth:
            continue
        if s_band[k] <= 0.0:
            lost[k] = 1
            continue
        u = s_q[k] / s_vol[k]
        sin = s_sin[k] / s_band[k]                      # exactly 0 on a horizontal bed, so cos is exactly 1
        # F = -D g n^2 |U| U M / (H cos)^(4/3), M = s_mass / D
        hn = depth * math.sqrt(1.0 - sin * sin)
        force = -g_n2 * abs(u) * u * s_mass[k] / (hn * hn ** (1.0 / 3.0))
        per_band_mass[k] = force / s_band[k]


@pjit
def band_forces(n_owned, x, mass, dist, band, tx, ty, x0, k0, inv_delta, per_band_mass, ax, ay):
    """Add to the owned band particles (``dist < band``) their share of their
    two stations' forces, l_s(x_i) F_s / B_s per unit mass, along their bed
    tangent.  Returns the force (x, y; N per metre of width) given and the
    number of band particles."""
    ns = len(per_band_mass)
    fx = 0.0
    fy = 0.0
    count = 0
    for i in prange(n_owned):
        if dist[i] < band:
            f = (x[i] - x0) * inv_delta
            fl = np.floor(f)
            w1 = f - fl
            k = int(fl) - k0
            a = 0.0
            if 0 <= k < ns:
                a += (1.0 - w1) * per_band_mass[k]
            if 0 <= k + 1 < ns:
                a += w1 * per_band_mass[k + 1]
            ax[i] += a * tx[i]
            ay[i] += a * ty[i]
            fx += mass[i] * a * tx[i]
            fy += mass[i] * a * ty[i]
            count += 1
    return fx, fy, count
