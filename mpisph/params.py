"""What every scene section is made of: bad input, and keys with declared bounds.

A section of a scene file is a dataclass whose fields are its keys, each
with a typed default and a one-line comment.  A key whose value must lie in
a range declares it once, with :func:`bounded`; :func:`check_bounds` is the
one loop that enforces every declared bound.  The core sections live in
``mpisph.scene``; an effect's own section lives beside its code
(``mpisph.effects``), so both import from here.
"""
import dataclasses
import math
from dataclasses import field

import numpy as np


class SceneError(Exception):
    """A scene file that cannot be used: names the file, the key and what is allowed."""

    def __init__(self, path, key, message):
        self.path, self.key, self.message = str(path), key, message
        where = f"{self.path}: key '{key}'" if key else self.path
        super().__init__(f"{where}: {message}")


def bounded(default, lo=None, hi=None, *, open_lo=False, open_hi=False, note=""):
    """A key whose value must lie in [lo, hi] (None: unbounded on that side;
    open_lo / open_hi exclude the end), checked by :func:`check_bounds`;
    ``note`` is added to the message."""
    return field(default=default, metadata={"bounds": (lo, hi, open_lo, open_hi, note)})


def check_bounds(obj, path, section):
    """Refuse the first key of the dataclass ``obj`` (the TOML [section])
    outside its declared bounds; NaN is outside every bound."""
    for f in dataclasses.fields(obj):
        if "bounds" not in f.metadata:
            continue
        lo, hi, open_lo, open_hi, note = f.metadata["bounds"]
        v = getattr(obj, f.name)
        ok_lo = lo is None or (v > lo if open_lo else v >= lo)
        ok_hi = hi is None or (v < hi if open_hi else v <= hi)
        if ok_lo and ok_hi:
            continue
        if hi is None:
            rule = f"must be {'>' if open_lo else '>='} {lo:g}"
        elif lo is None:
            rule = f"must be {'<' if open_hi else '<='} {hi:g}"
        else:
            rule = f"must lie in {'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}"
        raise SceneError(path, f"{section}.{f.name}", f"{rule}{note} (got {v})")


def number_list(path, key, value, length):
    """``value`` as a list of ``length`` finite floats, or SceneError naming ``key``."""
    if (not isinstance(value, list) or len(value) != length
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise SceneError(path, key, f"must be a list of {length} finite numbers (got {value!r})")
    return [float(v) for v in value]


def pair_table(path, key, value, names):
    """``value`` (a TOML list of [a, b] rows, two or more) as two arrays of
    finite floats, or SceneError naming ``key``; ``names`` ("t s", "q m^2/s")
    describe a row in the message."""
    if not isinstance(value, list) or len(value) < 2 or not all(isinstance(r, list) and len(r) == 2 for r in value):
        raise SceneError(path, key, f"must be two or more [{names[0]}, {names[1]}] rows (got {value!r})")
    try:
        a, b = (np.array([float(r[k]) for r in value]) for k in (0, 1))
    except (TypeError, ValueError):
        raise SceneError(path, key, f"every entry must be a number (got {value!r})") from None
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise SceneError(path, key, f"every entry must be finite (got {value!r})")
    return a, b
