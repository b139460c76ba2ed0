"""The single compilation policy of mpisph (after fbpic's ``utils/threading``).

Every numba kernel in the project is decorated with :func:`jit` (serial) or
:func:`pjit` (``parallel=True``, for loops written with ``prange``).  Both
cache compiled code on disk (``cache=True``) so that ranks started by
``mpiexec`` reuse what a serial warm-up compiled.

No ``fastmath``: NaN/Inf detection (the blow-up guard) must keep working.
Set ``MPISPH_NOJIT=1`` to run every kernel as plain Python (debugging).
"""
import os

import numba

NOJIT = os.environ.get("MPISPH_NOJIT", "0") not in ("", "0")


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


prange = range if NOJIT else numba.prange
