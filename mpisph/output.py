"""Run folder and HDF5 output: particle snapshots with an XDMF sidecar.

Layout of ``snapshots.h5`` (plain h5py reads it):

* root attributes: the resolved scene (``scene.<section>.<key>``), and
  ``scene_json`` (the whole scene as JSON);
* ``/snap_NNNNN`` groups, one per snapshot, with attributes ``time_s`` and
  ``step``, and one dataset per field (``x``, ``y`` in m, ``vx``, ``vy`` in
  m/s, ``rho`` in kg/m^3, ``p`` in Pa, ``mass`` in kg, ``id``), each with a
  ``units`` attribute.  Rows are the particles of rank 0, then rank 1, ...;
  compare runs by ``id``;
* ``/walls``: the wall particles (``x``, ``y``, unit normals ``nx``, ``ny``,
  ``id``), written once.

``snapshots.xdmf`` (XDMF 2, which ParaView's and VTK's ``vtkXdmfReader``
read) is a temporal collection; each time is a spatial collection of two
point grids: ``walls`` (its ``normal`` a vector) and ``fluid`` (``velocity``
a vector, (vx, vy, 0), besides the scalar fields).  A snapshot without fluid
(a channel filled from its inlet, at t = 0) holds the walls only: a reader
never meets a grid of zero points, on which it fails.

With several ranks and an h5py built with MPI the file is written with the
``mpio`` driver, each rank writing its own rows independently (independent
writes: a collective write hangs when a rank has no rows).  Otherwise the
rows are gathered to rank 0, which writes alone.  The file is closed after
each snapshot, so a run that dies keeps every snapshot written before.

``run.json`` says ``"status": "running"`` until the run ends, then
``"complete"`` (or ``"failed"``): a folder whose run did not finish never
looks finished.
"""
import json
import os
import shutil
import time
from pathlib import Path

import h5py
import numpy as np

UNITS = {"x": "m", "y": "m", "vx": "m/s", "vy": "m/s", "rho": "kg/m^3", "p": "Pa", "mass": "kg", "id": "1"}
MARKER = "run.json"


class OutputError(Exception):
    """A run folder that cannot be used (exists, cannot be made)."""


def prepare_folder(folder, force):
    """Check (and with --force, clear) the run folder; called on rank 0 before any rank writes.

    Raises OutputError if the folder exists and is not empty without --force,
    if --force would delete a folder that is not an mpisph run folder, or if
    the folder cannot be created.
    """
    folder = Path(folder)
    if folder.exists():
        if not folder.is_dir():
            raise OutputError(f"output folder {folder} exists and is not a folder")
        if any(folder.iterdir()):
            if not force:
                raise OutputError(f"output folder {folder} exists and is not empty; use --force to overwrite it")
            if not (folder / MARKER).exists():
                raise OutputError(f"refusing to --force {folder}: it has no {MARKER}, so it is not an mpisph run folder")
            shutil.rmtree(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {folder}: {exc.strerror}") from None


def write_marker(folder, status, **info):
    path = Path(folder) / MARKER
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(status=status, updated=time.strftime("%Y-%m-%dT%H:%M:%S"), **info), indent=1))
    os.replace(tmp, path)


def use_mpio(decomp):
    """Parallel HDF5 when there are several ranks and h5py has MPI.

    ``MPISPH_PARALLEL_HDF5=0`` forces the gather-to-rank-0 path (tests use it
    to check that both paths write the same file).
    """
    if os.environ.get("MPISPH_PARALLEL_HDF5", "1") == "0":
        return False
    return decomp.size > 1 and h5py.get_config().mpi


class SnapshotWriter:
    """Writes particle snapshots to ``snapshots.h5`` and keeps ``snapshots.xdmf`` in step."""

    def __init__(self, folder, scene, decomp, fields, walls, parallel=None, resume=None):
        self.folder = Path(folder)
        self.path = self.folder / "snapshots.h5"
        self.decomp = decomp
        self.fields = list(dict.fromkeys(["x", "y"] + list(fields)))
        self.mpio = use_mpio(decomp) if parallel is None else parallel
        self.count = 0
        self.index = []    # (name, time, n) for the XDMF sidecar
        self.n_walls = walls.n
        attrs = {f"scene.{k}": _attr(v) for k, v in scene.resolved().items()}
        attrs["scene_json"] = scene.to_json()
        if resume is not None:
            # a restart: keep the snapshots up to the checkpoint, drop those after it
            self.index = [tuple(r) for r in resume]
            self.count = len(self.index)
            if decomp.rank == 0:
                keep = {r[0] for r in self.index}
                with h5py.File(self.path, "a") as h:
                    for name in [k for k in h if k.startswith("snap_") and k not in keep]:
                        del h[name]
                    if "walls" not in h:          # a run begun before the walls were written
                        _write_walls(h, walls)
                self._xdmf()
            decomp.barrier()
            return
        if self.mpio:
            with h5py.File(self.path, "w", driver="mpio", comm=decomp.comm) as h:
                h.attrs.update(attrs)
        if decomp.rank == 0:
            with h5py.File(self.path, "a" if self.mpio else "w") as h:
                if not self.mpio:
                    h.attrs.update(attrs)
                _write_walls(h, walls)
        decomp.barrier()

    def write(self, t, step, fluid):
        n = fluid.n_owned
        data = {}
        for name in self.fields:
            a = getattr(fluid, name)[:n]
            data[name] = np.ascontiguousarray(a)
        name = f"snap_{self.count:05d}"
        off, total = self.decomp.offsets(n)
        if self.mpio:
            with h5py.File(self.path, "a", driver="mpio", comm=self.decomp.comm) as h:
                g = h.create_group(name)
                g.attrs["time_s"] = t
                g.attrs["step"] = step
                for k, a in data.items():
                    ds = g.create_dataset(k, shape=(total,), dtype=a.dtype)
                    ds.attrs["units"] = UNITS[k]
                for k, a in data.items():
                    if n:
                        g[k][off:off + n] = a
        else:
            gathered = {k: self.decomp.gatherv(a) for k, a in data.items()} if self.decomp.size > 1 else data
            if self.decomp.rank == 0:
                with h5py.File(self.path, "a") as h:
                    g = h.create_group(name)
                    g.attrs["time_s"] = t
                    g.attrs["step"] = step
                    for k, a in gathered.items():
                        g.create_dataset(k, data=a).attrs["units"] = UNITS[k]
        self.index.append((name, t, total))
        self.count += 1
        if self.decomp.rank == 0:
            self._xdmf()

    def _xdmf(self):
        """ParaView/VisIt sidecar (see the module doc), replaced atomically."""
        parts = ['<?xml version="1.0" ?>', '<Xdmf Version="2.0">', "<Domain>",
                 '<Grid Name="mpisph" GridType="Collection" CollectionType="Temporal">']
        walls = self._points("walls", "walls", self.n_walls, [("normal", ("nx", "ny"))], [])
        scalars = [k for k in self.fields if k not in ("x", "y")]
        vectors = [("velocity", ("vx", "vy"))] if {"vx", "vy"} <= set(self.fields) else []
        for name, t, n in self.index:
            parts.append(f'<Grid Name="{name}" GridType="Collection" CollectionType="Spatial"><Time Value="{t:.9g}"/>')
            if self.n_walls:
                parts += walls
            if n:
                parts += self._points("fluid", name, n, vectors, scalars)
            parts.append("</Grid>")
        parts += ["</Grid>", "</Domain>", "</Xdmf>"]
        tmp = self.folder / "snapshots.xdmf.tmp"
        tmp.write_text("\n".join(parts) + "\n")
        os.replace(tmp, self.folder / "snapshots.xdmf")

    def _points(self, grid, group, n, vectors, scalars):
        """XDMF lines of one point grid of ``n`` points from ``/group``: its
        2D vectors as (a, b, 0) (a JOIN function: no dataset is duplicated)."""
        def item(k):
            nt = "Int" if k == "id" else "Float"
            return f'<DataItem Dimensions="{n}" NumberType="{nt}" Precision="8" Format="HDF">{self.path.name}:/{group}/{k}</DataItem>'
        out = [f'<Grid Name="{grid}" GridType="Uniform">', f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>',
               '<Geometry GeometryType="X_Y">', item("x"), item("y"), "</Geometry>"]
        for name, (a, b) in vectors:
            out.append(f'<Attribute Name="{name}" AttributeType="Vector" Center="Node">'
                       f'<DataItem ItemType="Function" Function="JOIN($0, $1, 0 * $0)" Dimensions="{n} 3">'
                       f'{item(a)}{item(b)}</DataItem></Attribute>')
        for k in scalars:
            out.append(f'<Attribute Name="{k}" AttributeType="Scalar" Center="Node">{item(k)}</Attribute>')
        out.append("</Grid>")
        return out


def _write_walls(h, walls):
    """``/walls`` of an open snapshots file (every rank holds all wall
    particles, so one rank writes them)."""
    g = h.create_group("walls")
    for k in ("x", "y", "nx", "ny", "id"):
        g.create_dataset(k, data=getattr(walls, k)).attrs["units"] = UNITS.get(k, "1")


def _attr(v):
    if isinstance(v, (list, tuple)):
        return json.dumps(v)
    return v
