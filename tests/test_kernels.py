"""Tier 1: properties of the smoothing kernels and of the cell grid."""
import os
import math
import subprocess
import sys

import numpy as np
from pathlib import Path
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
            "mpisph.kernels.smoothing, mpisph.kernels.neighbours, mpisph.kernels.walls, mpisph.effects; "
            "sys.exit(1 if 'mpi4py' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def block_of_particles(n_side=(20, 12), dx=0.1, jitter=0.02, seed=3):
    """A disordered, moving block with Tait-like fields (for the pair loops)."""
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.arange(n_side[0]) * dx, np.arange(n_side[1]) * dx)
    x = gx.ravel() + jitter * rng.standard_normal(gx.size)
    y = gy.ravel() + jitter * rng.standard_normal(gx.size)
    n = len(x)
    vx, vy = rng.standard_normal(n), rng.standard_normal(n)
    rho = 1000 * (1 + 0.01 * rng.standard_normal(n))
    pr = 1e5 * (rho / 1000 - 1) / rho ** 2
    snd = 30 * (rho / 1000) ** 3
    mass = rho * dx * dx
    return dict(x=x, y=y, vx=vx, vy=vy, rho=rho, pr=pr, snd=snd, mass=mass, n=n)


def neighbour_list(p, radius, cs, n_owned=None):
    """Bin the particles of ``p`` and build their fluid-pair list."""
    from mpisph.kernels import neighbours
    n = p["n"]
    n_owned = n if n_owned is None else n_owned
    nx, ny = int(np.ceil(2.5 / cs)), int(np.ceil(1.7 / cs))
    x0, y0 = -0.3, -0.3
    start = np.zeros(nx * ny + 1, np.int64)
    order = np.zeros(n, np.int64)
    kgrid.bin_particles(p["x"], p["y"], np.arange(n, dtype=np.int64), n, x0, y0, 1 / cs, 0, nx, ny, start, order)
    nbr = np.zeros((n, 64), np.uint32)
    count = np.zeros(n, np.uint32)
    halo = np.zeros(n, np.bool_)
    top = neighbours.fluid_pairs(n_owned, p["x"], p["y"], order, x0, y0, 1 / cs, 0, nx, ny, start, radius,
                                 nbr, count, halo)
    assert top < nbr.shape[1]
    return nbr, count, halo, (x0, y0, cs, nx, ny, order, start)


def test_neighbour_list_holds_every_pair_in_cell_and_id_order():
    p = block_of_particles()
    n, radius = p["n"], 0.396
    n_owned = n - 40                 # the last 40 play the halo
    nbr, count, halo, (x0, y0, cs, nx, ny, order, start) = neighbour_list(p, radius, cs=radius / 2, n_owned=n_owned)
    x, y = p["x"], p["y"]
    cell = kgrid.cell_codes(x, y, n, x0, y0, 1 / cs, 0, nx, ny)
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n)       # position of each particle in the cell-ordered array
    for i in range(n_owned):
        row = nbr[i, :count[i]].astype(np.int64)
        want = np.flatnonzero((np.hypot(x - x[i], y - y[i]) < radius) & (np.arange(n) != i))
        assert set(row) == set(want)
        # the block's columns left to right, each column's cells upward, ids within a cell
        ix, iy = cell[row] // ny, cell[row] % ny
        key = ix * 10 ** 6 + rank[row]
        assert np.all(np.diff(key) > 0), i
        assert np.all(np.abs(iy - cell[i] % ny) <= 2) and np.all(np.abs(ix - cell[i] // ny) <= 2)
        assert halo[i] == bool(np.any(row >= n_owned))
    assert halo[:n_owned].any() and not halo[:n_owned].all()


def reference_sums(p, h, kernel, alpha, beta):
    """E1, E2 (pressure + E4 viscosity) by brute force over all pairs (numpy)."""
    x, y, vx, vy, rho, pr, snd, mass = (p[k] for k in ("x", "y", "vx", "vy", "rho", "pr", "snd", "mass"))
    dxm, dym = x[:, None] - x[None, :], y[:, None] - y[None, :]
    r = np.hypot(dxm, dym)
    F = np.vectorize(lambda rr: f(rr, h, kernel))(r)
    np.fill_diagonal(F, 0.0)
    vr = (vx[:, None] - vx[None, :]) * dxm + (vy[:, None] - vy[None, :]) * dym
    mu = h * vr / (r ** 2 + 0.01 * h * h)
    pi = np.where(vr < 0, (-alpha * 0.5 * (snd[:, None] + snd[None, :]) * mu + beta * mu ** 2)
                  / (0.5 * (rho[:, None] + rho[None, :])), 0.0)
    c = mass[None, :] * (pr[:, None] + pr[None, :] + pi) * F
    mu_max = np.where((vr < 0) & (F != 0), -mu, 0.0).max(axis=1)
    return (mass[None, :] * vr * F).sum(1), -(c * dxm).sum(1), -(c * dym).sum(1), mu_max


@pytest.mark.parametrize("kernel", [GAUSSIAN, WENDLAND_C2])
def test_pair_loops_give_the_brute_force_sums(kernel):
    """pressure_viscosity over the neighbour list = E1, E2, E4 summed over
    all pairs (numpy, O(n^2)); continuity_pressure followed by
    artificial_viscosity = pressure_viscosity (rounding order aside); the
    loop without the beta term (``with_beta=False``) = the loop with it at
    beta = 0, to rounding."""
    from mpisph.kernels import pairs
    p = block_of_particles()
    n, h, alpha, beta = p["n"], 0.12, 0.05, 0.1
    support = SUPPORT_OVER_H[kernel] * h
    nbr, count, _, _ = neighbour_list(p, 1.1 * support, cs=0.55 * support)
    fields = [p[k] for k in ("x", "y", "vx", "vy", "rho", "pr", "snd", "mass")]
    everyone = np.arange(n, dtype=np.uint32)
    fused = [np.zeros(n) for _ in range(4)]
    pairs.pressure_viscosity(everyone, n, nbr, count, *fields, h, kernel, support, alpha, beta, *fused)
    for a, b in zip(fused, reference_sums(p, h, kernel, alpha, beta)):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
    split = [np.zeros(n) for _ in range(4)]
    x, y, vx, vy, rho, pr, snd, mass = fields
    pairs.continuity_pressure(everyone, n, nbr, count, x, y, vx, vy, pr, mass, h, kernel, support, *split[:3])
    pairs.artificial_viscosity(everyone, n, nbr, count, x, y, vx, vy, rho, snd, mass, h, kernel, support,
                               alpha, beta, split[1], split[2], split[3])
    for a, b in zip(split, fused):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
    assert np.abs(fused[3]).max() > 0                # the viscous part was exercised
    # a subset of the particles gets exactly the sums it gets in the whole set
    part = [np.zeros(n) for _ in range(4)]
    some = everyone[::3].copy()
    pairs.pressure_viscosity(some, len(some), nbr, count, *fields, h, kernel, support, alpha, beta, *part)
    for a, b in zip(part, fused):
        assert np.array_equal(a[some], b[some])
    # without the beta term (beta = 0 scenes; the beta given is then ignored): the sums of the
    # loop with it at beta = 0 and of the brute force at beta = 0, to rounding (one division
    # instead of two, and a loop compiled apart may sum its lanes in another order); mu_max
    # left alone
    at_zero = [np.zeros(n) for _ in range(4)]
    pairs.pressure_viscosity(everyone, n, nbr, count, *fields, h, kernel, support, alpha, 0.0, *at_zero)
    lean = [np.zeros(n) for _ in range(3)] + [np.full(n, -1.0)]
    pairs.pressure_viscosity(everyone, n, nbr, count, *fields, h, kernel, support, alpha, beta, *lean, False)
    for a, b, c in zip(lean[:3], at_zero[:3], reference_sums(p, h, kernel, alpha, 0.0)):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())
        assert np.allclose(a, c, rtol=1e-12, atol=1e-12 * np.abs(c).max())
    assert not np.allclose(lean[1], fused[1], rtol=1e-6, atol=0.0)     # beta = 0.1 above made a difference
    assert np.all(lean[3] == -1.0)


@pytest.mark.parametrize("kernel", [GAUSSIAN, WENDLAND_C2])
def test_float32_pair_loop_is_the_float64_loop_in_float32(kernel):
    """pressure_viscosity32 (particles.pair_float = "float32"): the sums of
    the float64 loop to 1e-6 of their largest value (float32 rounding: 2.4e-7
    was measured), with and without the beta term; its rows really are
    float32 (no operand promoted the row to float64, which would make it
    agree to 1e-12); a subset gets exactly the sums it gets in the whole set."""
    from mpisph.kernels import pairs
    p = block_of_particles()
    n, h, alpha, beta = p["n"], 0.12, 0.05, 0.1
    support = SUPPORT_OVER_H[kernel] * h
    nbr, count, _, _ = neighbour_list(p, 1.1 * support, cs=0.55 * support)
    fields = [p[k] for k in ("x", "y", "vx", "vy", "rho", "pr", "snd", "mass")]
    k32 = pairs.float32_constants(h, kernel, support, alpha, beta)
    packed = np.zeros((n, pairs.PACKED_COLUMNS), np.float32)
    pairs.pack32(0, n, *fields[2:], packed)
    assert np.array_equal(packed[:, :6], np.stack(fields[2:], axis=1).astype(np.float32))
    everyone = np.arange(n, dtype=np.uint32)
    for with_beta in (True, False):
        want = [np.zeros(n) for _ in range(4)]
        got = [np.zeros(n) for _ in range(4)]
        pairs.pressure_viscosity(everyone, n, nbr, count, *fields, h, kernel, support, alpha, beta, *want, with_beta)
        pairs.pressure_viscosity32(everyone, n, nbr, count, p["x"], p["y"], packed, k32, kernel, *got, with_beta)
        for a, b in zip(got[:3], want[:3]):
            scale = np.abs(b).max()
            assert np.abs(a - b).max() <= 1e-6 * scale
            assert np.abs(a - b).max() > 1e-10 * scale
        if with_beta:
            assert np.allclose(got[3], want[3], rtol=1e-6, atol=0) and want[3].max() > 0
        part = [np.zeros(n) for _ in range(4)]
        some = everyone[::3].copy()
        pairs.pressure_viscosity32(some, len(some), nbr, count, p["x"], p["y"], packed, k32, kernel, *part,
                                   with_beta)
        for a, b in zip(part, got):
            assert np.array_equal(a[some], b[some])
    if os.environ.get("MPISPH_NOJIT", "0") in ("", "0"):        # compiled: the row's types
        for sig in pairs._pv_row32.nopython_signatures:
            assert str(sig.return_type) == "Tuple(float32, float32, float32, int64)"


def test_exp_neg32_is_exp_to_one_float32_ulp():
    """exp_neg32 against numpy's float64 exp: within 2^-23 (one float32 ulp
    at 1; 1.15e-7 measured) on [-87, 0]; positive and tiny below."""
    from mpisph.kernels.vmath import exp_neg32
    x = -np.concatenate([np.linspace(0.0, 87.0, 100001), np.random.default_rng(1).uniform(0, 12, 20000)])
    x = x.astype(np.float32)
    got = np.array([exp_neg32(v) for v in x])
    want = np.exp(x.astype(np.float64))
    assert np.max(np.abs(got - want) / want) <= 2.0 ** -23
    assert exp_neg32(np.float32(0.0)) == 1.0 and 0.0 < exp_neg32(np.float32(-100.0)) < 2e-38


def test_exp_neg_is_exp_to_one_ulp():
    from mpisph.kernels.vmath import exp_neg, power
    x = -np.concatenate([np.linspace(0.0, 708.0, 200001), np.random.default_rng(1).uniform(0, 12, 20000)])
    got = np.array([exp_neg(v) for v in x])
    assert np.max(np.abs(got - np.exp(x)) / np.exp(x)) <= 2.3e-16
    assert exp_neg(0.0) == 1.0 and 0.0 < exp_neg(-800.0) < 3e-308
    for t in (0.97, 1.0, 1.013):
        assert power(t, 7.0, 7) == pytest.approx(t ** 7, rel=4e-16)
        assert power(t, 2.5, -1) == t ** 2.5


def test_lists_grow_rows_that_are_exactly_full():
    """A row as long as the list width would lose its last entry to the
    branch-free fill (found on 3 ranks: one particle off after 488 steps):
    NeighbourLists widens the rows and builds again."""
    from types import SimpleNamespace
    from mpisph.lists import NeighbourLists
    p = block_of_particles()
    n, radius, cs = p["n"], 0.396, 0.198
    x, y = p["x"], p["y"]
    want = [np.flatnonzero((np.hypot(x - x[i], y - y[i]) < radius) & (np.arange(n) != i)) for i in range(n)]
    widest = max(len(w) for w in want)
    nx, ny = int(np.ceil(2.5 / cs)), int(np.ceil(1.7 / cs))
    grid = SimpleNamespace(x0=-0.3, y0=-0.3, inv_cs=1 / cs, col0=0, nx=nx, ny=ny,
                           cell_start=np.zeros(nx * ny + 1, np.int64))
    order = np.zeros(n, np.int64)
    kgrid.bin_particles(x, y, np.arange(n, dtype=np.int64), n, grid.x0, grid.y0, grid.inv_cs, 0, nx, ny,
                        grid.cell_start, order)
    lists = NeighbourLists(radius, 0.0)
    lists.nbr = np.zeros((n, widest), np.uint32)
    lists.count = np.zeros(n, np.uint32)
    lists.halo = np.zeros(n, np.bool_)
    lists.build(SimpleNamespace(n_owned=n, x=x, y=y), grid, order, None, None, None)
    assert lists.nbr.shape[1] > widest
    for i in range(n):
        assert np.array_equal(np.sort(lists.nbr[i, :lists.count[i]]), want[i])


@pytest.mark.parametrize("gamma", [7.0, 7.5])
def test_fused_equation_of_state_pass_equals_the_two_passes(gamma):
    # the particle pass of pressure + artificial viscosity fused (effects/fused.py): the same bits
    from mpisph.kernels import integrate
    from mpisph.kernels.vmath import whole_exponent
    rho = np.random.default_rng(2).uniform(980.0, 1030.0, 200)
    rho0, c_s = 1000.0, 40.0
    b, e = rho0 * c_s ** 2 / gamma, 0.5 * (gamma - 1.0)
    p1, pr1, c1, p2, pr2, c2 = (np.zeros(200) for _ in range(6))
    integrate.tait_pressure_factor(5, 190, rho, rho0, b, gamma, whole_exponent(gamma), p1, pr1)
    integrate.sound_speed(5, 190, rho, rho0, c_s, e, whole_exponent(e), c1)
    integrate.tait_and_sound_speed(5, 190, rho, rho0, b, gamma, whole_exponent(gamma), c_s, e, whole_exponent(e),
                                   p2, pr2, c2)
    assert np.array_equal(p1, p2) and np.array_equal(pr1, pr2) and np.array_equal(c1, c2)
    assert np.all(c2[5:190] > 0) and np.all(c2[:5] == 0)


def test_numba_cache_folder_follows_every_source_file(tmp_path):
    """numba checks a cached function against its own file only: a loop of
    pairs.py would keep a stale kernel inlined from smoothing.py.  The cache
    folder is named by a hash of all of mpisph's sources, so an edit of any
    file moves it, and the old folder is removed."""
    import shutil
    from pathlib import Path
    pkg = Path(__file__).resolve().parents[1] / "mpisph"
    shutil.copytree(pkg, tmp_path / "mpisph", ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    ask = [sys.executable, "-c", "import mpisph.jit, numba, os; os.makedirs(numba.config.CACHE_DIR); "
           "print(numba.config.CACHE_DIR)"]
    first = Path(subprocess.run(ask, cwd=tmp_path, env=env, capture_output=True, text=True, check=True).stdout.strip())
    assert first.parent == tmp_path / "mpisph" / "__pycache__" and first.is_dir()
    again = Path(subprocess.run(ask[:2] + [ask[2].replace("os.makedirs(numba.config.CACHE_DIR); ", "")], cwd=tmp_path,
                                env=env, capture_output=True, text=True, check=True).stdout.strip())
    assert again == first                                   # same sources, same folder
    with open(tmp_path / "mpisph" / "kernels" / "smoothing.py", "a") as fh:
        fh.write("\n# an edit\n")
    moved = Path(subprocess.run(ask, cwd=tmp_path, env=env, capture_output=True, text=True, check=True).stdout.strip())
    assert moved != first and moved.is_dir() and not first.exists()


def test_a_run_over_a_cold_cache_equals_one_over_a_warm_cache(tmp_path):
    """A kernel compiled in a process gives other last bits than the same
    kernel loaded from numba's cache (docs/log/testing.md, 2026-12-20), so
    ``mpisph run`` makes every rank load: over a cold cache folder, rank 0
    first fills it with ``mpisph warmup`` in a subprocess.  One side of the
    pair here starts from an empty cache (2 ranks: the warm-up compiles, the
    ranks load), the other from the cache the first left (1 rank): the final
    particles are bitwise the same."""
    import h5py
    from conftest import mpirun
    from mpisph.jit import WARM_MARK, source_hash
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    scene = Path(__file__).resolve().parent / "channel_tiny.toml"
    runs = []
    for n in (2, 1):
        out = tmp_path / f"run{n}"
        r = mpirun(n, ["-m", "mpisph", "run", scene, "--out", out, "--stop-after-steps", "300"], timeout=900,
                   env=env)
        assert r.returncode == 0, r.stdout + r.stderr
        assert ("compiling the numba kernels into the cache first" in r.stderr) == (n == 2), r.stderr
        runs.append(out)
    assert (tmp_path / "cache" / f"numba-{source_hash()}" / WARM_MARK).is_file()
    state = []
    for out in runs:
        with h5py.File(out / "checkpoint_000000300.h5", "r") as h:
            g = h["particles"]
            order = np.argsort(g["id"][:])
            state.append({k: g[k][:][order] for k in ("id", "x", "y", "vx", "vy", "rho")})
    for k in state[0]:
        assert np.array_equal(state[0][k], state[1][k]), k