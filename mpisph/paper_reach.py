"""The paper's table rows as periodic reaches: which rows, how long, the scene
(used by scripts/paper/table1.py, scripts/bench/accuracy_cost.py, scripts/paper/reach_from_run.py).

A row (mpisph.reference) runs as a streamwise-periodic reach with the row's
C_rough and alpha, filled to the paper's depth, started at q / H, with the
model parameters of :func:`mpisph.design.scene_text`, set once for every
row, never per row.  :func:`protocol` is the tables' reach length and run
length (docs/log/table1.md).
"""
import math

import numpy as np

from . import calibration as cal
from . import design as des
from . import reference as ref

S0 = ref.PAPER_SLOPE


def pick(keys, which):
    """The paper's rows named by ``keys`` (C_rough:q, or alpha:C_rough:q for
    Table 2 when ``which`` is 2).  Raises ValueError naming a key that is
    malformed or has no row."""
    out = []
    for key in keys:
        names = ref.ROW_KEYS[which]
        try:
            parts = [float(p) for p in key.split(":")]
        except ValueError:
            parts = []
        if len(parts) != len(names):
            raise ValueError(f"row {key!r}: expected {':'.join(names)}")
        row = ref.paper_row(which, *parts)
        if row is None:
            raise ValueError(f"no row {key!r} in {ref.PAPER_TABLES[which]}")
        out.append(row)
    return out


def reach_scene(row, dx, h_over_dx, length, relaxations, name, alpha=None, **model):
    """The row's periodic reach, as scene text; ``alpha`` overrides the row's
    (Table 1: 0.01), ``model`` goes to mpisph.design.scene_text (extra
    effects, sound speed factor, kernel, bed model)."""
    alpha = row.get("alpha", 0.01) if alpha is None else alpha
    depth, q = row["depth_m"], row["q_m2s"]
    v = q / depth
    n = float(cal.manning_n(depth, v, S0))
    d = dict(q=q, n=n, slope=S0, depth=depth, velocity=v, dx=dx, d_a=dx / depth,
             alpha=alpha, similarity=cal.similarity_number(alpha, dx / depth), c_rough=row["c_rough"],
             manning_in=n)
    end = relaxations * v / (2 * 9.81 * S0)
    return des.scene_text(d, "periodic", length, name=name, end_s=end, h_over_dx=h_over_dx, **model)


def protocol(q, length=None, relaxations=None):
    """The reach length (m) and run length (relaxation times V / (2 g S0)) of
    the tables' runs (docs/log/table1.md): 8 m for q <= 2 and 4 m above, 4
    relaxation times and 3 from q = 20; a value given overrides its default."""
    if length is None:
        length = 8.0 if q <= 2 else 4.0
    if relaxations is None:
        relaxations = 3.0 if q >= 20 else 4.0
    return length, relaxations


def summarise(results):
    """One line over the rows of scripts/paper/table1.py (dicts with n_err, H_err,
    a_over_u_star and a_over_u_star_paper, or an ``error``): the n error
    first (the figure the comparison is about), then H, then a/v* against
    the paper's.  A failed row counts in the rows, not in the medians."""
    done = [r for r in results if "n_err" in r]
    if not done:
        return f"{len(results)} rows, none analysed"
    n_err = [abs(r["n_err"]) for r in done]
    h_err = [abs(r["H_err"]) for r in done]
    ratio = [r["a_over_u_star"] / r["a_over_u_star_paper"] for r in done
             if math.isfinite(r["a_over_u_star"]) and math.isfinite(r["a_over_u_star_paper"])]
    within = sum(abs(x - 1) <= 0.3 for x in ratio)
    line = (f"{len(results)} rows, median |n error| {100 * np.median(n_err):.1f} %, worst {100 * max(n_err):.1f} %; "
            f"median |H error| {100 * np.median(h_err):.1f} %, worst {100 * max(h_err):.1f} %")
    if ratio:
        line += (f"; a/v* over the paper's: median {np.median(ratio):.2f}, "
                 f"range {min(ratio):.2f}-{max(ratio):.2f}, {within} of {len(ratio)} within 30 %")
    return line
