"""The single compilation policy of mpisph (after fbpic's ``utils/threading``).

Every numba kernel in the project is decorated with :func:`jit` (serial) or
:func:`pjit` (``parallel=True``, for loops written with ``prange``).  Both
cache compiled code on disk (``cache=True``) so that ranks started by
``mpiexec`` reuse what a serial warm-up compiled.

:func:`jit` and :func:`pjit` use no ``fastmath``.  :func:`vjit` is for the
pair loops that LLVM vectorises: it allows reassociation (so that a
neighbour range may be summed in SIMD lanes), contraction into FMA and
reciprocal rewrites, never ``nnan``/``ninf``, so NaN and Inf still reach the
blow-up guard.  Set ``MPISPH_NOJIT=1`` to run every kernel as plain Python
(debugging).
"""
import os

import numba

NOJIT = os.environ.get("MPISPH_NOJIT", "0") not in ("", "0")
# MPISPH_SIMD=0 compiles the pair loops as plain pjit kernels (no fast-math,
# Python error model): they then run scalar.  For measuring what SIMD gives
# (scripts/bench.py --levers); use a separate NUMBA_CACHE_DIR with it.
SIMD = os.environ.get("MPISPH_SIMD", "1") not in ("", "0")


def _identity(func):
    return func


def jit(func=None, **kw):
    """Serial ``numba.njit`` with the project's options (``cache=True``)."""
    if NOJIT:
        return _identity if func is None else func
    deco = numba.njit(cache=True, **kw)
    return deco if func is None else deco(func)


def pjit(func=None, **kw):
    """``numba.njit(parallel=True)`` with the project's options."""
    if NOJIT:
        return _identity if func is None else func
    deco = numba.njit(cache=True, parallel=True, **kw)
    return deco if func is None else deco(func)


# fast-math flags of the vectorised pair loops: no nnan / ninf (see above)
VECTOR_FASTMATH = frozenset({"contract", "arcp", "reassoc", "afn"})


def vjit(func=None, parallel=True, **kw):
    """``numba.njit(parallel=True)`` (or serial) for a vectorised pair loop:
    ``fastmath=VECTOR_FASTMATH`` and ``error_model="numpy"`` (a division by
    zero gives inf, as in C; numba's Python error model checks every
    division and raises, an early exit that stops the loop vectoriser)."""
    if NOJIT:
        return _identity if func is None else func
    if not SIMD:
        return (pjit if parallel else jit)(func, **kw)
    deco = numba.njit(cache=True, parallel=parallel, fastmath=set(VECTOR_FASTMATH), error_model="numpy", **kw)
    return deco if func is None else deco(func)


prange = range if NOJIT else numba.prange
