"""Reading mpisph's HDF5 output: the scene a file was written with, its snapshots, profiles and probes.

Every file mpisph writes stores its scene as the root attribute ``scene_json``.
``snapshots.h5`` holds one group ``snap_NNNNN`` per snapshot, oldest first,
with one dataset per particle field and the attribute ``time_s``.
``profiles.h5`` is read by :func:`profiles` (mpisph.channel.read and
mpisph.analysis.read add their checks and messages), ``probes.h5`` by
:func:`probes` (checkpoints: mpisph.checkpoint.read).  Each function opens
and closes its file; a file that is not mpisph's raises
OSError or KeyError, for the caller to turn into its own message.
"""
import json

import h5py


def scene_of(path):
    """The scene (a dict, as ``Scene.to_json`` wrote it) that the file at ``path`` was written with."""
    with h5py.File(path, "r") as h:
        return json.loads(h.attrs["scene_json"])


def sound_speed_of(scene):
    """c_s of a scene as a file holds it (:func:`scene_of`): the rule of
    mpisph.scene.Scene.c_s, sound_speed_factor x max_speed_m_s; KeyError if
    the dict lacks either."""
    ph = scene["physics"]
    return ph["sound_speed_factor"] * ph["max_speed_m_s"]


def snapshot_names(h):
    """The snapshot groups of an open ``snapshots.h5``, oldest first."""
    return sorted(k for k in h if k.startswith("snap_"))


def snapshots(path, fields, last=None):
    """[(time_s, {field: array})] of the snapshots at ``path``, oldest first:
    every one, or the last ``last``."""
    with h5py.File(path, "r") as h:
        names = snapshot_names(h)
        if last is not None:
            names = names[-last:] if last > 0 else []
        return [(float(h[k].attrs["time_s"]), {f: h[k][f][:] for f in fields}) for k in names]


def profiles(path):
    """A ``profiles.h5`` (mpisph.profiles), its valid records only: ``n``,
    ``time``, ``x`` (stations), ``scene``, every records x stations dataset
    the file has (depth, velocity, discharge, momentum, density, beta, ...;
    older files lack the later ones), ``impulse`` ({wall: records}),
    ``balance`` ({fluid_mass, injected_mass, left_mass, inlet_q, outlet_level,
    outlet_q: records}, those the run had) and
    ``vertical`` ([{x, z, u, z_mean}] per vertical profile)."""
    with h5py.File(path, "r") as h:
        n = int(h.attrs["records"])
        out = {"n": n, "time": h["time"][:n], "x": h["x"][:], "scene": json.loads(h.attrs["scene_json"])}
        for k, ds in h.items():
            if isinstance(ds, h5py.Dataset) and ds.ndim == 2:
                out[k] = ds[:n]
        out["impulse"] = {k: h["impulse"][k][:n] for k in h["impulse"]} if "impulse" in h else {}
        out["balance"] = {k: h["balance"][k][:n] for k in h["balance"]} if "balance" in h else {}
        out["vertical"] = []
        for key in sorted(h["vertical"], key=int) if "vertical" in h else []:
            g = h["vertical"][key]
            out["vertical"].append({"x": float(g.attrs["x_m"]), "z": g["z"][:], "u": g["u"][:n],
                                    "z_mean": g["z_mean"][:n] if "z_mean" in g else None})
    return out


def probes(path):
    """A ``probes.h5`` (mpisph.probes): {"probes/NAME" or "gauges/NAME":
    {"attrs": {...}, "time": ..., and each series}}, valid records only."""
    out = {}
    with h5py.File(path, "r") as h:
        for kind in ("probes", "gauges"):
            for name, g in h.get(kind, {}).items():
                n = int(g.attrs["records"])
                out[f"{kind}/{name}"] = dict(attrs=dict(g.attrs), **{k: g[k][:n] for k in g})
    return out
