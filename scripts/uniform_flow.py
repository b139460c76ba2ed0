"""Uniform-flow analysis of a run: H, V, q, Manning n, k_s, v*, D_a; the E19
log-law fit of the vertical velocity profile, C_e (E24) and the eddy viscosity
(E22), drawn against the log law like the paper's Figure 8.

    .venv/bin/python scripts/uniform_flow.py RUN/profiles.h5 [--window 0.25]
        [--tol-time 0.02] [--tol-x 0.02] [--fit-z 0 0.9] [--png fig.png] [--json out.json]

The uniform reach is the longest run of contiguous stations whose depth and
velocity vary in time by at most --tol-time over the last --window of the
records, and stay within --tol-x of each other along x (relative ranges).
The log law is fitted to the layers with fit-z[0] H < z < fit-z[1] H.
Exit 2 when the file is unreadable or no uniform reach is found.
"""
import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mpisph.analysis import AnalysisError, analyse, plot, text  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("profiles")
    ap.add_argument("--window", type=float, default=0.25, help="last fraction of the records to use")
    ap.add_argument("--tol-time", type=float, default=0.02, help="allowed relative range in time")
    ap.add_argument("--tol-x", type=float, default=0.02, help="allowed relative range along x")
    ap.add_argument("--fit-z", type=float, nargs=2, default=(0.0, 0.9), metavar=("LO", "HI"),
                    help="fit E19 over LO H < z < HI H")
    ap.add_argument("--datum", choices=("volume", "wall"), default="volume",
                    help="z = 0 of the log-law fit (E19-E23): the water's volume bed (surface - depth), "
                    "or the wall row (the figures before 2026-12-20); mpisph.analysis.analyse says why")
    ap.add_argument("--png", help="draw the vertical profiles (velocity, eddy viscosity)")
    ap.add_argument("--json", help="write the figures as JSON")
    a = ap.parse_args(argv)
    if not 0 < a.window <= 1:
        sys.stderr.write(f"uniform_flow.py: error: --window must lie in (0, 1] (got {a.window})\n")
        return 2
    try:
        r = analyse(a.profiles, a.window, a.tol_time, a.tol_x, tuple(a.fit_z), a.datum)
        print(text(r))
        if a.png:
            plot(r, a.png)
            print(f"figure         {a.png}")
    except AnalysisError as exc:
        sys.stderr.write(f"uniform_flow.py: error: {exc}\n")
        return 2
    if a.json:
        Path(a.json).write_text(json.dumps(r, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
