"""Per-cell and per-column operations on owned particles (docs/method.md section 4).

Both kernels assume the owned particles are sorted by cell (``Stepper.reorder``):
the particles of cell c are ``[cell_start[c], cell_start[c+1])`` in array order,
and a vertical column of cells (ix fixed) is contiguous.  Columns belong to one
slab as a whole, so these operations need no halo and give the same result
whatever the decomposition.
"""
import math

import numpy as np

from ..jit import jit


@jit
def density_filter(rho, cell_start, ncell, k_std):
    """Per-cell density filter.

    In each cell: mean, std of rho; a particle outside mean +- k_std * std gets
    the mean; then every particle of the cell is shifted by the same amount so
    that the cell's mean density is exactly what it was.  Masses are not
    touched.  Returns the number of particles reset.
    """
    changed = 0
    for c in range(ncell):
        a = cell_start[c]
        b = cell_start[c + 1]
        n = b - a
        if n < 3:
            continue
        s = 0.0
        for i in range(a, b):
            s += rho[i]
        mean = s / n
        v = 0.0
        for i in range(a, b):
            v += (rho[i] - mean) ** 2
        std = math.sqrt(v / n)
        lo = mean - k_std * std
        hi = mean + k_std * std
        moved = 0
        for i in range(a, b):
            if rho[i] < lo or rho[i] > hi:
                rho[i] = mean
                moved += 1
        if moved:
            s2 = 0.0
            for i in range(a, b):
                s2 += rho[i]
            shift = mean - s2 / n
            for i in range(a, b):
                rho[i] += shift
            changed += moved
    return changed


@jit
def column_surfaces(y, vol, cell_start, ncols, ny, gap):
    """Free-surface detection per vertical column of cells.

    For each column: the lowest and highest particle, the count, the liquid
    volume (sum of m/rho), and the elevation of the *lowest* free surface:
    going up from the lowest particle, the first gap larger than ``gap``
    between consecutive particles ends the connected water (a splash above it
    is a second free surface).  Returns (y_low, y_high, count, volume,
    y_surface_particle) arrays; empty columns hold NaN and 0.
    """
    y_low = np.full(ncols, np.nan)
    y_high = np.full(ncols, np.nan)
    count = np.zeros(ncols, np.int64)
    volume = np.zeros(ncols)
    y_top = np.full(ncols, np.nan)
    for col in range(ncols):
        a = cell_start[col * ny]
        b = cell_start[(col + 1) * ny]
        n = b - a
        if n == 0:
            continue
        ys = np.sort(y[a:b])
        y_low[col] = ys[0]
        y_high[col] = ys[n - 1]
        count[col] = n
        s = 0.0
        for i in range(a, b):
            s += vol[i]
        volume[col] = s
        top = ys[0]
        for k in range(1, n):
            if ys[k] - ys[k - 1] > gap:
                break
            top = ys[k]
        y_top[col] = top
    return y_low, y_high, count, volume, y_top


@jit
def hydrostatic_reset(y, rho, cell_start, ncols, ny, eta, rho0, b, gamma, g):
    """Set rho so that p = rho0 g (eta_col - y) (E3 inverted) below eta_col.

    Particles above their column's (lowest) free surface eta_col are left as
    they are.  Returns the number of particles reset.
    """
    changed = 0
    inv = 1.0 / gamma
    for col in range(ncols):
        e = eta[col]
        if not np.isfinite(e):
            continue
        for i in range(cell_start[col * ny], cell_start[(col + 1) * ny]):
            if y[i] <= e:
                rho[i] = rho0 * (1.0 + rho0 * g * (e - y[i]) / b) ** inv
                changed += 1
    return changed


@jit
def column_volumes(y, rho, mass, cell_start, ncols, ny, top, eta, rho0, b, gamma, g):
    """Per column, over its connected water (the particles at or below
    ``top``, the column's lowest surface particle): the volume sum m/rho
    now, the one hydrostatic densities below ``eta`` would give,
    rho_h = rho0 (1 + rho0 g (eta - y) / b)^(1/gamma) (E3 inverted; rho0
    above eta), and its derivative with respect to eta.  Returns the three
    arrays (zeros where a column holds no water)."""
    v_now = np.zeros(ncols)
    v_h = np.zeros(ncols)
    dv = np.zeros(ncols)
    inv = 1.0 / gamma
    k = rho0 * g / (gamma * b)
    for col in range(ncols):
        t = top[col]
        if not np.isfinite(t):
            continue
        e = eta[col]
        for i in range(cell_start[col * ny], cell_start[(col + 1) * ny]):
            if y[i] <= t:
                v_now[col] += mass[i] / rho[i]
                d = e - y[i]
                if d > 0.0:
                    r = rho0 * (1.0 + rho0 * g * d / b) ** inv
                    v_h[col] += mass[i] / r
                    # d(m/r)/d eta = -(m / r^2) dr/d eta,  dr/d eta = rho0 k (r/rho0)^(1-gamma)
                    dv[col] -= mass[i] / (r * r) * rho0 * k * (r / rho0) ** (1.0 - gamma)
                else:
                    v_h[col] += mass[i] / rho0
    return v_now, v_h, dv
