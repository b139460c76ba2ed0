"""Point probes and free-surface gauges, recorded as time series in ``probes.h5``.

A scene's ``[[probes]]`` are named points (x, y); each sample is the
Shepard-normalised SPH interpolation of the fluid particles around the point,

    f(r) = sum_j f_j W(|r - r_j|, h) V_j / sum_j W(|r - r_j|, h) V_j,   V_j = m_j / rho_j,

for the pressure p (E3 from each particle's density), vx and vy, with the
scene's kernel and h.  The denominator, the kernel sum S (1 inside the
fluid, about 1/2 at a free surface or a wall), is recorded too; where S is
below PROBE_MIN_SUM (no fluid near the point) the values are NaN.

A scene's ``[[gauges]]`` give the free-surface elevation above an x: the
kernel sum is evaluated at points every dx/4 up the vertical line from
``y_min_m`` to ``y_max_m``, and the surface is the highest height where S
falls through 1/2 (linear between the two points around it), the level at
which a half-filled kernel sits on the surface; NaN when S < 1/2 all along
the line.  Heights are y values of the scene's frame (the channel's,
tilted with its bed when the scene tilts gravity).

Every series (a probe or a gauge) has its own ``interval_s``; all are
sampled at t0 and then at the first step at or after each multiple of
their interval.  The sums are per rank over its owned particles and added
over the ranks (one reduction per sampling step), so the values do not
depend on the rank count beyond rounding; rank 0 writes the file (a few
numbers per sample).  Layout: ``/probes/<name>`` with attributes ``x_m``,
``y_m``, ``interval_s``, ``records``, and datasets ``time``, ``p``, ``vx``,
``vy``, ``kernel_sum``; ``/gauges/<name>`` with ``x_m``, ``y_min_m``,
``y_max_m``, ``interval_s``, ``records`` and ``time``, ``eta``.  Datasets
grow by chunks; ``records`` counts the rows written and is raised after
they are flushed.  A restart keeps the rows up to the checkpoint and goes on
from there: no gap, no duplicate.
"""
import math
import os

import h5py
import numpy as np

from .kernels import integrate
from .kernels.sample import kernel_sums
from .output import _attr

PROBE_MIN_SUM = 0.1      # a probe whose kernel sum is below this has no fluid near: NaN
SURFACE_SUM = 0.5        # a gauge's surface: where the kernel sum falls through this
FIELDS = {"probes": {"p": "Pa", "vx": "m/s", "vy": "m/s", "kernel_sum": "1"}, "gauges": {"eta": "m"}}
CHUNK = 256


class ProbeRecorder:
    def __init__(self, folder, scene, decomp, t0, resume=None):
        self.decomp = decomp
        self.path = os.path.join(folder, "probes.h5")
        self.series = [("probes", s) for s in scene.probes] + [("gauges", s) for s in scene.gauges]
        self.h = scene.h
        self.kernel = scene.kernel_id
        self.support = scene.support
        ph, rho0 = scene.physics, scene.particles.rho0_kg_m3
        self.eos = (rho0, scene.tait_b, ph.gamma)
        self.dy = scene.particles.dx_m / 4
        self.points = [self._points(kind, s) for kind, s in self.series]
        if resume is not None:
            self.count, self.next = list(resume["counts"]), list(resume["next"])
            if decomp.rank == 0:
                with h5py.File(self.path, "a") as h:
                    for (kind, s), n in zip(self.series, self.count):
                        h[f"{kind}/{s.name}"].attrs["records"] = n
            return
        self.count, self.next = [0] * len(self.series), [t0] * len(self.series)
        if decomp.rank == 0:
            with h5py.File(self.path, "w") as h:
                h.attrs.update({f"scene.{k}": _attr(v) for k, v in scene.resolved().items()})
                h.attrs["scene_json"] = scene.to_json()
                for kind, s in self.series:
                    g = h.create_group(f"{kind}/{s.name}")
                    for k, v in vars(s).items():
                        if k != "name":
                            g.attrs[k] = v
                    g.attrs["records"] = 0
                    for k, unit in {"time": "s", **FIELDS[kind]}.items():
                        g.create_dataset(k, shape=(0,), maxshape=(None,), chunks=(CHUNK,), dtype="f8").attrs["units"] = unit
        decomp.barrier()

    def state(self):
        """Where the series are (for a checkpoint)."""
        return dict(counts=list(self.count), next=list(self.next))

    def _points(self, kind, s):
        if kind == "probes":
            return np.array([s.x_m]), np.array([s.y_m])
        k = int(math.floor((s.y_max_m - s.y_min_m) / self.dy + 1e-9))
        y = s.y_min_m + self.dy * np.arange(k + 1)
        return np.full(len(y), s.x_m), y

    def maybe_record(self, t, fluid):
        """Sample the series that are due at time t (every rank calls it)."""
        due = [i for i, nt in enumerate(self.next) if t >= nt * (1 - 1e-12)]
        if not due:
            return
        sums = self.decomp.sum(np.concatenate([self._sums(i, fluid).ravel() for i in due]))
        off = 0
        rows = []
        for i in due:
            n = len(self.points[i][0]) * (1 + 3 * (self.series[i][0] == "probes"))
            rows.append(self._values(i, sums[off:off + n]))
            off += n
            while self.next[i] <= t * (1 + 1e-12):
                self.next[i] += self.series[i][1].interval_s
        if self.decomp.rank == 0:
            self._write(t, due, rows)
        for i in due:
            self.count[i] += 1

    def _sums(self, i, fluid):
        """This rank's kernel sums at series i's points (see kernels.sample)."""
        kind, _ = self.series[i]
        px, py = self.points[i]
        n = fluid.n_owned
        x, y = fluid.x[:n], fluid.y[:n]
        near = np.flatnonzero(np.abs(x - px[0]) < self.support)       # a series' points share one x
        rho, m = fluid.rho[:n][near], fluid.mass[:n][near]
        if kind == "probes":
            p = np.empty(len(near))
            integrate.tait_pressure(len(near), rho, *self.eos, p)
            q = np.stack([p, fluid.vx[:n][near], fluid.vy[:n][near]])
        else:
            q = np.zeros((0, len(near)))
        out = np.zeros((len(px), 1 + q.shape[0]))
        kernel_sums(px, py, x[near], y[near], m / rho, q, self.h, self.kernel, self.support, out)
        return out

    def _values(self, i, flat):
        kind, _ = self.series[i]
        if kind == "probes":
            s, *f = flat
            ok = s >= PROBE_MIN_SUM
            return [v / s if ok else math.nan for v in f] + [s]
        return [surface(self.points[i][1], flat, SURFACE_SUM)]

    def _write(self, t, due, rows):
        with h5py.File(self.path, "a") as h:
            for i, row in zip(due, rows):
                kind, s = self.series[i]
                g = h[f"{kind}/{s.name}"]
                r = self.count[i]
                for k, v in zip(["time"] + list(FIELDS[kind]), [t] + row):
                    ds = g[k]
                    if ds.shape[0] <= r:
                        ds.resize(r + CHUNK, axis=0)
                    ds[r] = v
            h.flush()
            for i in due:
                kind, s = self.series[i]
                h[f"{kind}/{s.name}"].attrs["records"] = self.count[i] + 1


def surface(y, s, level):
    """The highest height at which the kernel sums s (at heights y, rising)
    fall through ``level``, linear between the points around it; NaN if s
    never reaches it, the top point if it is reached there."""
    wet = np.flatnonzero(s >= level)
    if not len(wet):
        return math.nan
    k = wet[-1]
    if k == len(y) - 1:
        return float(y[k])
    return float(y[k] + (s[k] - level) / (s[k] - s[k + 1]) * (y[k + 1] - y[k]))
