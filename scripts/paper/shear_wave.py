"""E4's shear viscosity from a decaying shear wave (no walls, no gravity).

    .venv/bin/python scripts/paper/shear_wave.py [--alpha 0.01 0.03 0.05 0.2] [--h-over-dx 1.5] [--t-end 3]

A slab 1 m long (periodic) and 1 m deep, dx = 0.05 m, c_s = 20 m/s, starts
at rest but for v_y = U sin(k x), U = 0.05 m/s (--amplitude), k = 2 pi / L.  Navier-Stokes
gives v_y = U exp(-nu k^2 t) sin(k x).  The script fits the decay of the
wave's amplitude in the slab's middle (0.3 < y < 0.7 m, a full kernel from
the free surfaces) over ten records and prints nu against alpha c_s h / 16
(mpisph.analysis.viscous_regime), and the largest deviation of the log
amplitude from the fitted line (an exponential decay has none).
"""
import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from decomposition.comm import SlabDecomposition, world  # noqa: E402
from mpisph.scene import from_dict  # noqa: E402
from mpisph.simulation import Simulation  # noqa: E402

L, DX, U = 1.0, 0.05, 0.05


def shear_wave(alpha, h_over_dx, t_end, records=10, kernel="gaussian", extra_effects=(), amplitude=U):
    """(scene, k, records x [time, amplitude, total y momentum])."""
    sc = from_dict({"name": "shear_wave", "effects": ["pressure", "artificial_viscosity"] + list(extra_effects),
                    "domain": {"x_min_m": 0.0, "x_max_m": L, "y_min_m": -1.0, "y_max_m": 2.0, "periodic_x": True},
                    "particles": {"dx_m": DX, "h_over_dx": h_over_dx, "kernel": kernel},
                    "physics": {"gravity_m_s2": [0.0, 0.0], "alpha": alpha, "max_speed_m_s": 2.0,
                                "sound_speed_factor": 10.0},
                    "fluid": [{"x_min_m": 0.0, "x_max_m": L, "y_min_m": 0.0, "y_max_m": 1.0}],
                    "time": {"end_s": t_end}})
    k = 2 * math.pi / L
    comm = world()
    sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
    f = sim.fluid
    f.vy[:f.n_owned] = amplitude * np.sin(k * f.x[:f.n_owned])

    def measure():
        n = f.n_owned
        x, y, vy, m = f.x[:n], f.y[:n], f.vy[:n], f.mass[:n]
        mid = (y > 0.3) & (y < 0.7)
        amp = 2 * math.hypot(np.mean(vy[mid] * np.sin(k * x[mid])), np.mean(vy[mid] * np.cos(k * x[mid])))
        return amp, float(np.sum(m * vy))

    out = [(0.0,) + measure()]
    for i in range(1, records + 1):
        sim.run(t_end=t_end * i / records, write=False)
        out.append((t_end * i / records,) + measure())
    return sc, k, np.array(out)


def decay(sc, k, rec):
    """nu from the fitted decay, nu / (alpha c_s h / 16), the largest |log
    residual| and the amplitude's final fraction."""
    t, amp = rec[:, 0], rec[:, 1]
    slope, icpt = np.polyfit(t[1:], np.log(amp[1:]), 1)
    resid = np.log(amp[1:]) - (slope * t[1:] + icpt)
    nu = -slope / k ** 2
    nu_e4 = sc.physics.alpha * sc.c_s * sc.h / 16
    return nu, nu / nu_e4 if nu_e4 > 0 else math.nan, float(np.max(np.abs(resid))), amp[-1] / amp[0]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--alpha", type=float, nargs="+", default=[0.01, 0.03, 0.05, 0.2])
    ap.add_argument("--h-over-dx", type=float, default=1.5)
    ap.add_argument("--t-end", type=float, default=3.0)
    ap.add_argument("--kernel", choices=("gaussian", "wendland_c2"), default="gaussian")
    ap.add_argument("--amplitude", type=float, default=U, help=f"U in m/s (default {U:g})")
    ap.add_argument("--add-effects", nargs="+", default=[], choices=("density_filter",),
                    help="effects added to pressure and artificial viscosity")
    a = ap.parse_args(argv)
    print("| alpha | h/dx | kernel, effects | U (m/s) | t_end (s) | nu (m^2/s) | nu / (alpha c_s h / 16) "
          "| largest log residual | amplitude left |")
    print("|---|---|---|---|---|---|---|---|---|")
    what = ", ".join([a.kernel] + a.add_effects)
    for alpha in a.alpha:
        nu, ratio, res, left = decay(*shear_wave(alpha, a.h_over_dx, a.t_end, kernel=a.kernel,
                                                 extra_effects=a.add_effects, amplitude=a.amplitude))
        print(f"| {alpha:g} | {a.h_over_dx:g} | {what} | {a.amplitude:g} | {a.t_end:g} | {nu:.4g} | {ratio:.3f} "
              f"| {res:.3f} | {left:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
