"""Particle storage: structure of arrays, owned first, halo copies after.

``Fluid`` holds the moving particles: indices ``[0, n_owned)`` are owned by
this rank, ``[n_owned, n_total)`` are read-only halo copies sent by the
neighbouring slabs (LAMMPS ``borders()``).  Every particle carries a global
``id`` that never changes; results are compared by id.

``Walls`` holds the fixed wall particles of this rank (its slab plus a halo),
each with the unit normal of its wall segment pointing into the fluid.
"""
import numpy as np

# Fields that travel with a particle when it migrates, in this order.
STATE_FIELDS = ("x", "y", "vx", "vy", "rho", "mass")
# p: pressure (E3); pr = p / rho^2 and c (local sound speed): per-particle
# factors computed once per stage so that pair loops do no pow or division
FLOAT_FIELDS = STATE_FIELDS + ("p", "pr", "c", "x_n", "y_n", "vx_n", "vy_n", "rho_n", "ax", "ay", "drho", "mu_max")
INT_FIELDS = ("id",)


class Fluid:
    """Moving particles of one rank."""

    def __init__(self, capacity=0):
        self.n_owned = 0
        self.n_total = 0
        # counts the changes of which particle sits at which index (set, permute,
        # keep, append): neighbour lists built before the last one are stale
        self.edits = 0
        self._alloc(max(int(capacity), 16))

    def _alloc(self, cap):
        old = getattr(self, "capacity", 0)
        for name in FLOAT_FIELDS:
            a = np.zeros(cap)
            if old:
                a[:self.n_total] = getattr(self, name)[:self.n_total]
            setattr(self, name, a)
        for name in INT_FIELDS:
            a = np.zeros(cap, np.int64)
            if old:
                a[:self.n_total] = getattr(self, name)[:self.n_total]
            setattr(self, name, a)
        self.capacity = cap

    def reserve(self, n):
        """Make room for n particles (owned + halo); grows by 1.5x, never in the stage loop."""
        if n > self.capacity:
            self._alloc(max(n, int(1.5 * self.capacity)))

    def set_owned(self, fields):
        """Replace all particles by the given arrays (dict name -> array), dropping the halo."""
        self.edits += 1
        n = len(fields["x"])
        self.n_owned = self.n_total = 0
        self.reserve(n)
        for name in STATE_FIELDS:
            getattr(self, name)[:n] = fields[name]
        self.id[:n] = fields["id"]
        self.n_owned = self.n_total = n

    def permute_owned(self, perm):
        """Reorder the owned particles (perm: new position -> old index)."""
        self.edits += 1
        n = self.n_owned
        for name in STATE_FIELDS + ("id",):
            a = getattr(self, name)
            a[:n] = a[:n][perm]

    def keep_owned(self, mask):
        """Keep the owned particles where mask is True (drops the halo)."""
        self.edits += 1
        k = int(mask.sum())
        for name in STATE_FIELDS + ("id",):
            a = getattr(self, name)
            a[:k] = a[:self.n_owned][mask]
        self.n_owned = self.n_total = k

    def append_owned(self, fields, ids):
        """Append particles received by migration (drops the halo)."""
        self.edits += 1
        k = len(ids)
        self.n_total = self.n_owned
        self.reserve(self.n_owned + k)
        s = slice(self.n_owned, self.n_owned + k)
        for i, name in enumerate(STATE_FIELDS):
            getattr(self, name)[s] = fields[i]
        self.id[s] = ids
        self.n_owned += k
        self.n_total = self.n_owned


class Walls:
    """Fixed wall particles of one rank (owned wall particles, then halo)."""

    def __init__(self, x, y, nx, ny, ids):
        self.x = np.ascontiguousarray(x, float)
        self.y = np.ascontiguousarray(y, float)
        self.nx = np.ascontiguousarray(nx, float)
        self.ny = np.ascontiguousarray(ny, float)
        self.id = np.ascontiguousarray(ids, np.int64)

    @property
    def n(self):
        return len(self.x)

    def subset(self, mask):
        return Walls(self.x[mask], self.y[mask], self.nx[mask], self.ny[mask], self.id[mask])
