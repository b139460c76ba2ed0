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
