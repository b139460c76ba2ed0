"""Pair loops of the WCSPH equations (docs/method.md section 1).

Each loop runs i over a set of owned particles (``particles[:n]``, all of
them or the interior or boundary part of a stage, see mpisph.step) and j
over i's row of the step's neighbour list (kernels.neighbours): owned
particles and read-only halo copies, so no reverse exchange is needed.  The
loops *add* to the rate arrays, which the integrator zeroes at the start of
each stage: effects compose by summation.

A row is summed by a ``_row`` function whose body is branch-free (a pair
outside the support, tested at every stage, adds exactly zero), compiled
with :func:`mpisph.jit.vjit`, so that LLVM sums the row in SIMD lanes.  The
outer loop calls it with the smoothing kernel as a constant in each branch
of ``if kernel == GAUSSIAN``: once inlined, each copy has no kernel branch
left in its loop (one stops the vectoriser).  A row's order does not depend
on the decomposition, nor therefore do its sums; the lane-wise summation
makes them differ from a sequential sum in the last bits.

The three rows repeat one another on purpose: one row with flags for the
terms (folded constants) lost its vectorisation in the fused case
(docs/log/performance.md, "One row with flags"), so each loop keeps its own
straight-line body.

:func:`pressure_viscosity32` is the fused loop in float32 arithmetic
(``particles.pair_float = "float32"``, beyond the paper): the particle
arrays stay float64; each pair's offset is taken in float64 and then
rounded (so positions far from the origin lose nothing), and every other
operation of the pair, and a row's sums, are float32.  The row's sums are
added to the float64 rates.  It reads j's other fields from one 32-byte
float32 row per particle (:func:`pack32`) instead of six float64 arrays:
the loop waits on its loads more than on its arithmetic
(docs/log/performance.md, "The float32 pair loop").
"""
import numpy as np

from ..jit import prange, vjit
from .smoothing import GAUSSIAN, WENDLAND_C2, f_r2, f_r2_32, f_r2_constants
from .vmath import f64_as_i64, i64_as_f64


@vjit(parallel=False)
def _pv_row(i, nbr, count, x, y, vx, vy, rho, pr, snd, mass, h, kernel, support, alpha, beta, with_beta):
    """(E1, E2 x, E2 y, bits of max |mu|, 0 unless ``with_beta``) of particle i:
    see pressure_viscosity."""
    support2 = support * support
    eta2 = 0.01 * h * h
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
    m_bits = 0            # bits of max_j |mu_ij| (vmath.f64_as_i64: an integer max vectorises)
    for m in range(count[i]):
        j = nbr[i, m]
        x_ij = xi - x[j]
        y_ij = yi - y[j]
        r2 = x_ij * x_ij + y_ij * y_ij
        f_ij = f_r2(r2, h, kernel) if r2 < support2 else 0.0
        m_j = mass[j]
        vr = (vxi - vx[j]) * x_ij + (vyi - vy[j]) * y_ij
        s_rho += m_j * vr * f_ij                                      # E1
        if with_beta:
            mu = h * vr / (r2 + eta2)                                 # E5
            pi_ij = (-alpha * 0.5 * (c_i + snd[j]) * mu + beta * mu * mu) / (0.5 * (rho_i + rho[j]))   # E4
        else:
            # E4 with beta = 0, E5 put in: the halves cancel, one division instead of two
            pi_ij = -alpha * h * vr * (c_i + snd[j]) / ((r2 + eta2) * (rho_i + rho[j]))
        c_ij = m_j * (pr_i + pr[j] + (pi_ij if vr < 0.0 else 0.0)) * f_ij   # E2 (f_ij = 0 outside the support)
        s_ax -= c_ij * x_ij
        s_ay -= c_ij * y_ij
        if with_beta:
            m_bits = max(m_bits, f64_as_i64(-mu if (vr < 0.0 and r2 < support2) else 0.0))
    return s_rho, s_ax, s_ay, m_bits


@vjit
def pressure_viscosity(particles, n, nbr, count, x, y, vx, vy, rho, pr, snd, mass,
                       h, kernel, support, alpha, beta, drho, ax, ay, mu_max, with_beta=True):
    """E1, the pressure term of E2 and E4-E5 in one pass over the pairs.

    E1: drho_i/dt = sum_j m_j v_ij . grad_i W_ij
    E2: dv_i/dt  -= sum_j m_j (p_j/rho_j^2 + p_i/rho_i^2 + Pi_ij) grad_i W_ij
    with grad_i W_ij = r_ij F(r_ij), pr = p / rho^2 per particle, and E4
    Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij for approaching pairs
    (v_ij . r_ij < 0), E5 mu_ij = h v_ij . r_ij / (r_ij^2 + (0.1 h)^2); c_ij
    and rho_ij pair means of the local Tait sound speed ``snd`` and density.
    Used when a scene has both effects.  With ``with_beta``, ``mu_max[i]``
    receives max_j |mu_ij| of the approaching pairs, for the viscous time
    step.  Without (for beta = 0, the paper's value), the loop takes beta as
    0, writes nothing to ``mu_max`` (the viscous time step reads it only
    through beta) and sums Pi_ij with one division instead of two: the same
    E4 to rounding, and a few operations less per pair.
    """
    for s in prange(n):
        i = particles[s]
        # one straight-line row per (kernel, with_beta): constants once inlined
        if kernel == GAUSSIAN:
            if with_beta:
                r = _pv_row(i, nbr, count, x, y, vx, vy, rho, pr, snd, mass, h, GAUSSIAN, support, alpha, beta, True)
            else:
                r = _pv_row(i, nbr, count, x, y, vx, vy, rho, pr, snd, mass, h, GAUSSIAN, support, alpha, beta, False)
        elif with_beta:
            r = _pv_row(i, nbr, count, x, y, vx, vy, rho, pr, snd, mass, h, WENDLAND_C2, support, alpha, beta, True)
        else:
            r = _pv_row(i, nbr, count, x, y, vx, vy, rho, pr, snd, mass, h, WENDLAND_C2, support, alpha, beta, False)
        drho[i] += r[0]
        ax[i] += r[1]
        ay[i] += r[2]
        if with_beta:
            mu_max[i] = i64_as_f64(r[3])


@vjit(parallel=False)
def _cp_row(i, nbr, count, x, y, vx, vy, pr, mass, h, kernel, support):
    """(E1, E2 x, E2 y) of particle i without viscosity: see continuity_pressure."""
    support2 = support * support
    xi = x[i]
    yi = y[i]
    vxi = vx[i]
    vyi = vy[i]
    pr_i = pr[i]
    s_rho = 0.0
    s_ax = 0.0
    s_ay = 0.0
    for m in range(count[i]):
        j = nbr[i, m]
        x_ij = xi - x[j]
        y_ij = yi - y[j]
        r2 = x_ij * x_ij + y_ij * y_ij
        f_ij = f_r2(r2, h, kernel) if r2 < support2 else 0.0
        m_j = mass[j]
        s_rho += m_j * ((vxi - vx[j]) * x_ij + (vyi - vy[j]) * y_ij) * f_ij    # E1
        c_ij = m_j * (pr_i + pr[j]) * f_ij                                    # E2, pressure
        s_ax -= c_ij * x_ij
        s_ay -= c_ij * y_ij
    return s_rho, s_ax, s_ay


@vjit
def continuity_pressure(particles, n, nbr, count, x, y, vx, vy, pr, mass,
                        h, kernel, support, drho, ax, ay):
    """E1 continuity and the pressure part of E2 (a scene without artificial
    viscosity): the sums of :func:`pressure_viscosity` with Pi_ij = 0."""
    for s in prange(n):
        i = particles[s]
        if kernel == GAUSSIAN:
            r = _cp_row(i, nbr, count, x, y, vx, vy, pr, mass, h, GAUSSIAN, support)
        else:
            r = _cp_row(i, nbr, count, x, y, vx, vy, pr, mass, h, WENDLAND_C2, support)
        drho[i] += r[0]
        ax[i] += r[1]
        ay[i] += r[2]


@vjit(parallel=False)
def _av_row(i, nbr, count, x, y, vx, vy, rho, snd, mass, h, kernel, support, alpha, beta):
    """(E2 x, E2 y, bits of max |mu|) of the viscosity alone: see artificial_viscosity."""
    support2 = support * support
    eta2 = 0.01 * h * h
    xi = x[i]
    yi = y[i]
    vxi = vx[i]
    vyi = vy[i]
    c_i = snd[i]
    rho_i = rho[i]
    s_ax = 0.0
    s_ay = 0.0
    m_bits = 0
    for m in range(count[i]):
        j = nbr[i, m]
        x_ij = xi - x[j]
        y_ij = yi - y[j]
        r2 = x_ij * x_ij + y_ij * y_ij
        f_ij = f_r2(r2, h, kernel) if r2 < support2 else 0.0
        m_j = mass[j]
        vr = (vxi - vx[j]) * x_ij + (vyi - vy[j]) * y_ij
        mu = h * vr / (r2 + eta2)                                     # E5
        pi_ij = (-alpha * 0.5 * (c_i + snd[j]) * mu + beta * mu * mu) / (0.5 * (rho_i + rho[j]))   # E4
        c_ij = m_j * (pi_ij if vr < 0.0 else 0.0) * f_ij
        s_ax -= c_ij * x_ij
        s_ay -= c_ij * y_ij
        m_bits = max(m_bits, f64_as_i64(-mu if (vr < 0.0 and r2 < support2) else 0.0))
    return s_ax, s_ay, m_bits


@vjit
def artificial_viscosity(particles, n, nbr, count, x, y, vx, vy, rho, snd, mass,
                         h, kernel, support, alpha, beta, ax, ay, mu_max):
    """E4-E5 Monaghan artificial viscosity alone (a scene without pressure):
    the viscous sums of :func:`pressure_viscosity`."""
    for s in prange(n):
        i = particles[s]
        if kernel == GAUSSIAN:
            r = _av_row(i, nbr, count, x, y, vx, vy, rho, snd, mass, h, GAUSSIAN, support, alpha, beta)
        else:
            r = _av_row(i, nbr, count, x, y, vx, vy, rho, snd, mass, h, WENDLAND_C2, support, alpha, beta)
        ax[i] += r[0]
        ay[i] += r[1]
        mu_max[i] = i64_as_f64(r[2])


def float32_constants(h, kernel, support, alpha, beta):
    """The constants of :func:`pressure_viscosity32`'s rows, rounded once to
    float32: (h, (0.1 h)^2, support^2, F's coef, 1/h^2, 1/h, alpha, beta)."""
    coef, inv_h2, inv_h = f_r2_constants(h, kernel)
    return (np.float32(h), np.float32(0.01 * h * h), np.float32(support * support), coef, inv_h2, inv_h,
            np.float32(alpha), np.float32(beta))


PACKED_COLUMNS = 8          # vx, vy, rho, pr, c, mass and two unused: a row is 32 bytes


@vjit(parallel=False)
def pack32(lo, hi, vx, vy, rho, pr, snd, mass, packed):
    """Rows [lo, hi) of the float32 packed row array of pressure_viscosity32:
    (vx, vy, rho, pr, c, mass) of each particle, rounded."""
    for i in range(lo, hi):
        packed[i, 0] = vx[i]
        packed[i, 1] = vy[i]
        packed[i, 2] = rho[i]
        packed[i, 3] = pr[i]
        packed[i, 4] = snd[i]
        packed[i, 5] = mass[i]


@vjit(parallel=False)
def _pv_row32(i, nbr, count, x, y, packed, k32, kernel, with_beta):
    """:func:`_pv_row` in float32 (see pressure_viscosity32); ``k32`` from :func:`float32_constants`."""
    h, eta2, support2, coef, inv_h2, inv_h, alpha, beta = k32
    zero = np.float32(0.0)
    half = np.float32(0.5)
    xi = x[i]
    yi = y[i]
    vxi = packed[i, 0]
    vyi = packed[i, 1]
    rho_i = packed[i, 2]
    pr_i = packed[i, 3]
    c_i = packed[i, 4]
    s_rho = zero
    s_ax = zero
    s_ay = zero
    m_bits = 0
    for m in range(count[i]):
        j = nbr[i, m]
        x_ij = np.float32(xi - x[j])            # the offset in float64, then rounded
        y_ij = np.float32(yi - y[j])
        r2 = x_ij * x_ij + y_ij * y_ij
        f_ij = f_r2_32(r2, coef, inv_h2, inv_h, kernel) if r2 < support2 else zero
        m_j = packed[j, 5]
        vr = (vxi - packed[j, 0]) * x_ij + (vyi - packed[j, 1]) * y_ij
        s_rho += m_j * vr * f_ij                                      # E1
        if with_beta:
            mu = h * vr / (r2 + eta2)                                 # E5
            pi_ij = (-alpha * half * (c_i + packed[j, 4]) * mu + beta * mu * mu) / (half * (rho_i + packed[j, 2]))  # E4
        else:
            # E4 with beta = 0, E5 put in (as in _pv_row)
            pi_ij = -alpha * h * vr * (c_i + packed[j, 4]) / ((r2 + eta2) * (rho_i + packed[j, 2]))
        c_ij = m_j * (pr_i + packed[j, 3] + (pi_ij if vr < zero else zero)) * f_ij   # E2
        s_ax -= c_ij * x_ij
        s_ay -= c_ij * y_ij
        if with_beta:
            m_bits = max(m_bits, f64_as_i64(np.float64(-mu) if (vr < zero and r2 < support2) else 0.0))
    return s_rho, s_ax, s_ay, m_bits


@vjit
def pressure_viscosity32(particles, n, nbr, count, x, y, packed, k32, kernel, drho, ax, ay, mu_max,
                         with_beta=True):
    """:func:`pressure_viscosity` with each pair in float32 arithmetic (the
    module docstring): the fields of j from one 32-byte row of ``packed``
    (:func:`pack32`, current on every row a pair reads), the constants
    ``k32`` from :func:`float32_constants`."""
    for s in prange(n):
        i = particles[s]
        if kernel == GAUSSIAN:
            if with_beta:
                r = _pv_row32(i, nbr, count, x, y, packed, k32, GAUSSIAN, True)
            else:
                r = _pv_row32(i, nbr, count, x, y, packed, k32, GAUSSIAN, False)
        elif with_beta:
            r = _pv_row32(i, nbr, count, x, y, packed, k32, WENDLAND_C2, True)
        else:
            r = _pv_row32(i, nbr, count, x, y, packed, k32, WENDLAND_C2, False)
        drho[i] += r[0]
        ax[i] += r[1]
        ay[i] += r[2]
        if with_beta:
            mu_max[i] = i64_as_f64(r[3])
