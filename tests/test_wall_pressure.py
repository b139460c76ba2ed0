"""The wall's missing pressure term (mpisph.effects.wall_pressure): what a
fluid beyond a flat wall would add to E1 and E2, checked against the
half-plane's analytic line integral and against E2's own sum."""
import math

import numpy as np
import pytest

from mpisph.kernels import smoothing
from mpisph.kernels import walls as kwalls

H = 0.15          # h = 1.5 dx at dx = 0.1 m
DX = 0.1
GAUSS = smoothing.KERNELS["gaussian"]


def bed(dxc, half_width):
    wx = np.arange(-round(half_width / dxc), round(half_width / dxc) + 1) * dxc
    return wx, np.zeros_like(wx), np.zeros_like(wx), np.ones_like(wx)


def term(x, y, vx, vy, p, rho, dxc, half_width=1.0):
    """drho, ax, ay the term adds to particles at (x, y) above the bed y = 0."""
    wx, wy, wnx, wny = bed(dxc, half_width)
    n = len(x)
    start = np.arange(n + 1, dtype=np.int64) * wx.size
    wnbr = np.tile(np.arange(wx.size, dtype=np.uint32), n)
    drho, ax, ay = np.zeros(n), np.zeros(n), np.zeros(n)
    kwalls.wall_pressure(np.arange(n, dtype=np.uint32), n, start, wnbr, x, y, vx, vy, wx, wy, wnx, wny, p, rho,
                         rho * DX * DX, H, GAUSS, dxc, drho, ax, ay)
    return drho, ax, ay


@pytest.mark.parametrize("d", [0.05, 0.09, 0.2, 0.4])
def test_the_term_is_the_half_planes_line_integral(d):
    """The Gaussian truncated at 3h, integrated along a line at distance d, is
    exp(-d^2/h^2) erf(sqrt(9 - d^2/h^2)) / (sqrt(pi) h): the term is
    (2 p / rho) times that along the normal in E2, and -2 rho (v.n) times
    that in E1; wall particles 0.004 m apart sum it to 5e-4."""
    line = math.exp(-(d / H) ** 2) * math.erf(math.sqrt(9 - (d / H) ** 2)) / (math.sqrt(math.pi) * H)
    p, rho, vy = np.array([9810.0]), np.array([1003.0]), np.array([-0.7])
    drho, ax, ay = term(np.array([0.0]), np.array([d]), np.array([2.0]), vy, p, rho, dxc=0.004)
    assert abs(ax[0]) < 1e-9
    assert ay[0] == pytest.approx(2 * p[0] / rho[0] * line, rel=5e-4)
    assert drho[0] == pytest.approx(-2 * rho[0] * vy[0] * line, rel=5e-4)
    assert drho[0] > 0       # moving toward the wall compresses, as a fluid beyond it would


def e2_pressure_on(x0, y0, p, rho):
    """E2's pressure sum at (x0, y0) from a lattice filling y > 0 (rows at
    dx/2, 3dx/2, ...) at uniform p and rho, written here apart from the
    project's pair loops."""
    k = np.arange(-8, 9)
    xs, ys = np.meshgrid(x0 + k * DX, (np.arange(10) + 0.5) * DX)
    rx, ry = x0 - xs.ravel(), y0 - ys.ravel()
    r = np.hypot(rx, ry)
    keep = r > 1e-12
    f = np.array([smoothing.f(ri, H, GAUSS) for ri in r[keep]])     # (1/r) dW/dr
    m = rho * DX * DX
    return (-m * 2 * p / rho ** 2 * f * rx[keep]).sum(), (-m * 2 * p / rho ** 2 * f * ry[keep]).sum()


def test_the_term_cancels_e2s_pull_toward_the_wall():
    """Uniform pressure exerts no force inside a fluid; next to a wall with no
    particles beyond it, E2 pulls the lattice's rows toward the wall.  With
    the term the pull on the column (rows summed) is gone to 1e-3 of it, and
    each row keeps under 4 % of the first row's pull (the lattice's sum is
    not the continuum's integral row by row)."""
    p, rho = 9810.0, 1000.0
    pulls, left = [], []
    for row in range(6):
        y0 = (row + 0.5) * DX
        ex, ey = e2_pressure_on(0.0, y0, p, rho)
        _, ax, ay = term(np.array([0.0]), np.array([y0]), np.zeros(1), np.zeros(1), np.array([p]),
                         np.array([rho]), dxc=0.01)
        assert abs(ex) < 1e-9 and abs(ax[0]) < 1e-9
        pulls.append(ey)
        left.append(ey + ay[0])
    assert pulls[0] < pulls[1] < pulls[2] < 0          # toward the wall, most on the first row
    assert abs(sum(left)) < 1e-3 * abs(sum(pulls))
    assert max(abs(v) for v in left) < 0.04 * abs(pulls[0])
