"""The stage buffer against a weir in the geometry, on the 20 m test reach (docs/rivers.md).

    NUMBA_NUM_THREADS=1 .venv/bin/python scripts/bench/stage_vs_weir.py 0 gate
    NUMBA_NUM_THREADS=1 .venv/bin/python scripts/bench/stage_vs_weir.py 0.2268 weir

tests/rivers/reach_stage.toml run to 45 s on one rank: with its stage buffer
("gate"), or with a free outlet behind a weir block of crest height P
(three wall segments, 0.2 m long; P = 0.2268 m holds 0.6 m at q = 0.5 by
q = Cd (2/3) sqrt(2 g) H^1.5 with Rehbock's Cd = 0.611 + 0.08 H / P).  Prints the depth over 14-18 m every 5 s and its mean
over 25-45 s.
"""
import sys
from pathlib import Path

import numpy as np
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from mpisph.scene import load
from decomposition.comm import SlabDecomposition, world
from mpisph.simulation import Simulation
P = float(sys.argv[1]); mode = sys.argv[2]
sc = load(ROOT / "tests" / "rivers" / "reach_stage.toml")
sc.time.end_s = 45.0
if mode == "weir":
    sc.outflow.stage = "free"; sc.outflow.buffer_m = 0.0; sc.outflow.x_m = 20.4
    sc.walls.segments = [[-0.5, 0.0, 21.0, 0.0], [19.5, 0.0, 19.5, P], [19.5, P, 19.7, P], [19.7, P, 19.7, 0.0]]
    sc.fluid[0].x_max_m = 19.4
sim = Simulation(sc, SlabDecomposition.factory(world()), None, log=None)
f = sim.fluid
rows = []
while sim.stepper.t < sc.time.end_s - 1e-9:
    sim.run(t_end=min(sc.time.end_s, sim.stepper.t + 1.0), write=False)
    n = f.n_owned
    k = np.floor(f.x[:n]).astype(int); ok = (k >= 0) & (k < 21)
    depth = np.bincount(k[ok], minlength=21) * sc.particles.dx_m ** 2
    rows.append((sim.stepper.t, depth[14:18].mean()))
    if int(sim.stepper.t + 1e-9) % 5 == 0:
        print(f"t {sim.stepper.t:5.1f} depth 14-18 m {depth[14:18].mean():.3f}", flush=True)
last = [d for t, d in rows if t > 25]
print(mode, "mean 25-45 s", round(float(np.mean(last)), 4), "range", round(float(np.min(last)), 3), round(float(np.max(last)), 3))
