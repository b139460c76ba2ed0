"""Point-wise kernels: equation of state, Runge-Kutta updates, reductions."""
import math

import numpy as np

from ..jit import jit, pjit, prange
from .vmath import power


@pjit
def add_acceleration(n, gx, gy, ax, ay):
    """A uniform acceleration (gx, gy) on particles [0, n): E2's body force g, or a body force."""
    for i in prange(n):
        ax[i] += gx
        ay[i] += gy


@pjit
def tait_pressure(n, rho, rho0, b, gamma, p):
    """E3 Tait equation of state: p = B ((rho/rho0)^gamma - 1), B = rho0 c_s^2 / gamma."""
    for i in prange(n):
        p[i] = b * ((rho[i] / rho0) ** gamma - 1.0)


@jit
def _tait(rho, rho0, b, gamma, gamma_int):
    """(p, p / rho^2) of one particle: E3."""
    p = b * (power(rho / rho0, gamma, gamma_int) - 1.0)
    return p, p / (rho * rho)


@jit
def _sound(rho, rho0, c_s, e, e_int):
    """The local Tait sound speed c_s (rho / rho0)^e of one particle."""
    return c_s * power(rho / rho0, e, e_int)


@pjit
def tait_pressure_factor(lo, hi, rho, rho0, b, gamma, gamma_int, p, pr):
    """E3 on particles [lo, hi), and pr = p / rho^2, the factor of the
    pressure term of E2.  ``gamma_int``: gamma as a whole number (vmath.
    whole_exponent), so that the power is a few multiplications."""
    for i in prange(lo, hi):
        p[i], pr[i] = _tait(rho[i], rho0, b, gamma, gamma_int)


@pjit
def sound_speed(lo, hi, rho, rho0, c_s, e, e_int, c):
    """Local Tait sound speed c = c_s (rho/rho0)^e, e = (gamma - 1) / 2, on
    particles [lo, hi) (``e_int``: e as a whole number, or -1)."""
    for i in prange(lo, hi):
        c[i] = _sound(rho[i], rho0, c_s, e, e_int)


@pjit
def tait_and_sound_speed(lo, hi, rho, rho0, b, gamma, gamma_int, c_s, e, e_int, p, pr, c):
    """:func:`tait_pressure_factor` and :func:`sound_speed` in one pass (the
    same per-particle functions, so the same bits): the particle pass of a
    scene with both pressure and artificial viscosity, one call instead of two."""
    for i in prange(lo, hi):
        p[i], pr[i] = _tait(rho[i], rho0, b, gamma, gamma_int)
        c[i] = _sound(rho[i], rho0, c_s, e, e_int)


@jit
def tait_density(p, rho0, b, gamma):
    """Inverse of E3: the density that gives pressure p."""
    return rho0 * (1.0 + p / b) ** (1.0 / gamma)


# time.integrator -> the weights of its stages' rates in the step's momentum update, one per force
# evaluation: "rk3" is the paper's Shu-Osher RK3 (u(t + dt) = u + dt (L0 + L1 + 4 L2) / 6); "symplectic"
# (beyond the paper) the predictor-corrector of symplectic_close.  The wall tallies weigh their stage
# forces by them, and mpisph.cost prices a step by their number.
STAGE_WEIGHTS = {"rk3": (1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0), "symplectic": (0.0, 1.0)}


@pjit
def rk_stage(n, a, bw, dt, x_n, y_n, vx_n, vy_n, rho_n,
             x, y, vx, vy, rho, ax, ay, drho):
    """One stage of the TVD (Shu-Osher) third-order Runge-Kutta scheme.

    u <- a u_n + bw (u + dt L(u)), with u_n the step's start (x_n, ..., rho_n)
    and L = (v, a, drho/dt);
    (a, bw) = (0, 1), (3/4, 1/4), (1/3, 2/3) for the three stages.
    """
    for i in prange(n):
        xn = a * x_n[i] + bw * (x[i] + dt * vx[i])
        yn = a * y_n[i] + bw * (y[i] + dt * vy[i])
        vxn = a * vx_n[i] + bw * (vx[i] + dt * ax[i])
        vyn = a * vy_n[i] + bw * (vy[i] + dt * ay[i])
        rn = a * rho_n[i] + bw * (rho[i] + dt * drho[i])
        x[i] = xn
        y[i] = yn
        vx[i] = vxn
        vy[i] = vyn
        rho[i] = rn


@pjit
def symplectic_close(n, dt, x_n, y_n, vx_n, vy_n, rho_n, x, y, vx, vy, rho, ax, ay, drho):
    """The corrector of the symplectic scheme, from the rates at the half step
    (the predictor is ``rk_stage`` with (a, bw) = (0, 1) over dt / 2):
    v = v_n + dt a, x = x_n + dt (v_n + v) / 2, and
    rho = rho_n (2 - eps) / (2 + eps) with eps = -dt (drho/dt) / rho at the half step."""
    for i in prange(n):
        vxn = vx_n[i] + dt * ax[i]
        vyn = vy_n[i] + dt * ay[i]
        x[i] = x_n[i] + 0.5 * dt * (vx_n[i] + vxn)
        y[i] = y_n[i] + 0.5 * dt * (vy_n[i] + vyn)
        eps = -dt * drho[i] / rho[i]
        rho[i] = rho_n[i] * (2.0 - eps) / (2.0 + eps)
        vx[i] = vxn
        vy[i] = vyn


@jit
def max_speed_accel(n, vx, vy, ax, ay):
    """(max |v|, max |a|) over the first n particles; NaN propagates."""
    vm = 0.0
    am = 0.0
    for i in range(n):
        v2 = vx[i] * vx[i] + vy[i] * vy[i]
        a2 = ax[i] * ax[i] + ay[i] * ay[i]
        if not (v2 <= vm):      # also true for NaN, which then sticks
            vm = v2
        if not (a2 <= am):
            am = a2
    return math.sqrt(vm), math.sqrt(am)


@jit
def diagnostics(n, x, y, vx, vy, rho, mass):
    """Sums and extremes for the global diagnostics of one rank.

    Returns (mass, momentum x, momentum y, kinetic energy, max |v|,
    min rho, max rho, number of non-finite particles).
    """
    m = 0.0
    px = 0.0
    py = 0.0
    ke = 0.0
    vmax = 0.0
    rmin = np.inf
    rmax = -np.inf
    bad = 0
    for i in range(n):
        ok = (np.isfinite(x[i]) and np.isfinite(y[i]) and np.isfinite(vx[i])
              and np.isfinite(vy[i]) and np.isfinite(rho[i]))
        if not ok:
            bad += 1
            continue
        m += mass[i]
        px += mass[i] * vx[i]
        py += mass[i] * vy[i]
        v2 = vx[i] * vx[i] + vy[i] * vy[i]
        ke += 0.5 * mass[i] * v2
        if v2 > vmax:
            vmax = v2
        if rho[i] < rmin:
            rmin = rho[i]
        if rho[i] > rmax:
            rmax = rho[i]
    return m, px, py, ke, math.sqrt(vmax), rmin, rmax, bad
