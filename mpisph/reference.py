"""Published reference data used by the validation cases and tests."""
import csv
from pathlib import Path

import numpy as np

# Martin, J. C. & Moyce, W. J. (1952) An experimental study of the collapse of
# liquid columns on a rigid horizontal plane. Phil. Trans. R. Soc. Lond. A 244,
# 312-324, Figure 3, n^2 = 2 (column height 2a), a = 2.25 in: surge-front
# position Z = z/a against T = t sqrt(2 g / a), points read off the figure.
MARTIN_MOYCE_T = np.array([0.832, 1.219, 1.997, 2.547, 3.345, 4.034])
MARTIN_MOYCE_Z = np.array([1.217, 1.474, 2.292, 2.995, 4.134, 4.944])

# Koshizuka, S. & Oka, Y. (1996) Moving-particle semi-implicit method for
# fragmentation of incompressible fluid. Nucl. Sci. Eng. 123, 421-434:
# their experiment, same non-dimensional variables, L = a.
KOSHIZUKA_OKA_T = np.array([0.381, 0.769, 1.153, 1.537, 1.935, 2.323, 2.719, 3.096])
KOSHIZUKA_OKA_Z = np.array([1.111, 1.252, 1.505, 1.892, 2.241, 2.615, 3.003, 3.624])


def surge_front(time_s, x_front_m, a_m, g=9.81, data="martin_moyce"):
    """Relative error of a simulated surge front at the reference times.

    Returns (T, Z_ref, Z_sim, relative error) for the reference points inside
    the simulated time range.
    """
    T_ref, Z_ref = ((MARTIN_MOYCE_T, MARTIN_MOYCE_Z) if data == "martin_moyce"
                    else (KOSHIZUKA_OKA_T, KOSHIZUKA_OKA_Z))
    T = np.asarray(time_s) * np.sqrt(2 * g / a_m)
    Z = np.asarray(x_front_m) / a_m
    keep = (T_ref >= T.min()) & (T_ref <= T.max())
    Zs = np.interp(T_ref[keep], T, Z)
    return T_ref[keep], Z_ref[keep], Zs, (Zs - Z_ref[keep]) / Z_ref[keep]


# The paper's calibration tables, rows as published (cases/reference/):
# Table 1 at alpha = 0.01, keyed by (C_rough, q), with its depth, u*, n and
# a; Table 2 keyed by (alpha, C_rough, q), with its depth and a/v*.  Every
# row is at the paper's bed slope.
PAPER_SLOPE = 0.01
PAPER_TABLES = {1: Path(__file__).resolve().parents[1] / "cases" / "reference" / "table1_calibration.csv",
                2: Path(__file__).resolve().parents[1] / "cases" / "reference" / "table2_calibration.csv"}
ROW_KEYS = {1: ("c_rough", "q_m2s"), 2: ("alpha", "c_rough", "q_m2s")}


def paper_rows(table):
    """The rows of the paper's Table 1 or 2, each a dict of floats."""
    with open(PAPER_TABLES[table]) as fh:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def paper_row(table, *key):
    """The row of Table ``table`` at ``key`` (Table 1: C_rough, q; Table 2:
    alpha, C_rough, q), or None where the paper has none."""
    names = ROW_KEYS[table]
    if len(key) != len(names):
        raise ValueError(f"a Table {table} row is keyed by {', '.join(names)} (got {key})")
    for r in paper_rows(table):
        if all(abs(r[n] - k) <= 1e-12 * max(1.0, abs(k)) for n, k in zip(names, key)):
            return r
    return None


def paper_n(row):
    """The row's Manning n: Table 1's column, or E8 with the row's depth
    where the table gives none (Table 2)."""
    if "manning_n" in row:
        return row["manning_n"]
    h = row["depth_m"]
    return h ** (2 / 3) * PAPER_SLOPE ** 0.5 / (row["q_m2s"] / h)


def paper_a_over_u_star(row):
    """The row's a/v*: Table 2's column, or Table 1's a over its u*."""
    return row["a_over_u_star"] if "a_over_u_star" in row else row["a_ms"] / row["u_star_ms"]
