"""The single compilation policy of mpisph (after fbpic's ``utils/threading``).

Every numba kernel in the project is decorated with :func:`jit` (serial) or
:func:`pjit` (``parallel=True``, for loops written with ``prange``).  Both
cache compiled code on disk (``cache=True``) so that ranks started by
``mpiexec`` reuse what a serial warm-up compiled.

:func:`jit` and :func:`pjit` use no ``fastmath``.  :func:`vjit` is for the
pair loops that LLVM vectorises: it allows reassociation (so that a
neighbour range may be summed in SIMD lanes), contraction into FMA and
reciprocal rewrites, never ``nnan``/``ninf``, so NaN and Inf still reach the
blow-up guard (the kernel gradient ``smoothing.f_r2``, inlined into those
loops, is compiled with the same flags).  Set ``MPISPH_NOJIT=1`` to run
every kernel as plain Python (debugging).

The cache: numba checks a cached function against its own source file
only, so a pair loop in ``kernels/pairs.py`` would keep running the old
code of a kernel it inlines from ``kernels/smoothing.py`` after that file
changed.  The cache is therefore kept in a folder named by a hash of all of
mpisph's sources (:func:`cache_dir`): any change to any of them compiles
afresh.
"""
import hashlib
import os
import shutil
from pathlib import Path

import numba

NOJIT = os.environ.get("MPISPH_NOJIT", "0") not in ("", "0")
# MPISPH_SIMD=0 compiles the pair loops as plain pjit kernels (no fast-math,
# Python error model): they then run scalar.  For measuring what SIMD gives
# (scripts/bench/bench.py --levers); use a separate NUMBA_CACHE_DIR with it.
SIMD = os.environ.get("MPISPH_SIMD", "1") not in ("", "0")


def source_hash():
    """16 hex digits of a hash of every ``.py`` file of the package and of ``MPISPH_SIMD``."""
    package = Path(__file__).resolve().parent
    digest = hashlib.sha256(f"simd={SIMD}".encode())
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir():
    """``numba-<hash>`` inside ``NUMBA_CACHE_DIR``, or inside mpisph's own
    ``__pycache__`` when that is not set; the hash is of every ``.py`` file of
    the package and of ``MPISPH_SIMD``.  In the default place the folders of
    other hashes (older sources) are removed."""
    package = Path(__file__).resolve().parent
    name = f"numba-{source_hash()}"
    user = os.environ.get("NUMBA_CACHE_DIR", "")
    if user:
        return Path(user) / name
    base = package / "__pycache__"
    if base.is_dir():
        for old in base.glob("numba-*"):
            if old.name != name:
                shutil.rmtree(old, ignore_errors=True)
    return base / name


if not NOJIT:
    numba.config.CACHE_DIR = str(cache_dir())

WARM_MARK = "warm"          # written into the cache folder by ``mpisph warmup`` once it has compiled every kernel


def is_warm():
    """Whether ``mpisph warmup`` has filled the cache folder of these sources."""
    return NOJIT or (Path(numba.config.CACHE_DIR) / WARM_MARK).is_file()


def mark_warm():
    path = Path(numba.config.CACHE_DIR)
    path.mkdir(parents=True, exist_ok=True)
    (path / WARM_MARK).write_text("every kernel of mpisph warmup is in this folder\n")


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
