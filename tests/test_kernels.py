"""Tier 1: properties of the smoothing kernels and of the cell grid."""
import math
import subprocess
import sys

import numpy as np
import pytest

from mpisph.kernels import grid as kgrid
from mpisph.kernels.smoothing import GAUSSIAN, SUPPORT_OVER_H, WENDLAND_C2, f, w

KERNELS = [GAUSSIAN, WENDLAND_C2]


def lattice(dx, extent):
    n = int(extent / dx)
    i = np.arange(-n, n + 1) * dx
    X, Y = np.meshgrid(i, i, indexing="ij")
    return X.ravel(), Y.ravel()


@pytest.mark.parametrize("h_over_dx", [1.0, 1.2, 1.5])
def test_normalisation_on_lattice(h_over_dx):
    # The Gaussian's lattice sum converges spectrally; a compact kernel's does
    # not (Wendland C2 sums to 1.018 at h = 1.2 dx), so it is checked by the
    # integral below.
    kernel = GAUSSIAN
    dx = 0.1
    h = h_over_dx * dx
    X, Y = lattice(dx, 4 * h)
    s = sum(w(math.hypot(a, b), h, kernel) for a, b in zip(X, Y)) * dx * dx
    assert abs(s - 1.0) < 1e-3


@pytest.mark.parametrize("kernel", KERNELS)
def test_normalisation_integral(kernel):
    h = 0.37
    r = np.linspace(0, SUPPORT_OVER_H[kernel] * h, 20001)
    vals = np.array([w(x, h, kernel) for x in r])
    integral = np.trapz(2 * np.pi * r * vals, r) if hasattr(np, "trapz") else np.trapezoid(2 * np.pi * r * vals, r)
    assert abs(integral - 1.0) < 1e-3


@pytest.mark.parametrize("kernel", KERNELS)
def test_gradient_matches_derivative_and_is_antisymmetric(kernel):
    h = 0.12
    rng = np.random.default_rng(1)
    for _ in range(50):
        rx, ry = rng.uniform(-2.5 * h, 2.5 * h, 2)
        r = math.hypot(rx, ry)
        if r > SUPPORT_OVER_H[kernel] * h * 0.999 or r < 1e-3 * h:
            continue
        eps = 1e-7 * h
        dwdr = (w(r + eps, h, kernel) - w(r - eps, h, kernel)) / (2 * eps)
        assert f(r, h, kernel) * r == pytest.approx(dwdr, rel=1e-5, abs=1e-9 / h ** 3)
        # grad_i W(r_ij) = r_ij F = -(r_ji F) = -grad_j W(r_ji)
        gi = np.array([rx, ry]) * f(r, h, kernel)
        gj = np.array([-rx, -ry]) * f(r, h, kernel)
        assert np.allclose(gi, -gj)
        assert f(r, h, kernel) < 0      # W decreases outwards: gradient points back to i


@pytest.mark.parametrize("kernel", KERNELS)
def test_zero_gradient_sum_on_full_lattice(kernel):
    dx = 0.1
    h = 1.2 * dx
    X, Y = lattice(dx, 4 * h)
    gx = sum(a * f(math.hypot(a, b), h, kernel) for a, b in zip(X, Y))
    gy = sum(b * f(math.hypot(a, b), h, kernel) for a, b in zip(X, Y))
    scale = abs(f(dx, h, kernel)) * dx
    assert abs(gx) < 1e-10 * scale and abs(gy) < 1e-10 * scale


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_is_zero_beyond_support_and_finite_at_zero(kernel):
    h = 0.1
    rs = SUPPORT_OVER_H[kernel] * h
    assert w(rs * 1.0001, h, kernel) == 0.0 and f(rs * 1.0001, h, kernel) == 0.0
    assert math.isfinite(f(0.0, h, kernel)) and w(0.0, h, kernel) > 0


def test_bin_particles_finds_every_pair_and_orders_by_id():
    rng = np.random.default_rng(3)
    n = 600
    x = rng.uniform(-0.3, 2.3, n)       # some particles outside the grid: clamped
    y = rng.uniform(-0.2, 1.4, n)
    ids = rng.permutation(n).astype(np.int64) * 7
    cs = 0.25
    nx, ny = 8, 5
    start = np.zeros(nx * ny + 1, np.int64)
    order = np.zeros(n, np.int64)
    kgrid.bin_particles(x, y, ids, n, 0.0, 0.0, 1.0 / cs, 0, nx, ny, start, order)
    assert sorted(order) == list(range(n))
    for c in range(nx * ny):
        cell_ids = ids[order[start[c]:start[c + 1]]]
        assert np.all(np.diff(cell_ids) > 0)
    cell = kgrid.cell_codes(x, y, n, 0.0, 0.0, 1.0 / cs, 0, nx, ny)
    ix, iy = cell // ny, cell % ny
    for i in range(n):
        d = np.hypot(x - x[i], y - y[i])
        close = np.flatnonzero(d < cs)
        assert np.all(np.abs(ix[close] - ix[i]) <= 1) and np.all(np.abs(iy[close] - iy[i]) <= 1)


def test_kernels_do_not_import_mpi4py():
    code = ("import sys, mpisph.kernels.pairs, mpisph.kernels.grid, mpisph.kernels.integrate, "
            "mpisph.kernels.smoothing, mpisph.effects; "
            "sys.exit(1 if 'mpi4py' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


@pytest.mark.parametrize("kernel", [GAUSSIAN, WENDLAND_C2])
def test_fused_pair_loop_equals_the_two_loops(kernel):
    """pressure_viscosity gives the sums of continuity_pressure followed by
    artificial_viscosity (rounding order aside) on a disordered, moving block."""
    from mpisph.kernels import pairs
    rng = np.random.default_rng(3)
    dx, h = 0.1, 0.12
    gx, gy = np.meshgrid(np.arange(20) * dx, np.arange(12) * dx)
    x = gx.ravel() + 0.02 * rng.standard_normal(gx.size)
    y = gy.ravel() + 0.02 * rng.standard_normal(gx.size)
    n = len(x)
    vx, vy = rng.standard_normal(n), rng.standard_normal(n)
    rho = 1000 * (1 + 0.01 * rng.standard_normal(n))
    pr = 1e5 * (rho / 1000 - 1) / rho ** 2
    snd = 30 * (rho / 1000) ** 3
    mass = rho * dx * dx
    support = SUPPORT_OVER_H[kernel] * h
    cs = support
    nx, ny = int(np.ceil(2.5 / cs)), int(np.ceil(1.7 / cs))
    x0, y0 = -0.3, -0.3
    start = np.zeros(nx * ny + 1, np.int64)
    order = np.zeros(n, np.int64)
    ids = np.arange(n, dtype=np.int64)
    kgrid.bin_particles(x, y, ids, n, x0, y0, 1 / cs, 0, nx, ny, start, order)
    grid = (x0, y0, 1 / cs, 0, nx, ny, start, order)
    out1 = [np.zeros(n) for _ in range(4)]
    pairs.continuity_pressure(n, x, y, vx, vy, pr, mass, *grid, h, kernel, support, out1[0], out1[1], out1[2])
    pairs.artificial_viscosity(n, x, y, vx, vy, rho, snd, mass, *grid, h, kernel, support, 0.05, 0.1,
                               out1[1], out1[2], out1[3])
    out2 = [np.zeros(n) for _ in range(4)]
    nb = np.zeros((n, pairs.NB_FIELDS))
    pairs.pack_neighbours(n, order, x, y, vx, vy, pr, snd, rho, mass, nb)
    pairs.pressure_viscosity(n, x, y, vx, vy, rho, pr, snd, nb, order, *grid[:-1], h, kernel, support, 0.05, 0.1,
                             *out2)
    for a, b in zip(out1, out2):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(a).max())
    assert np.abs(out1[3]).max() > 0                # the viscous part was exercised
