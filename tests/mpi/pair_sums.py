"""Write the pair loops' sums on fixed random particles to an .npz file
(tests/test_kernels.py runs it twice over one empty numba cache: the first
process compiles the loops, the second loads them)."""
import sys

import numpy as np

from mpisph.kernels import pairs
from mpisph.kernels.smoothing import GAUSSIAN, WENDLAND_C2

rng = np.random.default_rng(0)
n, m = 300, 40
x, y = rng.random(n) * 2, rng.random(n) * 2
vx, vy = rng.normal(size=n), rng.normal(size=n)
rho, pr = 1000 + rng.random(n), rng.random(n) * 1e-3
c, mass = 30 + rng.random(n), np.ones(n)
nbr = np.array([rng.permutation(n)[:m] for _ in range(n)], np.int64)
count = np.full(n, m, np.int64)
parts = np.arange(n, dtype=np.int64)
out = {}
for kernel, support in ((GAUSSIAN, 0.9), (WENDLAND_C2, 0.6)):
    for beta in (0.0, 0.5):
        r = [np.zeros(n) for _ in range(4)]
        pairs.pressure_viscosity(parts, n, nbr, count, x, y, vx, vy, rho, pr, c, mass, 0.3, kernel, support,
                                 0.01, beta, *r, beta != 0.0)
        out[f"pressure_viscosity_{kernel}_{beta}"] = np.concatenate(r)
        r = [np.zeros(n) for _ in range(3)]
        pairs.artificial_viscosity(parts, n, nbr, count, x, y, vx, vy, rho, c, mass, 0.3, kernel, support,
                                   0.01, beta, *r)
        out[f"artificial_viscosity_{kernel}_{beta}"] = np.concatenate(r)
    r = [np.zeros(n) for _ in range(3)]
    pairs.continuity_pressure(parts, n, nbr, count, x, y, vx, vy, pr, mass, 0.3, kernel, support, *r)
    out[f"continuity_pressure_{kernel}"] = np.concatenate(r)
np.savez(sys.argv[1], **out)
