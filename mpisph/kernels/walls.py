"""The wall pass: E6 Lennard-Jones repulsion and E17 friction, one loop.

Both act on the fluid particles that have wall particles within r0, and read
the same wall neighbours (the step's fluid-wall list, kernels.neighbours):
:func:`wall_forces` evaluates either or both in one pass over them.
"""
import math

from ..jit import jit, pjit, prange
from . import smoothing


@pjit
def wall_forces(near, n_near, start, wnbr, x, y, vx, vy, wx, wy, wnx, wny, mass,
                r0, d0, p1, p2, r_floor, c_rough, lj, friction, per_pair, ax, ay):
    """Add E6 (when ``lj``) and E17 (when ``friction``) to (ax, ay) of the owned
    particles ``near[:n_near]``, whose wall neighbours (within r0 plus the
    list's skin) are ``wnbr[start[s]:start[s + 1]]``.

    E6: f(r) = d0 ((r0/r)^p1 - (r0/r)^p2) r_vec / r^2 for r < r0, r_vec from
    the wall particle to the fluid particle.  Guard against the singularity:
    the force is evaluated at max(r, r_floor), so it stays finite and keeps
    growing as the particle approaches, up to the value at r_floor; where r is
    below 1e-9 r0 the direction r_vec / r is undefined and the wall particle's
    unit normal (pointing into the fluid) is used instead.

    E17: a particle with at least one wall particle within r0 gets
    a_f = -(C_rough / r0) |v| v, once (mpisph.effects.friction says why), or,
    when ``per_pair``, once per wall particle within r0.

    Returns (E6 force x, y; E17 force x, y) on these particles (N per metre
    of width: the walls' reaction, for the stress balance E7) and the number
    of particles that felt friction.
    """
    r02 = r0 * r0
    tiny = 1e-9 * r0
    k_f = c_rough / r0
    lj_x = 0.0
    lj_y = 0.0
    fr_x = 0.0
    fr_y = 0.0
    touching = 0
    for s in prange(n_near):
        i = near[s]
        xi = x[i]
        yi = y[i]
        s_ax = 0.0
        s_ay = 0.0
        cnt = 0
        for m in range(start[s], start[s + 1]):
            j = wnbr[m]
            x_ij = xi - wx[j]
            y_ij = yi - wy[j]
            r2 = x_ij * x_ij + y_ij * y_ij
            if r2 >= r02:
                continue
            cnt += 1
            if lj:
                f_x, f_y = lennard_jones_pair(x_ij, y_ij, r2, wnx[j], wny[j], r0, d0, p1, p2, r_floor, tiny)
                s_ax += f_x
                s_ay += f_y
        ax[i] += s_ax
        ay[i] += s_ay
        lj_x += mass[i] * s_ax
        lj_y += mass[i] * s_ay
        if friction and cnt > 0:
            f_x, f_y = friction_acceleration(vx[i], vy[i], k_f * cnt if per_pair else k_f)
            ax[i] += f_x
            ay[i] += f_y
            fr_x += mass[i] * f_x
            fr_y += mass[i] * f_y
            touching += 1
    return lj_x, lj_y, fr_x, fr_y, touching


@jit
def lennard_jones_pair(x_ij, y_ij, r2, nx, ny, r0, d0, p1, p2, r_floor, tiny):
    """E6's acceleration on a fluid particle from one wall particle at
    (-x_ij, -y_ij) from it (r2 = r^2 < r0^2), with the guards of
    :func:`wall_forces`: r floored at ``r_floor``, and the wall's normal
    (nx, ny) as the direction where r < ``tiny``."""
    r = math.sqrt(r2)
    if r < tiny:
        ux = nx
        uy = ny
    else:
        ux = x_ij / r
        uy = y_ij / r
    re = r if r > r_floor else r_floor
    q = r0 / re
    mag = d0 * (q ** p1 - q ** p2) / re
    return mag * ux, mag * uy


@jit
def friction_acceleration(vx, vy, k):
    """E17: |a_f| = C_rough |v|^2 / r0 against v, with k = C_rough / r0 (times
    the wall particles counted, when per pair)."""
    speed = math.sqrt(vx * vx + vy * vy)
    return -k * speed * vx, -k * speed * vy


@pjit
def wall_pressure(near, n_near, start, wnbr, x, y, vx, vy, wx, wy, wnx, wny, p, rho, mass, h, kernel, length,
                  drho, ax, ay):
    """Add the pressure term of E2 that the fluid beyond a wall would give,
    to (ax, ay) of the owned particles ``near[:n_near]`` (not the paper's
    method: an option, mpisph.effects.wall_pressure says why).

    E2's pressure sum over a fluid that filled the wall's far side with
    particle a's own p_a and rho_a is, by the divergence theorem,
    (2 p_a / rho_a) times the line integral of W along the wall, along the
    wall's unit normal (into the fluid).  The integral is taken over the wall
    particles, each standing for ``length`` of wall: sum_w W(r_aw) length n_w.
    E1's sum over the same fluid, mirrored (its velocity v_a - 2 (v_a.n) n,
    the wall at rest), adds -2 rho_a (v_a.n) sum_w W(r_aw) length to drho_a,
    so a particle that moves toward the wall is compressed as by a fluid.

    Returns the force (x, y) on these particles (N per metre of width).
    """
    tot_x = 0.0
    tot_y = 0.0
    for s in prange(n_near):
        i = near[s]
        sx = 0.0
        sy = 0.0
        sw = 0.0
        for m in range(start[s], start[s + 1]):
            j = wnbr[m]
            dxw = x[i] - wx[j]
            dyw = y[i] - wy[j]
            wv = smoothing.w(math.sqrt(dxw * dxw + dyw * dyw), h, kernel)
            sx += wv * wnx[j]
            sy += wv * wny[j]
            sw += wv * (vx[i] * wnx[j] + vy[i] * wny[j])
        drho[i] -= 2.0 * rho[i] * length * sw
        k = 2.0 * p[i] / rho[i] * length
        ax[i] += k * sx
        ay[i] += k * sy
        tot_x += mass[i] * k * sx
        tot_y += mass[i] * k * sy
    return tot_x, tot_y
