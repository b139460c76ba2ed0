"""Elementary functions that LLVM can vectorise inside a pair loop.

``math.exp`` in a numba loop is a call to libm, which stops the loop
vectoriser (numba 0.68's llvmlite has no SVML: ``numba -s`` reports "SVML
Operational: False" on this project's machines).  :func:`exp_neg` is exp
written as arithmetic: Cody-Waite reduction by ln 2 and a degree-13 Taylor
polynomial on |r| <= ln(2)/2 (two Horner chains side by side), the power of
two put together in the exponent bits.  Its relative error against
``numpy.exp`` is at most 2.3e-16 (one unit in the last place) on [-700, 0]
(tests/test_kernels.py).

It is compiled with ``fastmath={"contract"}`` only: reassociation would
undo the reduction's ``k ln2_hi + k ln2_lo`` split.  A pair loop compiled
with wider flags inlines it with its own flags kept.

:func:`exp_neg32` is the same in float32 (for the float32 pair loop,
``particles.pair_float``): a degree-7 polynomial, ln 2 split to 16 bits,
the power of two in float32's exponent bits; every operation in float32.
"""
import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ..jit import jit

LOG2E = 1.4426950408889634
LN2_HI = 0.6931471803691238        # ln 2 to 32 bits, so k ln2_hi is exact for |k| < 2^20
LN2_LO = 1.9082149292705877e-10    # ln 2 - LN2_HI
SHIFT = 6755399441055744.0         # 1.5 * 2^52: k + SHIFT holds the integer k in its low bits
# 1 / n! for n = 13 .. 0, the Taylor coefficients of exp
TAYLOR = tuple(1.0 / math.factorial(n) for n in range(13, -1, -1))


@intrinsic
def f64_as_i64(typingctx, x):
    """The bits of a float64 as an int64 (no conversion).  For x >= 0 (and
    NaN) the integers are in the order of the values, so a maximum of
    non-negative floats can be taken on their bits: an integer max reduction,
    which LLVM vectorises without the nnan flag a float max needs."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def i64_as_f64(typingctx, i):
    """An int64's bits read as a float64 (no conversion)."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@intrinsic
def f32_as_i32(typingctx, x):
    """The bits of a float32 as an int32 (no conversion)."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(32))
    return types.int32(types.float32), codegen


@intrinsic
def i32_as_f32(typingctx, i):
    """An int32's bits read as a float32 (no conversion)."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.FloatType())
    return types.float32(types.int32), codegen


C13, C12, C11, C10, C9, C8, C7, C6, C5, C4, C3, C2, C1, C0 = TAYLOR


@jit(fastmath={"contract"})
def exp_neg(x):
    """exp(x) for -708 <= x <= 0, branch-free, to 1 ulp (below -708: positive, under 3e-308)."""
    k = np.floor(x * LOG2E + 0.5)
    r = x - k * LN2_HI
    r = r - k * LN2_LO
    # the polynomial as two Horner chains, C0..C6 and r^7 (C7..C13), that
    # run side by side: half the dependency chain of one Horner sum (the pair
    # loops wait on it), and the same accuracy, as r^7 (C7 + ...) < 1.3e-7
    # adds its own rounding far below the last place of the sum
    r2 = r * r
    r7 = r2 * r2 * r2 * r
    hi = C13
    hi = hi * r + C12
    hi = hi * r + C11
    hi = hi * r + C10
    hi = hi * r + C9
    hi = hi * r + C8
    hi = hi * r + C7
    lo = C6
    lo = lo * r + C5
    lo = lo * r + C4
    lo = lo * r + C3
    lo = lo * r + C2
    lo = lo * r + C1
    lo = lo * r + C0
    p = lo + r7 * hi
    # 2^k: k + SHIFT is exact and holds k in its low bits; clamp so that the
    # exponent field stays valid (2^-1022 times p underflows to about 0)
    kb = f64_as_i64(max(k, -1022.0) + SHIFT) - f64_as_i64(SHIFT)
    return p * i64_as_f64((kb + 1023) << 52)


LOG2E_32 = np.float32(LOG2E)
LN2_HI_32 = np.float32(0.693145751953125)   # ln 2 to 16 bits, so k ln2_hi is exact in float32 for |k| < 2^8
LN2_LO_32 = np.float32(0.6931471805599453 - 0.693145751953125)
SHIFT_32 = np.float32(12582912.0)           # 1.5 * 2^23: k + SHIFT_32 holds the integer k in its low bits
HALF_32 = np.float32(0.5)
K_MIN_32 = np.float32(-126.0)
D7, D6, D5, D4, D3, D2, D1, D0 = (np.float32(1.0 / math.factorial(n)) for n in range(7, -1, -1))


@jit(fastmath={"contract"})
def exp_neg32(x):
    """exp(x) of a float32 x in [-87, 0], in float32 arithmetic, branch-free
    (below -87: positive, under 2e-38): :func:`exp_neg` with a degree-7
    polynomial (its truncation, r^8 / 8! < 6e-9, is below float32's last place)."""
    k = np.floor(x * LOG2E_32 + HALF_32)
    r = x - k * LN2_HI_32
    r = r - k * LN2_LO_32
    r4 = (r * r) * (r * r)
    hi = D7
    hi = hi * r + D6
    hi = hi * r + D5
    hi = hi * r + D4
    lo = D3
    lo = lo * r + D2
    lo = lo * r + D1
    lo = lo * r + D0
    p = lo + r4 * hi
    kb = f32_as_i32(max(k, K_MIN_32) + SHIFT_32) - f32_as_i32(SHIFT_32)
    return p * i32_as_f32(np.int32((kb + np.int32(127)) << np.int32(23)))


@jit
def power(t, e, e_int):
    """t ** e, by repeated multiplication when e is a small whole number
    (``e_int`` = e as an int, or -1): vectorisable and exact to rounding."""
    if e_int < 0:
        return t ** e
    out = 1.0
    b = t
    n = e_int
    while n > 0:
        if n & 1:
            out *= b
        b *= b
        n >>= 1
    return out


def whole_exponent(e):
    """``e`` as an int for :func:`power` when it is a whole number in [0, 64], else -1."""
    return int(e) if float(e).is_integer() and 0 <= e <= 64 else -1
