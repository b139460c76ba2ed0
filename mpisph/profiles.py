"""Longitudinal profiles along the channel axis, recorded as time series in HDF5.

Stations every ``profiles.dx_m`` (0.5 m default) between ``x_start_m`` and
``x_end_m``; station k collects the owned fluid particles with x in
[x_k - dx/2, x_k + dx/2).  Per station and record (2D, per metre of width):

* ``depth``     liquid area / bin length, sum(m / rho) / dx_bin         (m)
* ``velocity``  depth-mean streamwise velocity, sum(m vx) / sum(m)     (m/s)
* ``discharge`` sum((m / rho) vx) / dx_bin                              (m^2/s)
* ``momentum``  sum(m vx) / dx_bin                                      (kg/s per m)
* ``density``   mean density sum(m) / sum(m / rho)                      (kg/m^3)
* ``surface``   highest particle + dx/2                                 (m, y)
* ``froude``    velocity / sqrt(|g_y| depth)                            (1)
* ``beta``      momentum coefficient sum(m) sum(m vx^2) / sum(m vx)^2    (1)
  (Boussinesq's beta: 1 for a plug; the depth-integrated momentum flux is
  beta x momentum x velocity.  Files from before 2026-12-20 have none; a
  restart of one adds it, NaN in the rows written before)

Empty stations hold NaN.  A station's particles may live on two ranks, so the
per-station sums are reduced over all ranks (an allreduce of a few arrays per
record); then each rank writes the stations whose centre lies in its slab
(``mpio`` driver, independent writes: an empty slab writes nothing and cannot
hang the others), or rank 0 writes them all when h5py has no MPI.  Datasets
are records x stations, NaN until written, sized for the scene's end time and
grown (chunked, no compression: that would need collective I/O) when a
restarted run goes on longer; ``resize`` is collective, so every rank does
it inside the record's collective open.  The file is closed after
every record, so a run that dies keeps every record written so far; the root
attribute ``records`` says how many rows are valid.  It is raised only after
the row is flushed, so every counted row is complete; a run killed inside a
write may leave the next row partly written and not counted.

Wall impulses (``/impulse/<wall>_x``, N s per metre of width, one value
per record): the streamwise impulse each wall effect of the scene has given
the fluid since t = 0, summed over the ranks (``friction_x``: E17,
``lennard_jones_x``: E6).  Between two records, minus its increase over the
bed length and the time between them is that wall's part of the bed shear
stress tau_b of E7.

Vertical velocity profiles: at each x of ``profiles.vertical_x_m``, the
particles within dx_bin/2 of x, in layers of one particle spacing from the
bed: mean vx per layer (``/vertical/<i>/u``, records x layers, and ``z``).
"""
import math
import os

import h5py
import numpy as np

from .output import _attr, use_mpio

# counters recorded with every record, where the run has them: counter -> (dataset, units)
RECORDED = {"friction_impulse_x_N_s_m": ("impulse/friction_x", "N s/m"),
            "wall_impulse_x_N_s_m": ("impulse/lennard_jones_x", "N s/m"),
            "fluid_mass_kg": ("balance/fluid_mass", "kg/m"), "injected_mass_kg": ("balance/injected_mass", "kg/m"),
            "left_mass_kg": ("balance/left_mass", "kg/m"), "inlet_q_m2s": ("balance/inlet_q", "m^2/s"),
            "outlet_level_m": ("balance/outlet_level", "m"), "outlet_q_m2s": ("balance/outlet_q", "m^2/s")}
FIELDS = {"depth": "m", "velocity": "m/s", "discharge": "m^2/s", "momentum": "kg/(s m)",
          "density": "kg/m^3", "surface": "m", "froude": "1", "beta": "1"}
N_SUMS = 5                  # per station: sum(m / rho), sum(m), sum(m vx), sum(m vx / rho), sum(m vx^2)


class ProfileRecorder:
    def __init__(self, folder, scene, decomp, parallel=None, resume=None, counters=()):
        """``counters``: the names of the simulation's counters (Simulation.counters);
        those of RECORDED get a dataset."""
        c = scene.profiles
        self.impulses = [k for k in RECORDED if k in counters]
        self.decomp = decomp
        self.path = os.path.join(folder, "profiles.h5")
        self.dxb = c.dx_m
        n = max(1, int(round((c.x_end_m - c.x_start_m) / c.dx_m)))
        self.x0 = c.x_start_m
        self.x = c.x_start_m + (np.arange(n) + 0.5) * c.dx_m
        self.bed = c.bed_y_m
        self.dx = scene.particles.dx_m
        self.g = abs(scene.physics.gravity_m_s2[1])
        self.vx_at = list(c.vertical_x_m)
        self.nz = max(1, int(math.ceil((scene.domain.y_max_m - c.bed_y_m) / self.dx)))
        self.n_rec = int(math.floor(scene.time.end_s / c.interval_s + 1e-9)) + 2
        self.planned = self.n_rec
        self.count = 0
        self.mpio = use_mpio(decomp) if parallel is None else parallel
        if resume is not None:
            self._resume(int(resume))
            return
        attrs = {f"scene.{k}": _attr(v) for k, v in scene.resolved().items()}
        attrs["scene_json"] = scene.to_json()
        attrs["records"] = 0
        if self.mpio:
            with h5py.File(self.path, "w", driver="mpio", comm=decomp.comm) as h:
                self._create(h, attrs)
        elif decomp.rank == 0:
            with h5py.File(self.path, "w") as h:
                self._create(h, attrs)

    def _create(self, h, attrs):
        """The file's attributes and its datasets, sized for the planned records;
        records grow along axis 0 (a restart may run longer than planned)."""
        h.attrs.update(attrs)
        h.create_dataset("x", data=self.x).attrs["units"] = "m"
        t = h.create_dataset("time", shape=(self.n_rec,), maxshape=(None,), chunks=(min(self.n_rec, 1024),),
                             dtype="f8", fillvalue=np.nan)
        t.attrs["units"] = "s"
        for name in FIELDS:
            self._field(h, name, self.n_rec)
        for i, xv in enumerate(self.vx_at):
            g = h.create_group(f"vertical/{i}")
            g.attrs["x_m"] = xv
            g.create_dataset("z", data=(np.arange(self.nz) + 0.5) * self.dx).attrs["units"] = "m above the bed"
            for k, unit in (("u", "m/s"), ("z_mean", "m above the bed")):
                g.create_dataset(k, shape=(self.n_rec, self.nz), maxshape=(None, self.nz), chunks=(1, self.nz),
                                 dtype="f8", fillvalue=np.nan).attrs["units"] = unit
        for k in self.impulses:
            name, units = RECORDED[k]
            h.create_dataset(name, shape=(self.n_rec,), maxshape=(None,), chunks=(min(self.n_rec, 1024),),
                             dtype="f8", fillvalue=np.nan).attrs["units"] = units

    def _resume(self, count):
        """A restart: the records up to the checkpoint's ``count`` stay, later ones are blanked.

        Rank 0 alone (no mpio) also makes the rows this run plans and writes
        them, so that their chunks exist before any collective write: a file
        written on one rank has its chunks allocated as they are first
        written, and under mpio a chunk that one rank alone writes first
        leaves the ranks disagreeing on the file's size (MPI_File_set_size
        fails on close)."""
        self.count = count
        if self.decomp.rank == 0:
            with h5py.File(self.path, "a") as h:
                h.attrs["records"] = self.count
                self._add_missing_fields(h)
                self._grow(h, self.planned)
                for name in self._datasets(h):
                    if h[name].shape[0] > self.count:
                        h[name][self.count:] = np.nan
                self.n_rec = h["time"].shape[0]          # rows in the file; grown as needed
        self.n_rec = self.decomp.bcast(self.n_rec)

    def _add_missing_fields(self, h):
        """A file written before a field of FIELDS existed gets it, NaN in its rows so far."""
        for name in FIELDS:
            if name not in h:
                self._field(h, name, h["time"].shape[0])

    def _field(self, h, name, rows):
        """A records x stations dataset of FIELDS, NaN until written, growable along records."""
        h.create_dataset(name, shape=(rows, len(self.x)), maxshape=(None, len(self.x)),
                         chunks=(1, len(self.x)), dtype="f8", fillvalue=np.nan).attrs["units"] = FIELDS[name]

    def _datasets(self, h):
        return (["time"] + list(FIELDS) + [f"vertical/{i}/{k}" for i in range(len(self.vx_at)) for k in ("u", "z_mean")]
                + [RECORDED[k][0] for k in self.impulses if RECORDED[k][0] in h])

    def _grow(self, h, rows):
        """Make room for ``rows`` records (all ranks call it when mpio: a collective)."""
        for name in self._datasets(h):
            ds = h[name]
            if ds.shape[0] < rows:
                ds.resize(rows, axis=0)

    def _sums(self, fluid):
        n = fluid.n_owned
        x, y, vx, rho, m = (getattr(fluid, k)[:n] for k in ("x", "y", "vx", "rho", "mass"))
        x = x.copy()
        self.decomp.wrap(x)        # periodic: a particle past the end (not yet migrated) counts at its image
        ns = len(self.x)
        k = np.floor((x - self.x0) / self.dxb).astype(np.int64)
        inside = (k >= 0) & (k < ns)
        k, y, vx, rho, m = k[inside], y[inside], vx[inside], rho[inside], m[inside]
        vol = m / rho
        sums = np.stack([np.bincount(k, w, minlength=ns) for w in (vol, m, m * vx, vol * vx, m * vx * vx)])
        top = np.full(ns, -np.inf)
        np.maximum.at(top, k, y)
        vert = []
        for xv in self.vx_at:
            sel = np.abs(x - xv) < 0.5 * self.dxb
            layer = np.clip(np.floor((fluid.y[:n][sel] - self.bed) / self.dx), 0, self.nz - 1).astype(np.int64)
            ms = fluid.mass[:n][sel]
            vert.append(np.stack([np.bincount(layer, ms * fluid.vx[:n][sel], minlength=self.nz),
                                  np.bincount(layer, ms, minlength=self.nz),
                                  np.bincount(layer, ms * (fluid.y[:n][sel] - self.bed), minlength=self.nz)]))
        return sums, top, vert

    def record(self, t, fluid, counters=None):
        """One record at time t; ``counters``: Simulation.counters() (every rank
        passes the same, global values), needed when the file has impulses."""
        d = self.decomp
        sums, top, vert = self._sums(fluid)
        flat = np.concatenate([sums.ravel()] + [v.ravel() for v in vert])
        flat = d.sum(flat)
        ns = len(self.x)
        sums = flat[:N_SUMS * ns].reshape(N_SUMS, ns)
        top = d.max_array(top)
        vol, m, mvx, volvx, mvv = sums
        with np.errstate(invalid="ignore", divide="ignore"):
            depth = np.where(vol > 0, vol / self.dxb, np.nan)
            vel = np.where(m > 0, mvx / m, np.nan)
            rows = {"depth": depth, "velocity": vel, "discharge": np.where(vol > 0, volvx / self.dxb, np.nan),
                    "momentum": np.where(m > 0, mvx / self.dxb, np.nan),
                    "density": np.where(vol > 0, m / vol, np.nan),
                    "surface": np.where(np.isfinite(top), top + 0.5 * self.dx, np.nan),
                    "froude": vel / np.sqrt(self.g * depth),
                    "beta": np.where(mvx != 0, m * mvv / (mvx * mvx), np.nan)}
            vrows = []
            off = N_SUMS * ns
            for _ in self.vx_at:
                mv, mm, mz = flat[off:off + 3 * self.nz].reshape(3, self.nz)
                off += 3 * self.nz
                vrows.append((np.where(mm > 0, mv / mm, np.nan), np.where(mm > 0, mz / mm, np.nan)))
        r = self.count
        grow = r >= self.n_rec
        if grow:
            self.n_rec = max(self.planned, r + max(16, r // 4))
        if self.mpio:
            with h5py.File(self.path, "a", driver="mpio", comm=d.comm) as h:
                if grow:
                    self._grow(h, self.n_rec)
                if d.rank == 0:
                    self._write_rank0(h, r, t, vrows, counters)
                own = np.flatnonzero(d.owns(self.x))           # the bounds may have moved
                if len(own):
                    a, b = own[0], own[-1] + 1                 # a slab's stations are contiguous
                    for name, row in rows.items():
                        h[name][r, a:b] = row[a:b]
                h.flush()                                      # the row is on disk before it is counted
                h.attrs["records"] = r + 1
        elif d.rank == 0:
            with h5py.File(self.path, "a") as h:
                if grow:
                    self._grow(h, self.n_rec)
                self._write_rank0(h, r, t, vrows, counters)
                for name, row in rows.items():
                    h[name][r, :] = row
                h.flush()
                h.attrs["records"] = r + 1
        self.count += 1

    def _write_rank0(self, h, r, t, vrows, counters):
        """Record r's time, vertical profiles and recorded counters (rank 0's part)."""
        h["time"][r] = t
        for i, (u, z) in enumerate(vrows):
            h[f"vertical/{i}/u"][r, :] = u
            h[f"vertical/{i}/z_mean"][r, :] = z
        for k in self.impulses:
            if RECORDED[k][0] in h:                      # a file from before the counter was recorded has none
                h[RECORDED[k][0]][r] = counters[k]
