"""Kernel sums at points that are not particles (probes and gauges).

For sample points k and particles j (volume V_j = m_j / rho_j):

    out[k, 0]     = sum_j W(|r_k - r_j|, h) V_j                (the kernel sum)
    out[k, 1 + c] = sum_j W(|r_k - r_j|, h) V_j q[c, j]

so that the Shepard-normalised value of field c is out[k, 1 + c] / out[k, 0].
The sums are additive over particles: each rank sums its owned particles and
the partial sums are added over ranks.
"""
import math

from ..jit import jit
from .smoothing import w


@jit
def kernel_sums(px, py, x, y, vol, q, h, kernel, support, out):
    """Add the kernel sums of particles (x, y, vol, fields q[c, j]) at the
    points (px, py) to ``out`` (points x (1 + fields)); see the module doc."""
    nq = q.shape[0]
    r_max2 = support * support
    for k in range(px.shape[0]):
        for j in range(x.shape[0]):
            dx = px[k] - x[j]
            dy = py[k] - y[j]
            r2 = dx * dx + dy * dy
            if r2 >= r_max2:
                continue
            wv = w(math.sqrt(r2), h, kernel) * vol[j]
            out[k, 0] += wv
            for c in range(nq):
                out[k, 1 + c] += wv * q[c, j]
