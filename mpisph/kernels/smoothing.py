"""Smoothing kernels W(r, h) in 2D and F(r, h) = (1/r) dW/dr.

The gradient is grad_i W_ij = r_ij * F(|r_ij|, h), so pair loops never
divide by r (no 0/0 for coincident particles).

Kernel ids (used by every pair loop; the branch is the same for all pairs
and predicts perfectly):

* ``GAUSSIAN`` (docs/method.md section 1, the paper's kernel):
  W = exp(-(r/h)^2) / (pi h^2), truncated at r = 3h.
* ``WENDLAND_C2`` (option): W = 7/(4 pi h^2) (1 - q/2)^4 (2q + 1), q = r/h,
  support 2h.
"""
import math

import numpy as np

from ..jit import VECTOR_FASTMATH, jit
from .vmath import exp_neg, exp_neg32

GAUSSIAN = 0
WENDLAND_C2 = 1

KERNELS = {"gaussian": GAUSSIAN, "wendland_c2": WENDLAND_C2}
SUPPORT_OVER_H = {GAUSSIAN: 3.0, WENDLAND_C2: 2.0}


@jit
def w(r, h, kernel):
    """Kernel value W(r, h) (2D), zero beyond the support."""
    q = r / h
    if kernel == GAUSSIAN:
        if q >= 3.0:
            return 0.0
        return math.exp(-q * q) / (math.pi * h * h)
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return 7.0 / (4.0 * math.pi * h * h) * t * t * t * t * (2.0 * q + 1.0)


@jit
def f(r, h, kernel):
    """(1/r) dW/dr, finite at r = 0; zero beyond the support."""
    q = r / h
    if kernel == GAUSSIAN:
        if q >= 3.0:
            return 0.0
        # dW/dr = -2 r / h^2 W
        return -2.0 * math.exp(-q * q) / (math.pi * h * h * h * h)
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    # dW/dr = 7/(4 pi h^2) * (-5 q) t^3 / h
    return -35.0 / (4.0 * math.pi * h * h * h * h) * t * t * t


@jit(error_model="numpy", fastmath=set(VECTOR_FASTMATH))   # as the pair loops it is inlined into (jit.vjit)
def f_r2(r2, h, kernel):
    """F as a function of r^2 for r^2 < support^2, the pair loops' form:
    branch-free and vectorisable (the Gaussian through :func:`vmath.exp_neg`,
    no square root; Wendland C2 with its square root).  Same values as
    :func:`f` to rounding inside the support; beyond it the value is
    meaningless, and the caller masks it (``f_r2(...) if r2 < support2 else
    0.0``): one select per pair, not two (what the second one and the
    missing flags cost: docs/log/performance.md, 2026-12-17 evening)."""
    h2 = h * h
    if kernel == GAUSSIAN:
        return -2.0 / (math.pi * h2 * h2) * exp_neg(-r2 * (1.0 / h2))
    t = 1.0 - 0.5 * math.sqrt(r2) / h
    return -35.0 / (4.0 * math.pi * h2 * h2) * t * t * t


def f_r2_constants(h, kernel):
    """(coef, 1/h^2, 1/h) in float32 for :func:`f_r2_32`: F = coef exp(-r^2/h^2)
    (Gaussian) or coef (1 - r/(2h))^3 (Wendland C2), rounded once."""
    h2 = h * h
    coef = -2.0 / (math.pi * h2 * h2) if kernel == GAUSSIAN else -35.0 / (4.0 * math.pi * h2 * h2)
    return np.float32(coef), np.float32(1.0 / h2), np.float32(1.0 / h)


@jit(error_model="numpy", fastmath=set(VECTOR_FASTMATH))
def f_r2_32(r2, coef, inv_h2, inv_h, kernel):
    """:func:`f_r2` in float32 arithmetic (float32 arguments, constants from
    :func:`f_r2_constants`); the same masking by the caller."""
    if kernel == GAUSSIAN:
        return coef * exp_neg32(-r2 * inv_h2)
    t = np.float32(1.0) - np.float32(0.5) * np.sqrt(r2) * inv_h
    return coef * t * t * t
