"""Initial particles: wall particles along segments, fluid blocks on a lattice.

Every rank builds the same global lists (ids are positions in them, so they
do not depend on the rank count) and keeps what its slab needs.
"""
import numpy as np

from .kernels.integrate import tait_density
from .particles import Walls


def wall_particles(segments, dxc):
    """Wall particles every ~dxc along each segment, with the segment's unit
    normal pointing to the fluid side (the left going from (x0, y0) to (x1, y1)).
    Points shared by two segments (corners) are kept once."""
    xs, ys, nxs, nys = [], [], [], []
    seen = set()
    for x0, y0, x1, y1 in segments:
        length = np.hypot(x1 - x0, y1 - y0)
        n = max(1, int(round(length / dxc)))
        t = np.linspace(0.0, 1.0, n + 1)
        nx, ny = -(y1 - y0) / length, (x1 - x0) / length
        for tk in t:
            px, py = x0 + tk * (x1 - x0), y0 + tk * (y1 - y0)
            key = (round(px / dxc * 1e6), round(py / dxc * 1e6))
            if key in seen:
                continue
            seen.add(key)
            xs.append(px); ys.append(py); nxs.append(nx); nys.append(ny)
    return Walls(np.array(xs), np.array(ys), np.array(nxs), np.array(nys), np.arange(len(xs), dtype=np.int64))


def fluid_blocks(blocks, dx, rho0, c_s, gamma, gravity):
    """Fluid particles at the centres of a dx lattice filling each block.

    Density is hydrostatic below the block's top (its free surface):
    p = rho0 |g_y| (y_top - y), rho from the inverse of E3; mass = rho dx^2,
    so each particle starts with the volume dx^2.
    """
    b_tait = rho0 * c_s ** 2 / gamma
    gy = abs(gravity[1])
    parts = []
    for b in blocks:
        nx = max(1, int(round((b.x_max_m - b.x_min_m) / dx)))
        ny = max(1, int(round((b.y_max_m - b.y_min_m) / dx)))
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        x = b.x_min_m + (ix.ravel() + 0.5) * dx
        y = b.y_min_m + (iy.ravel() + 0.5) * dx
        p = rho0 * gy * (b.y_max_m - y)
        rho = np.array([tait_density(pk, rho0, b_tait, gamma) for pk in p])
        parts.append(dict(x=x, y=y, vx=np.full_like(x, b.vx_m_s), vy=np.full_like(x, b.vy_m_s),
                          rho=rho, mass=rho * dx * dx))
    if not parts:
        return {k: np.empty(0) for k in ("x", "y", "vx", "vy", "rho", "mass")} | {"id": np.empty(0, np.int64)}
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    out["id"] = np.arange(len(out["x"]), dtype=np.int64)
    return out


def clear_wall_layer(x, y, walls, segments, gap, r0):
    """Move fluid particles that start closer than ``gap`` to a wall particle
    out to ``gap`` (in place); returns (count moved, largest move in m).

    Why: E6 stores d0 ((r0/r)^2 - 1)^2 / 4 per unit mass and wall particle
    at distance r < r0 (~1e7 d0 at r = 0.01 r0, held finite only by
    r_floor); a particle placed there is thrown at sqrt(2 U), km/s, and
    compresses the water by far more than its own weight ever could
    (tests/stability/test_hard_walls.py).  No flow of the scene can put it
    there -- the barrier is what stops particles -- only an initial state
    can.  So, like a case generator that clears fluid from a boundary layer,
    the start moves such particles along the fluid-side normal of the nearest
    wall particle's segment, repeated (a wall particle off to the side, a
    corner), until every wall particle is at least ``gap`` away; mass and
    ids stay, and
    ``gap = 0.9 r0`` leaves at most 0.014 d0 per wall pair.
    """
    if gap <= 0 or walls is None or walls.n == 0 or len(x) == 0:
        return 0, 0.0
    # candidates: closer than gap to a wall segment (every wall particle lies on one)
    near = np.zeros(len(x), bool)
    for x0, y0, x1, y1 in segments:
        sx, sy = x1 - x0, y1 - y0
        t = np.clip(((x - x0) * sx + (y - y0) * sy) / (sx * sx + sy * sy), 0.0, 1.0)
        near |= np.hypot(x - x0 - t * sx, y - y0 - t * sy) < gap
    moved, largest = 0, 0.0
    for i in np.flatnonzero(near):
        x0, y0 = x[i], y[i]
        close = np.flatnonzero((np.abs(walls.x - x0) < gap + r0) & (np.abs(walls.y - y0) < gap + r0))
        wx, wy = walls.x[close], walls.y[close]
        for _ in range(64):
            r = np.hypot(x[i] - wx, y[i] - wy)
            j = int(np.argmin(r))
            if r[j] >= gap * (1 - 1e-9):
                break
            # along the wall's fluid-side normal: off a wall particle's axis
            # the direction from it would slide the particle along the wall
            x[i] += (gap - r[j]) * walls.nx[close[j]]
            y[i] += (gap - r[j]) * walls.ny[close[j]]
        d = float(np.hypot(x[i] - x0, y[i] - y0))
        if d > 0:
            moved += 1
            largest = max(largest, d)
    return moved, largest


def crossed_walls(x, y, segments, tol=0.0):
    """Indices of particles on the wrong side of a wall segment.

    A particle counts as beyond a segment when its projection falls on the
    segment and its signed distance along the fluid-side normal is below
    ``-tol``.
    """
    bad = np.zeros(len(x), bool)
    for x0, y0, x1, y1 in segments:
        dxs, dys = x1 - x0, y1 - y0
        length = np.hypot(dxs, dys)
        t = ((x - x0) * dxs + (y - y0) * dys) / length ** 2
        dist = ((x - x0) * (-dys) + (y - y0) * dxs) / length
        bad |= (t >= 0) & (t <= 1) & (dist < -tol)
    return np.flatnonzero(bad)
