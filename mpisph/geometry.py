"""Initial particles: wall particles along segments, fluid blocks on a lattice.

A fluid particle's id follows from its block and lattice index (block b's
ids start after the particles of blocks 0 .. b-1; within a block, lattice
column ix and row iy give ix ny + iy), so a rank builds exactly the lattice
columns of its slab (:func:`fluid_blocks` with ``x_lo``, ``x_hi``) and the
ids do not depend on the rank count; :func:`lattice_column_counts` gives the
load per cell column that the slab bounds are chosen from without building
any particle.  Wall particles are few (one row per segment) and every rank
builds them all, numbered in segment order.
"""
import numpy as np

from .particles import Walls


def wall_particles(segments, dxc):
    """Wall particles every ~dxc along each segment, with the segment's unit
    normal pointing to the fluid side (the left going from (x0, y0) to (x1, y1)).
    Points shared by two segments (corners) are kept once."""
    parts = []
    for x0, y0, x1, y1 in segments:
        length = np.hypot(x1 - x0, y1 - y0)
        t = np.linspace(0.0, 1.0, max(1, int(round(length / dxc))) + 1)
        nx, ny = -(y1 - y0) / length, (x1 - x0) / length
        parts.append(np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0), np.full_like(t, nx), np.full_like(t, ny)], 1))
    rows = np.concatenate(parts) if parts else np.zeros((0, 4))
    # a point within 1e-6 dxc of an earlier one (a corner) is kept once, the first time
    keys = np.round(rows[:, :2] / dxc * 1e6).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    rows = rows[np.sort(first)]
    return Walls(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], np.arange(len(rows), dtype=np.int64))


def _lattice(b, dx):
    """(nx, ny) of a block's dx lattice."""
    return max(1, int(round((b.x_max_m - b.x_min_m) / dx))), max(1, int(round((b.y_max_m - b.y_min_m) / dx)))


def lattice_column_counts(blocks, dx, x0, cell, ncols):
    """Fluid particles per cell column of the global grid (columns clamped),
    from the blocks' lattices alone: the load the first slab bounds follow."""
    counts = np.zeros(ncols)
    for b in blocks:
        nx, ny = _lattice(b, dx)
        xc = b.x_min_m + (np.arange(nx) + 0.5) * dx
        cols = np.clip(np.floor((xc - x0) / cell).astype(np.int64), 0, ncols - 1)
        counts += ny * np.bincount(cols, minlength=ncols)
    return counts


def fluid_blocks(blocks, dx, rho0, tait_b, gamma, gravity, x_lo=-np.inf, x_hi=np.inf):
    """Fluid particles at the centres of a dx lattice filling each block,
    those with x_lo <= x < x_hi (whole lattice columns), with their ids.

    Density is hydrostatic below the block's top (its free surface):
    p = rho0 |g_y| (y_top - y), rho from the inverse of E3; mass = rho dx^2,
    so each particle starts with the volume dx^2; ``tait_b`` is E3's B
    (Scene.tait_b).
    """
    gy = abs(gravity[1])
    parts, first_id = [], 0
    for b in blocks:
        nx, ny = _lattice(b, dx)
        xc = b.x_min_m + (np.arange(nx) + 0.5) * dx
        cols = np.flatnonzero((xc >= x_lo) & (xc < x_hi))
        ix, iy = np.meshgrid(cols, np.arange(ny), indexing="ij")
        x = xc[ix.ravel()]
        y = b.y_min_m + (iy.ravel() + 0.5) * dx
        p = rho0 * gy * (b.y_max_m - y)
        rho = rho0 * (1.0 + p / tait_b) ** (1.0 / gamma)          # E3 inverted
        parts.append(dict(x=x, y=y, vx=np.full_like(x, b.vx_m_s), vy=np.full_like(x, b.vy_m_s),
                          rho=rho, mass=rho * dx * dx, id=first_id + ix.ravel() * ny + iy.ravel()))
        first_id += nx * ny
    if not parts:
        return {k: np.empty(0) for k in ("x", "y", "vx", "vy", "rho", "mass")} | {"id": np.empty(0, np.int64)}
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    out["id"] = out["id"].astype(np.int64)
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

    A particle counts as beyond a wall when, of the segments, the one
    nearest to it is one whose span its projection falls on and it lies
    more than ``tol`` behind that segment's fluid-side normal.  The nearest
    segment decides, so water beside a block (a weir: three segments) is
    not behind the block's far face.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    near = np.full(len(x), np.inf)
    bad = np.zeros(len(x), bool)
    for x0, y0, x1, y1 in segments:
        dxs, dys = x1 - x0, y1 - y0
        length = np.hypot(dxs, dys)
        t = ((x - x0) * dxs + (y - y0) * dys) / length ** 2
        dist = ((x - x0) * (-dys) + (y - y0) * dxs) / length
        tc = np.clip(t, 0.0, 1.0)
        gap = np.hypot(x - (x0 + tc * dxs), y - (y0 + tc * dys))      # to the segment itself
        closer = gap < near
        near = np.where(closer, gap, near)
        bad = np.where(closer, (t >= 0) & (t <= 1) & (dist < -tol), bad)
    return np.flatnonzero(bad)
