"""Pair loops of the WCSPH equations (METHOD.md section 1 and 2).

Each loop runs i over the owned particles ``[0, n_owned)`` and j over every
particle of the local arrays (owned, then halo copies), found through the
cell lists of :mod:`mpisph.kernels.grid`.  Halo copies are only read, so no
reverse exchange is needed.  The loops *add* to the rate arrays, which the
integrator zeroes at the start of each stage: effects compose by summation.

Neighbour cells are visited in a fixed order and particles within a cell by
global id, so each sum has the same order whatever the decomposition.
"""
import math

from ..jit import pjit, prange
from .grid import cell_index
from .smoothing import f as kernel_f
from .smoothing import f_r2 as kernel_f_r2


@pjit
def continuity_pressure(n_owned, x, y, vx, vy, pr, mass,
                        x0, y0, inv_cs, col0, nx, ny, cell_start, order,
                        h, kernel, support,
                        drho, ax, ay):
    """E1 continuity and the pressure part of E2 momentum.

    E1: drho_i/dt = sum_j m_j v_ij . grad_i W_ij
    E2: dv_i/dt  -= sum_j m_j (p_j/rho_j^2 + p_i/rho_i^2) grad_i W_ij
    with grad_i W_ij = r_ij F(r_ij); pr = p / rho^2 per particle.
    """
    support2 = support * support
    for i in prange(n_owned):
        ix, iy = cell_index(x[i], y[i], x0, y0, inv_cs, col0, nx, ny)
        xi = x[i]
        yi = y[i]
        vxi = vx[i]
        vyi = vy[i]
        pr_i = pr[i]
        s_rho = 0.0
        s_ax = 0.0
        s_ay = 0.0
        for jx in range(ix - 1, ix + 2):
            if jx < 0 or jx >= nx:
                continue
            for jy in range(iy - 1, iy + 2):
                if jy < 0 or jy >= ny:
                    continue
                c = jx * ny + jy
                for k in range(cell_start[c], cell_start[c + 1]):
                    j = order[k]
                    if j == i:
                        continue
                    x_ij = xi - x[j]
                    y_ij = yi - y[j]
                    r2 = x_ij * x_ij + y_ij * y_ij
                    if r2 >= support2:
                        continue
                    f_ij = kernel_f(math.sqrt(r2), h, kernel)
                    m_j = mass[j]
                    # E1
                    s_rho += m_j * ((vxi - vx[j]) * x_ij + (vyi - vy[j]) * y_ij) * f_ij
                    # E2, pressure term
                    c_ij = m_j * (pr_i + pr[j]) * f_ij
                    s_ax -= c_ij * x_ij
                    s_ay -= c_ij * y_ij
        drho[i] += s_rho
        ax[i] += s_ax
        ay[i] += s_ay


@pjit
def artificial_viscosity(n_owned, x, y, vx, vy, rho, snd, mass,
                         x0, y0, inv_cs, col0, nx, ny, cell_start, order,
                         h, kernel, support, alpha, beta,
                         ax, ay, mu_max):
    """E4-E5 Monaghan artificial viscosity, the viscous part of E2.

    Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij when v_ij . r_ij < 0,
    mu_ij = h v_ij . r_ij / (r_ij^2 + (0.1 h)^2); c_ij and rho_ij are pair
    means, with the local Tait sound speed snd (array, see integrate.sound_speed).
    ``mu_max[i]`` receives max_j |mu_ij| for the viscous time-step condition.
    """
    support2 = support * support
    eta2 = 0.01 * h * h
    for i in prange(n_owned):
        ix, iy = cell_index(x[i], y[i], x0, y0, inv_cs, col0, nx, ny)
        xi = x[i]
        yi = y[i]
        vxi = vx[i]
        vyi = vy[i]
        c_i = snd[i]
        s_ax = 0.0
        s_ay = 0.0
        m_max = 0.0
        for jx in range(ix - 1, ix + 2):
            if jx < 0 or jx >= nx:
                continue
            for jy in range(iy - 1, iy + 2):
                if jy < 0 or jy >= ny:
                    continue
                c = jx * ny + jy
                for k in range(cell_start[c], cell_start[c + 1]):
                    j = order[k]
                    if j == i:
                        continue
                    x_ij = xi - x[j]
                    y_ij = yi - y[j]
                    r2 = x_ij * x_ij + y_ij * y_ij
                    if r2 >= support2:
                        continue
                    vr = (vxi - vx[j]) * x_ij + (vyi - vy[j]) * y_ij
                    if vr >= 0.0:
                        continue
                    mu = h * vr / (r2 + eta2)          # E5
                    if -mu > m_max:
                        m_max = -mu
                    c_mean = 0.5 * (c_i + snd[j])
                    rho_mean = 0.5 * (rho[i] + rho[j])
                    pi_ij = (-alpha * c_mean * mu + beta * mu * mu) / rho_mean   # E4
                    c_ij = mass[j] * pi_ij * kernel_f(math.sqrt(r2), h, kernel)
                    s_ax -= c_ij * x_ij
                    s_ay -= c_ij * y_ij
        ax[i] += s_ax
        ay[i] += s_ay
        mu_max[i] = m_max


NB_FIELDS = 8
"""Columns of the packed neighbour array: x, y, vx, vy, p/rho^2, c, rho, m."""


@pjit
def pack_neighbours(n_total, order, x, y, vx, vy, pr, snd, rho, mass, nb):
    """Row k of ``nb`` holds what a pair loop reads of particle ``order[k]``.

    One 64-byte row per particle, in cell order: the particles of a cell
    column are contiguous, so a neighbour costs one cache line instead of
    eight scattered loads (one per field).
    """
    for k in prange(n_total):
        j = order[k]
        nb[k, 0] = x[j]
        nb[k, 1] = y[j]
        nb[k, 2] = vx[j]
        nb[k, 3] = vy[j]
        nb[k, 4] = pr[j]
        nb[k, 5] = snd[j]
        nb[k, 6] = rho[j]
        nb[k, 7] = mass[j]


@pjit
def pressure_viscosity(n_owned, x, y, vx, vy, rho, pr, snd, nb, order,
                       x0, y0, inv_cs, col0, nx, ny, cell_start,
                       h, kernel, support, alpha, beta,
                       drho, ax, ay, mu_max):
    """E1, the pressure term of E2 and E4-E5 in one pass over the pairs.

    The same sums as :func:`continuity_pressure` followed by
    :func:`artificial_viscosity`, sharing the neighbour scan, the distance
    and the kernel gradient of each pair (the two loops cost 1.5-1.9 times
    this one).  Used when a scene has both effects.  Neighbours are read
    from ``nb`` (:func:`pack_neighbours`); the three cells of a neighbour
    column are one contiguous range of it, visited in the same order as the
    cell-by-cell loops, so the sums are the same bit for bit.
    """
    support2 = support * support
    eta2 = 0.01 * h * h
    for i in prange(n_owned):
        ix, iy = cell_index(x[i], y[i], x0, y0, inv_cs, col0, nx, ny)
        xi = x[i]
        yi = y[i]
        vxi = vx[i]
        vyi = vy[i]
        pr_i = pr[i]
        c_i = snd[i]
        rho_i = rho[i]
        s_rho = 0.0
        s_ax = 0.0
        s_ay = 0.0
        m_max = 0.0
        jy_lo = iy - 1 if iy > 0 else 0
        jy_hi = iy + 1 if iy < ny - 1 else ny - 1
        for jx in range(ix - 1, ix + 2):
            if jx < 0 or jx >= nx:
                continue
            for k in range(cell_start[jx * ny + jy_lo], cell_start[jx * ny + jy_hi + 1]):
                x_ij = xi - nb[k, 0]
                y_ij = yi - nb[k, 1]
                r2 = x_ij * x_ij + y_ij * y_ij
                if r2 >= support2:
                    continue
                if order[k] == i:
                    continue
                f_ij = kernel_f_r2(r2, h, kernel)
                m_j = nb[k, 7]
                vr = (vxi - nb[k, 2]) * x_ij + (vyi - nb[k, 3]) * y_ij
                # E1
                s_rho += m_j * vr * f_ij
                # E2: pressure, plus E4 Pi_ij for approaching pairs
                coef = pr_i + nb[k, 4]
                if vr < 0.0:
                    mu = h * vr / (r2 + eta2)                      # E5
                    if -mu > m_max:
                        m_max = -mu
                    coef += (-alpha * 0.5 * (c_i + nb[k, 5]) * mu + beta * mu * mu) / (0.5 * (rho_i + nb[k, 6]))
                c_ij = m_j * coef * f_ij
                s_ax -= c_ij * x_ij
                s_ay -= c_ij * y_ij
        drho[i] += s_rho
        ax[i] += s_ax
        ay[i] += s_ay
        mu_max[i] = m_max


@pjit
def lennard_jones_walls(n_owned, x, y, wx, wy, wnx, wny,
                        x0, y0, inv_cs, col0, nx, ny, wcell_start, worder,
                        r0, d0, p1, p2, r_floor, mass,
                        ax, ay, n_wall):
    """E6 Lennard-Jones repulsion of wall particles on fluid particles.

    f(r) = d0 ((r0/r)^p1 - (r0/r)^p2) r_vec / r^2 for r < r0, with r_vec
    from the wall particle to the fluid particle.

    Guard against the singularity: the force is evaluated at
    max(r, r_floor) (r_floor a small fraction of r0, set by the scene), so it
    stays finite and keeps growing as the particle approaches, up to the
    value at r_floor; where r is below 1e-9 r0 the direction r_vec/r is
    undefined and the wall particle's unit normal (pointing into the fluid)
    is used instead.  ``n_wall[i]`` receives the number of wall particles
    within r0 of particle i.  Returns the total force on the owned fluid
    (N per metre of width): the walls' reaction, for the stress balance.
    """
    r02 = r0 * r0
    tiny = 1e-9 * r0
    fx = 0.0
    fy = 0.0
    for i in prange(n_owned):
        ix, iy = cell_index(x[i], y[i], x0, y0, inv_cs, col0, nx, ny)
        xi = x[i]
        yi = y[i]
        s_ax = 0.0
        s_ay = 0.0
        cnt = 0
        for jx in range(ix - 1, ix + 2):
            if jx < 0 or jx >= nx:
                continue
            for jy in range(iy - 1, iy + 2):
                if jy < 0 or jy >= ny:
                    continue
                c = jx * ny + jy
                for k in range(wcell_start[c], wcell_start[c + 1]):
                    j = worder[k]
                    x_ij = xi - wx[j]
                    y_ij = yi - wy[j]
                    r2 = x_ij * x_ij + y_ij * y_ij
                    if r2 >= r02:
                        continue
                    cnt += 1
                    r = math.sqrt(r2)
                    if r < tiny:
                        ux = wnx[j]
                        uy = wny[j]
                    else:
                        ux = x_ij / r
                        uy = y_ij / r
                    re = r if r > r_floor else r_floor
                    s = r0 / re
                    mag = d0 * (s ** p1 - s ** p2) / re
                    s_ax += mag * ux
                    s_ay += mag * uy
        ax[i] += s_ax
        ay[i] += s_ay
        n_wall[i] = cnt
        fx += mass[i] * s_ax
        fy += mass[i] * s_ay
    return fx, fy
