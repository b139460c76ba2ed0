"""Checkpoints: everything a run needs to go on exactly where it stopped.

A checkpoint is ``RUN/checkpoint_SSSSSSSSS.h5`` (S the step), written like
the snapshots: with the ``mpio`` driver, each rank its own rows, when h5py
has MPI and there are several ranks; otherwise gathered to rank 0.  It holds

* ``/particles/{x, y, vx, vy, rho, mass, id}``: every fluid particle, rows
  in rank order and, within a rank's rows, by cell column; and
  ``/particles/column``, each row's global cell column.  A restart on any
  rank count reads ``column`` (8 bytes a particle), chooses the slab bounds
  from its histogram, and reads of the other fields only the rows of its
  own columns: one contiguous range per writing rank (:func:`read_slab`);
* attributes: ``meta_json`` (time, step, last dt, rank count and slab edges,
  rebalance count, each effect's state -- the inflow's layer count (its
  schedule and id counter), the outflow's and the wall tallies' totals --,
  and the snapshot and profile writers' positions), ``scene_json`` and
  ``scene_resolved`` (for the compatibility check), and ``complete`` = 1,
  set last.

Written every ``checkpoint.interval_s`` (and wall / step intervals), on a
stop, and at the end of a run that reached ``time.end_s`` (so that a larger
end_s continues from there).

Atomic: the file is written as ``.checkpoint_S.h5.tmp`` and renamed once
complete; the newest ``checkpoint.keep`` (default 2) are kept.  A crash while
writing leaves only a ``.tmp`` file, which :func:`latest` ignores, so the
previous checkpoint stays usable.

The density filter's and re-initialisation's phases are ``step % period``:
the step is kept.  dt is recomputed from the rates at each step's first
stage, so nothing else of the integrator is needed.  Sums over a
decomposition do not depend on it (mpisph.kernels.grid), so a restart on
another rank count continues the same run.
"""
import json
import os
from pathlib import Path

import h5py
import numpy as np

from decomposition import slabs

from .output import use_mpio
from .particles import STATE_FIELDS

FIELDS = STATE_FIELDS + ("id",)
# scene keys a restart may change: how long to run and what to write
MAY_CHANGE = ("time.end_s", "output.", "checkpoint.")


class CheckpointError(Exception):
    """No usable checkpoint, or one from another scene."""


def _path(folder, step):
    return Path(folder) / f"checkpoint_{step:09d}.h5"


def write(sim, folder, crash_for_test=False):
    """Write a checkpoint of ``sim`` (collective).  Returns its path."""
    f, d, st = sim.fluid, sim.decomp, sim.stepper
    n = f.n_owned
    same, summed, layout = {}, {}, []
    for e in sim.parts():
        a, b = e.state()
        if a:
            same[e.name] = a
        for k, v in b.items():
            layout.append((e.name, k, isinstance(v, list), len(v) if isinstance(v, list) else 1))
            summed.setdefault(e.name, {})[k] = v
    flat = [x for name, k, is_list, _ in layout
            for x in (summed[name][k] if is_list else [summed[name][k]])]
    totals = d.sum(flat) if flat else np.zeros(0)
    pos = 0
    for name, k, is_list, m in layout:
        vals = [float(x) for x in totals[pos:pos + m]]
        summed[name][k] = vals if is_list else vals[0]
        pos += m
    meta = dict(t=st.t, step=st.step_count, dt=st.dt, ranks=d.size, edges=[int(c) for c in d.edges],
                x0=d.x0, cell_m=d.cell_size, ncols=d.ncols, halo_width_m=d.width, periodic=d.periodic,
                rebalances=sim.rebalances, effects_same=same, effects_summed=summed,
                output=sim.output_state(), n_global_initial=sim.n_global)
    final = _path(folder, st.step_count)
    tmp = final.with_name("." + final.name + ".tmp")
    attrs = dict(meta_json=json.dumps(meta), scene_json=sim.scene.to_json(),
                 scene_resolved=json.dumps(sim.scene.resolved(), default=str), particles=d.offsets(n)[1])
    col = _columns(f.x[:n], d)
    order = np.argsort(col, kind="stable")
    arrays = {k: getattr(f, k)[:n][order] for k in FIELDS}
    arrays["column"] = col[order]
    write_arrays(tmp, d, arrays, attrs, crash_for_test=crash_for_test)
    if d.rank == 0:
        os.replace(tmp, final)
        for old in sorted(Path(folder).glob("checkpoint_*.h5"))[:-max(1, sim.scene.checkpoint.keep)]:
            old.unlink()
    d.barrier()
    return final


def write_arrays(path, d, arrays, attrs, crash_for_test=False):
    """Per-rank rows of ``arrays`` (name -> array) as one HDF5 file of
    ``/particles/<name>`` datasets and root ``attrs`` (collective; ``mpio``,
    each rank its rows, or gathered to rank 0).  The attribute ``complete``
    = 1 is set last, so a file cut short by a crash is never valid."""
    n = len(arrays["x"])
    off, total = d.offsets(n)

    def finish(h):
        if crash_for_test:
            raise RuntimeError("simulated crash during a checkpoint write (MPISPH_TEST_CRASH_IN_CHECKPOINT)")
        h.attrs["complete"] = 1

    if use_mpio(d):
        with h5py.File(path, "w", driver="mpio", comm=d.comm) as h:
            h.attrs.update(attrs)
            g = h.create_group("particles")
            dsets = {k: g.create_dataset(k, shape=(total,), dtype=a.dtype) for k, a in arrays.items()}
            if n:
                for k, a in arrays.items():
                    dsets[k][off:off + n] = a
            finish(h)
    else:
        data = {k: d.gatherv(a) for k, a in arrays.items()} if d.size > 1 else arrays
        if d.rank == 0:
            with h5py.File(path, "w") as h:
                h.attrs.update(attrs)
                g = h.create_group("particles")
                for k, a in data.items():
                    g.create_dataset(k, data=a)
                finish(h)
    d.barrier()


def valid(path):
    """True if the file is a complete checkpoint whose datasets have all their rows."""
    try:
        with h5py.File(path, "r") as h:
            if int(h.attrs.get("complete", 0)) != 1:
                return False
            total = int(h.attrs["particles"])
            json.loads(h.attrs["meta_json"])
            return all(h["particles"][k].shape == (total,) for k in FIELDS)
    except (OSError, KeyError, ValueError):
        return False


def latest(folder):
    """The newest valid checkpoint in a run folder, or None."""
    for p in sorted(Path(folder).glob("checkpoint_*.h5"), reverse=True):
        if valid(p):
            return p
    return None


def _columns(x, d):
    """Global cell column of each position, clamped to the grid (as slab ownership is)."""
    return np.clip(np.floor((np.asarray(x) - d.x0) / d.cell_size).astype(np.int64), 0, d.ncols - 1)


def read_slab(path, d):
    """(meta, this rank's particle arrays) of a checkpoint, for decomposition
    ``d`` (not collective: each rank opens the file alone).

    Sets ``d``'s slab bounds from the histogram of every particle's column
    (the same on every rank, as at the start of a run), then reads the rows
    of this slab's columns only.  A checkpoint without ``column`` (written
    before 2026-12-16) is read whole and filtered."""
    with h5py.File(path, "r") as h:
        meta = json.loads(h.attrs["meta_json"])
        p = h["particles"]
        col = p["column"][:] if "column" in p else _columns(p["x"][:], d)
        d.balance(np.bincount(col, minlength=d.ncols).astype(np.float64))
        mine = np.flatnonzero(slabs.owner_of_columns(col, d.edges) == d.rank)
        if "column" not in p:
            return meta, {k: p[k][:][mine] for k in FIELDS}
        # rows are sorted by column within each writer's block: few contiguous runs
        breaks = np.flatnonzero(np.diff(mine) != 1) + 1
        runs = [(int(r[0]), int(r[-1]) + 1) for r in np.split(mine, breaks) if len(r)]
        data = {k: np.concatenate([p[k][a:b] for a, b in runs]) if runs else p[k][:0] for k in FIELDS}
    return meta, data


def read(path):
    """(meta, resolved scene, particle arrays) of a checkpoint, all of it."""
    with h5py.File(path, "r") as h:
        meta = json.loads(h.attrs["meta_json"])
        resolved = json.loads(h.attrs["scene_resolved"])
        data = {k: h["particles"][k][:] for k in FIELDS}
    return meta, resolved, data


def incompatible(resolved_ck, scene):
    """Scene keys that differ between a checkpoint and a scene (those a
    restart may change excluded): a list of (key, checkpoint's, scene's).
    A key that the checkpoint lacks (written before the key existed) stands
    for its default: a scene that leaves it at the default is compatible."""
    from .scene import Scene
    now = json.loads(json.dumps(scene.resolved(), default=str))
    default = json.loads(json.dumps(Scene().resolved(), default=str))
    out = []
    for k in sorted(set(resolved_ck) | set(now)):
        if any(k == m or (m.endswith(".") and k.startswith(m)) for m in MAY_CHANGE):
            continue
        then = resolved_ck.get(k, default.get(k))
        if then != now.get(k) and not (_unset(then) and _unset(now.get(k))):
            out.append((k, resolved_ck.get(k), now.get(k)))
    return out


def _unset(v):
    """NaN: the default of a key that is not given (physics.slope, outflow.level_m)."""
    return isinstance(v, float) and v != v


def find(folder, scene):
    """The checkpoint a restart of ``scene`` in ``folder`` continues from.

    Raises CheckpointError (with the folder and the reason) when the folder
    has no valid checkpoint or when its scene differs from ``scene`` in
    anything but the end time, output and checkpoint settings."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CheckpointError(f"restart folder {folder} does not exist")
    path = latest(folder)
    if path is None:
        broken = sorted(p.name for p in folder.glob("*checkpoint_*.h5*"))
        raise CheckpointError(f"restart folder {folder} has no valid checkpoint"
                              + (f" (unusable: {', '.join(broken)})" if broken else ""))
    with h5py.File(path, "r") as h:
        resolved = json.loads(h.attrs["scene_resolved"])
    diff = incompatible(resolved, scene)
    if diff:
        lines = "; ".join(f"{k}: checkpoint {a!r}, scene {b!r}" for k, a, b in diff[:8])
        raise CheckpointError(f"{path} is from an incompatible scene ({len(diff)} key(s) differ: {lines}); "
                              f"only time.end_s, [output] and [checkpoint] may change on restart")
    return path
