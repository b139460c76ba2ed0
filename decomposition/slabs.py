"""Pure slab logic: bounds from a load histogram, owners, halo choice, packing.

No MPI here: every function takes arrays and returns arrays, so the tests can
call them directly.  Columns are the cell columns of the global grid; a slab
is a contiguous range of columns ``[edges[r], edges[r+1])``.
"""
import numpy as np

from mpisph.jit import NOJIT, jit          # the project's one compilation policy (MPISPH_NOJIT=1: plain numpy)


class DecompositionError(ValueError):
    """The domain cannot be split as asked (too short for the halo on that many ranks)."""


def balanced_edges(weights, nranks, min_cols=1, costs=None):
    """Column edges that split the load ``weights`` (one per column) evenly,
    or, given each rank's relative ``costs`` per unit of load, so that each
    slab's load times its rank's cost is the same (a slab's share of the
    load is proportional to 1 / cost).

    Parameters
    ----------
    weights : array of float, per-column load (particle count or measured cost)
    nranks : number of slabs
    min_cols : fewest columns a slab may have (at least the halo width, so
        that a halo never has to come from beyond the next slab)

    Returns
    -------
    int64 array of nranks + 1 edges, edges[0] = 0, edges[-1] = len(weights),
    strictly increasing.  With no load at all the columns are split evenly.
    """
    weights = np.asarray(weights, float)
    ncol = len(weights)
    if nranks * min_cols > ncol:
        raise DecompositionError(f"{ncol} cell columns cannot give {nranks} slabs of at least {min_cols} columns "
                                 f"each: the channel is too short for the halo on {nranks} ranks; "
                                 f"use at most {max(1, ncol // min_cols)} ranks")
    total = weights.sum()
    if total <= 0:
        cum = np.arange(1, ncol + 1, dtype=float)
        total = float(ncol)
    else:
        cum = np.cumsum(weights)
    if costs is None:
        reach = np.arange(1, nranks) / nranks           # r / nranks of the total
    else:
        share = 1.0 / np.asarray(costs, float)
        reach = np.cumsum(share / share.sum())
    edges = np.zeros(nranks + 1, np.int64)
    edges[-1] = ncol
    for r in range(1, nranks):
        # first column whose cumulative load reaches the first r slabs' share of the total
        e = int(np.searchsorted(cum, total * reach[r - 1], side="left")) + 1
        lo = edges[r - 1] + min_cols
        hi = ncol - (nranks - r) * min_cols
        edges[r] = min(max(e, lo), hi)
    return edges


def imbalance(loads):
    """Load imbalance max/mean (1 is perfect); 1 when there is no load."""
    loads = np.asarray(loads, float)
    mean = loads.mean()
    return float(loads.max() / mean) if mean > 0 else 1.0


def slab_loads(weights, edges):
    """Load of each slab for the given column weights."""
    cum = np.r_[0.0, np.cumsum(np.asarray(weights, float))]
    return cum[np.asarray(edges)[1:]] - cum[np.asarray(edges)[:-1]]


def relative_costs(costs, counts=None):
    """Each rank's measured cost per particle-step over their mean.  A rank
    without a measure (0: no particles), or with under half the mean
    ``counts`` (its per-step overhead would pass for a slow core: a channel
    filling into an almost empty slab), counts at the mean of the others."""
    costs = np.asarray(costs, float)
    known = costs > 0
    if counts is not None:
        counts = np.asarray(counts, float)
        known &= counts >= 0.5 * counts.mean()
    fill = costs[known].mean() if known.any() else 1.0
    costs = np.where(known, costs, fill)
    return costs / costs.mean()


def should_rebalance(weights, edges, new_edges, threshold, gain=1.05, costs=None):
    """Move the bounds to ``new_edges``?  (With ``costs``, the slabs' loads
    are weighed by their ranks' relative costs: see balanced_edges.)

    Only when the current imbalance passes ``threshold`` *and* the new bounds
    would improve it by the factor ``gain``: this hysteresis keeps bounds that
    cannot do better (all the load in one column, say) from being moved back
    and forth at every check.
    """
    c = 1.0 if costs is None else np.asarray(costs, float)
    now = imbalance(slab_loads(weights, edges) * c)
    new = imbalance(slab_loads(weights, new_edges) * c)
    return now > threshold and new * gain < now


def owner_of_columns(cols, edges):
    """Rank owning each column index (columns clamped to the grid)."""
    ncol = edges[-1]
    cols = np.clip(cols, 0, ncol - 1)
    return np.searchsorted(edges, cols, side="right") - 1


def columns(x, x0, cell_size):
    """Global cell column of each position (not clamped)."""
    return np.floor((np.asarray(x) - x0) / cell_size).astype(np.int64)


def halo_indices(x, lo, hi, width):
    """Indices of particles within ``width`` of the faces of slab [lo, hi).

    Returns (to_left, to_right): particles with x < lo + width, and with
    x >= hi - width.  Both are in increasing index order (deterministic).
    """
    x = np.asarray(x)
    return np.flatnonzero(x < lo + width), np.flatnonzero(x >= hi - width)


GROW = 1.5      # a message store that is too small is remade this much larger than before


class Buffers:
    """Message buffers kept across list builds.

    One flat store per name, remade GROW times larger (or as large as the
    message, if that is more) only when a message needs more than it holds,
    and never shrunk: a run whose halo stays about one size allocates none
    after its first builds.  ``rows(name, k, ncol)`` is a C-contiguous
    (k, ncol) view of the store, valid until the next call with that name.
    """

    def __init__(self):
        self._stores = {}

    def rows(self, name, k, ncol):
        need = int(k) * int(ncol)
        store = self._stores.get(name)
        if store is None or store.size < need:
            size = max(need, int(GROW * (0 if store is None else store.size)), 1)
            store = self._stores[name] = np.empty(size)
        return store[:need].reshape(int(k), int(ncol))

    def nbytes(self):
        """Bytes held by every store."""
        return sum(s.nbytes for s in self._stores.values())


def pack(arrays, idx, shift_x=0.0, out=None, compiled=None):
    """Rows idx of the given 1D float arrays as one contiguous (k, nf) buffer
    (``out`` when given, else a new one; an ``out`` with more columns than
    arrays gets the arrays in its first columns, the rest left as they are).

    The first array must be x; ``shift_x`` is added to it (periodic wrap).
    ``compiled``: copy in one compiled pass (True: the caller has checked
    :func:`compiled_ok`; None: check here).
    """
    buf = np.empty((len(idx), len(arrays))) if out is None else out
    arrays = tuple(arrays)
    if compiled or (compiled is None and compiled_ok(arrays, buf)):
        # one compiled pass: at every Runge-Kutta stage, a field-by-field
        # np.take costs more than the copy itself on a small slab
        _gather(arrays, np.asarray(idx, np.int64), float(shift_x), buf)
        return buf
    for c, a in enumerate(arrays):
        np.take(a, idx, out=buf[:, c])
    if shift_x:
        buf[:, 0] += shift_x
    return buf


def unpack(buf, arrays, start, compiled=None):
    """Write the columns of buf into rows [start, start + k) of the arrays
    (``compiled`` as in :func:`pack`)."""
    k = buf.shape[0]
    arrays = tuple(arrays)
    if compiled or (compiled is None and compiled_ok(arrays, buf)):
        _scatter(buf, arrays, start)
        return start + k
    for c, a in enumerate(arrays):
        a[start:start + k] = buf[:, c]
    return start + k


def compiled_ok(arrays, buf=None):
    """Whether the compiled copies apply: C-contiguous 1D float64 arrays (the
    fields of mpisph.particles are) and a C-contiguous (k, m) float64 buffer
    with m >= len(arrays); otherwise numpy copies."""
    if NOJIT:
        return False
    ok = buf is None or (buf.dtype == np.float64 and buf.ndim == 2 and buf.flags.c_contiguous
                         and buf.shape[1] >= len(arrays))
    return ok and all(a.dtype == np.float64 and a.ndim == 1 and a.flags.c_contiguous for a in arrays)


@jit
def _gather(arrays, idx, shift_x, buf):
    for r in range(len(idx)):
        k = idx[r]
        for c in range(len(arrays)):
            buf[r, c] = arrays[c][k]
    if shift_x != 0.0:
        for r in range(len(idx)):
            buf[r, 0] += shift_x


@jit
def _scatter(buf, arrays, start):
    for r in range(buf.shape[0]):
        for c in range(len(arrays)):
            arrays[c][start + r] = buf[r, c]
