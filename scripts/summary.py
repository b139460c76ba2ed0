"""Summary of a channel run: inflow, outflow, mass balance, downstream reach.

    .venv/bin/python scripts/summary.py RUN/profiles.h5 [--reach 0.2]

Reads ``profiles.h5`` (mpisph.readers) and the run's ``run.json`` beside it (plain
json) and prints the particles and mass injected, inside and left, whether
injected = inside + left holds, and the mean depth, velocity, discharge and
Froude number of the downstream reach (the last ``--reach`` fraction of the
stations) at the last record.  ``--series K`` adds a table, every K-th record,
of the channel's mean velocity (momentum / mass over all wet stations), its
water volume, and the downstream reach's depth and velocity.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mpisph import readers  # noqa: E402


def main(path, reach=0.2, series=0):
    path = Path(path)
    try:
        d = readers.profiles(path)
        n, t, x = d["n"], d["time"], d["x"]
        last = {k: d[k][n - 1] for k in ("depth", "velocity", "discharge", "froude")} if n else None
        hist = {k: d[k] for k in ("depth", "velocity", "momentum", "density")} if series else None
    except (OSError, KeyError) as exc:
        sys.stderr.write(f"summary.py: error: {path} is not a readable mpisph profiles file: {exc}\n")
        return 2
    if not n:
        sys.stderr.write(f"summary.py: error: {path} holds no records\n")
        return 2
    marker = path.parent / "run.json"
    info = json.loads(marker.read_text()) if marker.exists() else {}
    fin = info.get("final", {})
    print(f"run: {info.get('status', 'unknown status')}, t = {t[-1]:.4g} s, {n} profile records")
    if "injected" in fin:
        inj, left, inside = fin["injected"], fin.get("left", 0), fin["n"]
        print(f"particles: injected {inj}, inside {inside}, left {left}; "
              f"balance {'holds' if inj == inside + left else 'BROKEN'} (injected - inside - left = {inj - inside - left})")
        m_in, m_left, m_inj = fin["mass"], fin.get("left_mass_kg", 0.0), fin["injected_mass_kg"]
        print(f"mass: injected {m_inj:.6g} kg, inside {m_in:.6g} kg, left {m_left:.6g} kg; "
              f"relative error {(m_in + m_left - m_inj) / m_inj:.2e}")
    k0 = int(len(x) * (1 - reach))
    sel = slice(k0, len(x))
    if series:
        dxs = x[1] - x[0] if len(x) > 1 else 1.0
        print(f"{'t (s)':>8} {'mean V (m/s)':>13} {'volume (m^2)':>13} {'reach H (m)':>12} {'reach V (m/s)':>14}")
        for r in range(0, n, series):
            mass = np.nansum(hist["depth"][r] * hist["density"][r]) * dxs
            mom = np.nansum(hist["momentum"][r]) * dxs
            vol = np.nansum(hist["depth"][r]) * dxs
            with np.errstate(invalid="ignore"):
                h_r = np.nanmean(hist["depth"][r][sel]) if np.isfinite(hist["depth"][r][sel]).any() else np.nan
                v_r = np.nanmean(hist["velocity"][r][sel]) if np.isfinite(hist["velocity"][r][sel]).any() else np.nan
            v = mom / mass if mass > 0 else np.nan
            print(f"{t[r]:8.3f} {v:13.4f} {vol:13.4f} {h_r:12.4f} {v_r:14.4f}")
    wet = ~np.isnan(last["depth"][sel])
    if not wet.any():
        print(f"downstream reach x >= {x[k0]:.4g} m: dry at the last record")
        return 0
    print(f"downstream reach x = {x[k0]:.4g} .. {x[-1]:.4g} m at t = {t[-1]:.4g} s: "
          f"depth {np.nanmean(last['depth'][sel]):.4g} m, velocity {np.nanmean(last['velocity'][sel]):.4g} m/s, "
          f"q {np.nanmean(last['discharge'][sel]):.4g} m^2/s, Froude {np.nanmean(last['froude'][sel]):.3g}")
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("profiles")
    ap.add_argument("--reach", type=float, default=0.2, help="downstream fraction of the stations")
    ap.add_argument("--series", type=int, default=0, metavar="K", help="print every K-th record over time")
    a = ap.parse_args()
    sys.exit(main(a.profiles, a.reach, a.series))
