"""The one cost model: what a scene costs to run, from rates the benchmark and the fed-channel ladder measured.

``mpisph check`` prints :func:`estimate` of a scene; ``mpisph design``
prices its 400 m and 1500 m channels by building the channel scene it would
write and calling :func:`estimate` on it, so that the two always agree.

The rates are particle-steps per second on one core, measured by
``scripts/bench/bench.py`` on the 100 k-particle channel (docs/log/performance.md
gives the run, its date and machine).  The machines are shared and noisy
(+-25 % between runs); the figures here are that run's.  Between measured
h/dx the rate scales as (h_ref / h)^2, the pair count's dependence.

A channel fed from empty (a scene with an inflow) is priced instead from
the runs of the fed-channel ladder, where its kernel and h/dx were fitted
(:func:`fed_channel_seconds`): a filling phase and a full phase, each step a
fixed cost plus a cost per particle.  Its 1-core figure is then the 2-rank
one times SPEEDUP_2RANKS.
"""
import math

from . import geometry
from .kernels.integrate import STAGE_WEIGHTS

# (kernel, h/dx) -> particle-steps/s on 1 core (1 rank x 1 thread), and the
# 2 ranks x 1 thread speed-up over it (the lower of the Gaussian's two), all
# medians of three runs of this tree in one hour (docs/bench_2026-12-23_issue30.txt):
#   scripts/bench/bench.py --h-over-dx 1.5 1.2 --configs 1x1 1x2 2x1 --baseline 5579f5f --fastest --repeat 3
#   scripts/bench/bench.py --kernels wendland_c2 --h-over-dx 1.2 1.5 --configs 1x1 2x1     (three times)
RATES_1CORE = {("gaussian", 1.2): 1.163e6, ("gaussian", 1.5): 0.816e6,
               ("wendland_c2", 1.2): 2.410e6, ("wendland_c2", 1.5): 1.689e6}
SPEEDUP_2RANKS = 1.52
RATES_MEASURED = "2026-12-23 (issue 30), AMD EPYC (docs/log/performance.md)"
# particles.pair_float -> the step's speed-up over float64: the median of the float32 runs of
#   scripts/bench/bench.py --h-over-dx 1.5 1.2 --configs 1x1 2x1 --float32
# (docs/bench_2026-12-23.txt, both h and layouts together)
PAIR_FLOAT_SPEEDUP = {"float64": 1.0, "float32": 1.14}


# Fed channels (a scene with an inflow) on 2 ranks x 1 thread: seconds per step = t0 + N / R, fitted by
# least squares on every progress interval of the fed-channel ladder's runs (scripts/bench/channel_ladder.py
# fit; docs/log/accuracy_cost.md, "Fed channels"), float32 pair loop, Courant 0.3: (kernel, h/dx) -> (t0, R).
FED_RATES_2RANKS = {("gaussian", 1.5): (0.036e-3, 1.495e6), ("wendland_c2", 1.5): (0.558e-3, 2.757e6),
                    ("wendland_c2", 2.0): (0.0, 1.534e6)}
FED_RATES_MEASURED = "fitted 2026-12-25 on six 400 m channels, AMD EPYC (docs/log/accuracy_cost.md)"


def fed_channel_seconds(scene, n_full, steps):
    """2-rank wall seconds of a channel that fills from empty: N grows linearly
    from 0 to ``n_full`` while the front runs from the inlet to the outlet at
    the inflow's speed, then stays; each step costs t0 + N / R
    (:data:`FED_RATES_2RANKS`; None where the kernel and h/dx were not fitted)."""
    p = scene.particles
    fit = FED_RATES_2RANKS.get((p.kernel, p.h_over_dx))
    if fit is None:
        return None
    t0, rate = fit
    # the fit is of float32 pair loops; another arithmetic's step costs in proportion to its bench rate
    scale = PAIR_FLOAT_SPEEDUP["float32"] / PAIR_FLOAT_SPEEDUP[p.pair_float]
    length = min(scene.outflow.x_m, scene.domain.x_max_m) - scene.inflow.x_m
    fill_s = length / (scene.inflow.discharge_m2s / scene.inflow.depth_m)
    end_s = scene.time.end_s
    filled = min(1.0, fill_s / end_s) if end_s > 0 else 1.0
    particle_steps = n_full * steps * (1.0 - 0.5 * filled)          # the mean of the ramp, then full
    return (steps * t0 + particle_steps / rate) * scale


def rate_1core(kernel, h_over_dx):
    """Particle-steps/s on one core for this kernel and h/dx."""
    measured = sorted(h for k, h in RATES_1CORE if k == kernel)
    if not measured:
        raise KeyError(f"no measured rate for kernel {kernel!r}")
    ref = min(measured, key=lambda h: abs(h - h_over_dx))
    return RATES_1CORE[(kernel, ref)] * (ref / h_over_dx) ** 2


def estimate(scene):
    """Particle counts, h, c_s, first dt, memory and cost of a scene, without running it."""
    p = scene.particles
    n_fluid = sum(max(1, round((b.x_max_m - b.x_min_m) / p.dx_m)) * max(1, round((b.y_max_m - b.y_min_m) / p.dx_m))
                  for b in scene.fluid)
    walls = geometry.wall_particles(scene.walls.segments, scene.walls.dxc_m) if scene.walls.segments else None
    n_wall = walls.n if walls is not None else 0
    if "inflow" in scene.effects:
        # a channel that fills: count it full, from the inlet to the outlet at the inflow depth
        end = min(scene.outflow.x_m, scene.domain.x_max_m)
        n_fluid = max(n_fluid, int((end - scene.inflow.x_m) * scene.inflow.depth_m / p.dx_m ** 2))
    dt = min(scene.time.dt_max_s, scene.time.cfl * scene.h / (scene.c_s + scene.physics.max_speed_m_s))
    steps = int(math.ceil(scene.time.end_s / dt))
    rate = rate_1core(p.kernel, p.h_over_dx) * PAIR_FLOAT_SPEEDUP[p.pair_float]
    # the rates are of RK3 steps (3 force evaluations); another integrator's step costs in proportion
    seconds = float(n_fluid) * steps / rate * len(STAGE_WEIGHTS[scene.time.integrator]) / len(STAGE_WEIGHTS["rk3"])
    seconds_2 = seconds / SPEEDUP_2RANKS
    fed = fed_channel_seconds(scene, n_fluid, steps) if "inflow" in scene.effects else None
    if fed is not None:
        seconds_2 = fed * len(STAGE_WEIGHTS[scene.time.integrator]) / len(STAGE_WEIGHTS["rk3"])
        seconds = seconds_2 * SPEEDUP_2RANKS
    return dict(n_fluid=int(n_fluid), n_wall=int(n_wall), dx=p.dx_m, h=scene.h, c_s=scene.c_s, dt=dt, steps=steps,
                memory_mb=(n_fluid * 8 * 20 + n_wall * 8 * 6) / 1e6 * 2.0, particle_steps=float(n_fluid) * steps,
                rate_1core=rate, est_seconds_1core=seconds, est_seconds_2ranks=seconds_2,
                model="fed channel (ladder fit)" if fed is not None else "bench rate")
