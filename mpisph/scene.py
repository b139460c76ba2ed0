"""Scenes: TOML files in ``cases/`` read into typed dataclasses.

A scene lists its effects (``effects = [...]``); setup builds exactly those
effect objects.  Every parameter has a typed default below with a one-line
comment; SI units are in the key names.  Bad input raises
:class:`SceneError`, which names the file, the key and what is allowed; the
CLI turns it into one line on stderr and exit code 2, before anything is
written.
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .effects import EFFECTS, sections as effect_sections
from .effects.outflow import OutflowParams
from .kernels.integrate import STAGE_WEIGHTS
from .kernels.smoothing import KERNELS, SUPPORT_OVER_H
from .params import SceneError, bounded, check_bounds, number_list  # noqa: F401  (re-exported)


H_OVER_DX_RANGE = (0.8, 2.5)
# walls.manning_n (manning_friction), s m^-1/3: a bed outside it is a typo (0.3 for 0.03, 3.0), not a river.
# The top is Chow's (Open-Channel Hydraulics, 1959, table 5-6) roughest tabulated surfaces: dense willows and
# flood plains of heavy brush and timber, 0.15-0.20.  His smoothest are lucite and glass (0.008-0.010); the
# bottom lies below them, since the paper's SPH rows flow at n = 0.0074-0.0078 (cases/reference: Table 1's
# C_rough 0.0005 rows; Table 2's through E8), which mpisph/paper_reach.py feeds the Manning bed as its n, and a
# calibration (mpisph calibrate --model manning) steps the bed's n by n_target / n_sim, a few % below the target.
MANNING_N_RANGE = (0.005, 0.2)
# walls.c_rough (friction, E16-E17: tau_f = rho C_rough |v|^2 on the band), dimensionless.  0 is a frictionless
# wall (cases/developing_channel_q2_lj.toml, lj_channel_q10*.toml).  The paper's Tables 1-2 use 0.0005-0.008
# (cases/reference), the cases up to 0.02 (uniform_reach_tiny.toml); above about 0.02 the model's n stops
# growing (it saturated near 0.030 for C_rough >= 0.021, docs/log/calibrate.md), so 0.05 leaves room for
# calibrations and a skin-friction coefficient of a rough river bed (g n^2 / H^(1/3) = 0.04 at n = 0.05,
# H = 0.3 m), and refuses a misplaced decimal (0.4 for 0.004).
C_ROUGH_RANGE = (0.0, 0.05)



@dataclass
class Domain:
    x_min_m: float = 0.0            # upstream end of the computational box
    x_max_m: float = 1.0            # downstream end of the computational box
    y_min_m: float = 0.0            # bottom of the box (below the lowest wall)
    y_max_m: float = 1.0            # top of the box (splashes above it stay in the top cell row)
    periodic_x: bool = False        # streamwise-periodic box (x_max wraps to x_min)


@dataclass
class Particles:
    dx_m: float = bounded(0.1, 0, open_lo=True)  # fluid particle spacing
    h_over_dx: float = bounded(1.2, *H_OVER_DX_RANGE)  # smoothing length h / dx (the paper does not state it)
    kernel: str = "gaussian"        # "gaussian" (truncated at 3h, the paper's) or "wendland_c2"
    pair_float: str = "float64"     # arithmetic of the pressure + viscosity pair loop: "float64" (the paper's) or "float32" (beyond the paper: kernels.pairs.pressure_viscosity32)
    rho0_kg_m3: float = bounded(1000.0, 0, open_lo=True)  # reference density of E3


@dataclass
class Physics:
    gravity_m_s2: list = field(default_factory=lambda: [0.0, -9.81])  # gravity vector (x along the channel, y up)
    slope: float = math.nan         # the bed slope S0 = tan(theta) of a channel drawn horizontal: sets gravity_m_s2 = 9.81 (sin theta, -cos theta) (give one of the two)
    alpha: float = bounded(0.01, 0)  # E4 artificial viscosity alpha (paper: 0.01)
    beta: float = bounded(0.0, 0)  # E4 artificial viscosity beta (paper: 0)
    gamma: float = bounded(7.0, 1)  # E3 Tait exponent
    max_speed_m_s: float = bounded(1.0, 0, open_lo=True)  # largest flow speed expected; sets c_s
    sound_speed_factor: float = bounded(10.0, 1, note=", 10 or more recommended")  # c_s = factor * max_speed_m_s (>= 10 keeps |drho/rho| < 1 %)
    damping_time_s: float = bounded(1.0, 0, open_lo=True)  # initial_damping: relaxation lasts from t = 0 to this time
    damping_tau_s: float = bounded(0.05, 0, open_lo=True)  # initial_damping: time scale tau of a = -(1 - t/t_d) v / tau


@dataclass
class Walls:
    dxc_m: float = 0.04             # wall particle spacing (paper: 0.04 m for dx = 0.1 m)
    r0_over_dx: float = bounded(1.0, 0, open_lo=True)  # E6 range r0 / dx (paper: r0 = dx)
    d0_m2_s2: float = bounded(10.0, 0, open_lo=True)  # E6 strength d0, of the order of g H (paper: 10)
    p1: float = 4.0                 # E6 repulsive exponent
    p2: float = 2.0                 # E6 attractive exponent
    r_floor_over_r0: float = bounded(0.02, 0, 1, open_lo=True, open_hi=True)  # E6 evaluated at max(r, r_floor): finite force as r -> 0
    start_gap_over_r0: float = bounded(0.9, 0, 1, note=", 0 meaning off")  # fluid particles that start closer than this * r0 to a wall particle are moved out to it (0: off)
    segments: list = field(default_factory=list)  # [[x0, y0, x1, y1], ...]; fluid lies on the left going from 0 to 1
    c_rough: float = bounded(0.0, 0)  # friction: E17 roughness coefficient C_rough (dimensionless)
    friction_count: str = "particle"  # friction: E17 once per fluid particle near a wall ("particle") or once per wall particle within r0 ("pair")
    manning_n: float = bounded(0.0, 0)  # manning_friction: the bed's Manning n (s m^-1/3): tau_b = rho g n^2 |U| U / H^(1/3)




@dataclass
class Profiles:
    interval_s: float = bounded(0.0, 0)  # simulated time between profile records (0: no profiles.h5)
    dx_m: float = 0.5               # station spacing along the axis
    x_start_m: float = 0.0          # first station's upstream edge
    x_end_m: float = 1.0            # last station's downstream edge
    bed_y_m: float = 0.0            # y of the bed (depths and vertical profiles are measured from it)
    vertical_x_m: list = field(default_factory=list)  # stations with vertical velocity profiles








@dataclass
class FluidBlock:
    x_min_m: float = 0.0            # block extent; particles at cell centres of a dx lattice
    x_max_m: float = 0.0
    y_min_m: float = 0.0
    y_max_m: float = 0.0            # free surface of the block (hydrostatic density below it)
    vx_m_s: float = 0.0             # initial velocity
    vy_m_s: float = 0.0


@dataclass
class Probe:
    name: str = ""                  # probe: a name (letters, digits, _ and -), its group in probes.h5
    x_m: float = 0.0                # probe: the point sampled
    y_m: float = 0.0
    interval_s: float = 0.01        # probe: simulated time between samples


@dataclass
class Gauge:
    name: str = ""                  # gauge: a name (letters, digits, _ and -), its group in probes.h5
    x_m: float = 0.0                # gauge: the free-surface elevation above this x
    y_min_m: float = math.nan       # gauge: the vertical line scanned (default: the domain's y range)
    y_max_m: float = math.nan
    interval_s: float = 0.01        # gauge: simulated time between samples


@dataclass
class Time:
    end_s: float = bounded(1.0, 0, open_lo=True)  # simulated end time
    cfl: float = bounded(0.2, 0, 1, open_lo=True)  # Courant coefficient: dt <= cfl h / (c_s + |v|max)
    force_coef: float = bounded(0.25, 0, 1, open_lo=True)  # force condition: dt <= force_coef sqrt(h / |a|max)
    viscous_coef: float = bounded(0.4, 0, 1, open_lo=True)  # viscous condition: dt <= viscous_coef h / (c_s + 0.6 (alpha c_s + beta mu_max))
    dt_max_s: float = bounded(1.0e-2, 0, open_lo=True)  # upper bound on dt
    dt_min_s: float = 1.0e-7        # floor: a scene whose dt would be smaller is refused, a run whose dt falls below it stops
    defer_edits: bool = False       # inflow and outflow add and remove particles only at steps whose lists the skin rebuilds anyway (beyond the paper: fewer builds; docs/log/performance.md)
    integrator: str = "rk3"         # "rk3": the paper's third-order Runge-Kutta (3 force evaluations a step); "symplectic": predictor-corrector, 2 a step (not the paper's; docs/log/accuracy_cost.md)


@dataclass
class Output:
    folder: str = "runs/out"        # run folder (relative to the working directory); --out overrides
    snapshot_interval_s: float = 0.1  # simulated time between particle snapshots (<= 0: only first and last)
    progress_interval_s: float = bounded(10.0, 0, open_lo=True)  # wall-clock seconds between progress lines on rank 0
    fields: list = field(default_factory=lambda: ["x", "y", "vx", "vy", "rho", "p", "id"])  # snapshot fields


@dataclass
class Checkpoint:
    interval_s: float = bounded(0.0, 0, note=", 0 meaning never")  # simulated seconds between checkpoints (0: none by simulated time)
    wall_interval_s: float = bounded(3600.0, 0, note=", 0 meaning never")  # wall-clock seconds between checkpoints (0: none by wall time)
    keep: int = bounded(2, 1)  # checkpoints kept in the run folder (the newest ones)


@dataclass
class Guard:
    every_steps: int = bounded(10, 0)  # blow-up guard: check particles every this many steps (0: only dt's check)
    density_tolerance: float = bounded(0.2, 0, 1, open_lo=True, open_hi=True)  # blow-up guard: stop when |rho / rho0 - 1| exceeds this
    wall_tolerance_dx: float = bounded(0.5, 0)  # blow-up guard: stop when a particle is this many dx beyond a wall


@dataclass
class SceneCore:
    """The sections every scene has; Scene adds one per effect that owns a section."""
    name: str = "scene"             # a short name, stored in the output
    description: str = ""           # free text
    effects: list = field(default_factory=list)  # the effects this scene computes; nothing else runs
    domain: Domain = field(default_factory=Domain)
    particles: Particles = field(default_factory=Particles)
    physics: Physics = field(default_factory=Physics)
    walls: Walls = field(default_factory=Walls)
    fluid: list = field(default_factory=list)     # [[fluid]] blocks (FluidBlock)
    probes: list = field(default_factory=list)    # [[probes]]: points sampled for p, vx, vy (Probe)
    gauges: list = field(default_factory=list)    # [[gauges]]: free-surface elevation above an x (Gauge)
    time: Time = field(default_factory=Time)
    profiles: Profiles = field(default_factory=Profiles)
    checkpoint: Checkpoint = field(default_factory=Checkpoint)
    guard: Guard = field(default_factory=Guard)
    output: Output = field(default_factory=Output)
    path: str = ""                  # file it was read from (not a key)

    # --- derived quantities -------------------------------------------------
    @property
    def h(self):
        return self.particles.h_over_dx * self.particles.dx_m

    @property
    def c_s(self):
        return self.physics.sound_speed_factor * self.physics.max_speed_m_s

    @property
    def r0(self):
        return self.walls.r0_over_dx * self.particles.dx_m

    @property
    def kernel_id(self):
        """The smoothing kernel's id in the pair loops (kernels.smoothing)."""
        return KERNELS[self.particles.kernel]

    @property
    def support(self):
        """The kernel's support radius (m): 3h for the Gaussian, 2h for
        Wendland C2; the one place it is computed."""
        return SUPPORT_OVER_H[self.kernel_id] * self.h

    @property
    def tait_b(self):
        """E3's B = rho0 c_s^2 / gamma (Pa), the one place it is computed."""
        return self.particles.rho0_kg_m3 * self.c_s ** 2 / self.physics.gamma

    def resolved(self):
        """Flat {"section.key": value} of every parameter (for HDF5 attributes)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "path":
                continue
            v = getattr(self, f.name)
            if dataclasses.is_dataclass(v):
                for g in dataclasses.fields(v):
                    out[f"{f.name}.{g.name}"] = getattr(v, g.name)
            elif f.name in ("fluid", "probes", "gauges"):
                out[f.name] = json.dumps([dataclasses.asdict(b) for b in v])
            else:
                out[f.name] = v
        return out

    def to_json(self):
        d = dataclasses.asdict(self)
        d.pop("path")
        return json.dumps(d, sort_keys=True)


CORE_SECTIONS = {"domain": Domain, "particles": Particles, "physics": Physics, "walls": Walls, "time": Time,
                 "output": Output, "profiles": Profiles, "checkpoint": Checkpoint, "guard": Guard}
# the sections of effects (effects.registry): [inflow], [outflow], [density_filter], ... -> (dataclass, effect)
EFFECT_SECTIONS = effect_sections()
SECTIONS = {**CORE_SECTIONS, **{k: cls for k, (cls, _) in EFFECT_SECTIONS.items()}}
# a Scene: the core sections and one field per effect section, its default the section's defaults
Scene = dataclasses.make_dataclass(
    "Scene", [(k, cls, field(default_factory=cls)) for k, (cls, _) in EFFECT_SECTIONS.items()],
    bases=(SceneCore,), namespace={"__module__": __name__})
TOP_KEYS = {"name": str, "description": str, "effects": list, "fluid": list, "probes": list, "gauges": list}
ARRAYS = {"fluid": FluidBlock, "probes": Probe, "gauges": Gauge}     # arrays of tables [[fluid]], ...
KERNEL_NAMES = tuple(KERNELS)                    # particles.kernel (kernels.smoothing)
INTEGRATOR_NAMES = tuple(STAGE_WEIGHTS)          # time.integrator (kernels.integrate)
FRICTION_COUNTS = ("particle", "pair")
PAIR_FLOATS = ("float64", "float32")


def _typed(path, key, value, default):
    """Check a value against the type of its default; ints are accepted as floats."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise SceneError(path, key, f"must be true or false (got {value!r})")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(path, key, f"must be an integer (got {value!r})")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(path, key, f"must be a number (got {value!r})")
        try:
            value = float(value)
        except OverflowError:
            raise SceneError(path, key, "must be finite (got an integer too large for a float)") from None
        if not math.isfinite(value):
            raise SceneError(path, key, f"must be finite (got {value!r})")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise SceneError(path, key, f"must be a string (got {value!r})")
        return value
    if isinstance(default, list):
        if not isinstance(value, list):
            raise SceneError(path, key, f"must be a list (got {value!r})")
        return value
    return value


def _section(path, name, cls, table):
    if not isinstance(table, dict):
        raise SceneError(path, name, f"must be a table [{name}] (got {table!r})")
    obj = cls()
    allowed = [f.name for f in dataclasses.fields(cls)]
    for key, value in table.items():
        if key not in allowed:
            raise SceneError(path, f"{name}.{key}",
                             f"unknown key; {did_you_mean(key, allowed)}allowed in [{name}]: {', '.join(allowed)}")
        setattr(obj, key, _typed(path, f"{name}.{key}", value, getattr(obj, key)))
    return obj


def did_you_mean(name, allowed):
    """``"did you mean 'x'? "`` with the allowed name closest to ``name``
    (difflib), or "" when none is close."""
    close = difflib.get_close_matches(str(name), [str(a) for a in allowed], n=1)
    return f"did you mean {close[0]!r}? " if close else ""


def with_settings(text, settings, who="mpisph"):
    """Scene text with ``section.key=value`` settings applied (each value read
    as TOML), its comment lines kept and the settings noted after them: a
    variant of a scene, for experiments (scripts/paper/table1.py --set)."""
    if not settings:
        return text
    import tomli_w
    d = tomllib.loads(text)
    for item in settings:
        key, sep, value = item.partition("=")
        section, dot, name = key.partition(".")
        if not (sep and dot and section and name):
            raise SceneError("--set", item, "expected SECTION.KEY=VALUE")
        try:
            d.setdefault(section, {})[name] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            raise SceneError("--set", item, f"{value!r} is not a TOML value") from None
    head = "".join(line + "\n" for line in text.splitlines() if line.startswith("#"))
    return head + f"# with {who} --set {' '.join(settings)}\n" + tomli_w.dumps(d)


def load(path) -> Scene:
    """Read and validate a scene file; raise :class:`SceneError` on bad input.

    Beyond :func:`from_dict`: the keys a file must give (REQUIRED_KEYS) and
    the bed's coefficient in its plausible range (MANNING_N_RANGE,
    C_ROUGH_RANGE), checks that scenes built in code skip (_validate_file)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SceneError(path, None, f"cannot read the scene file ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(path, None, f"malformed TOML: {exc}") from None
    scene = from_dict(data, path)
    _validate_file(scene, data, path)
    return scene


def from_dict(data, path="<scene>") -> Scene:
    """Build and validate a :class:`Scene` from a parsed TOML table."""

    scene = Scene(path=str(path))
    for key, value in data.items():
        if key in SECTIONS:
            setattr(scene, key, _section(path, key, SECTIONS[key], value))
        elif key in TOP_KEYS:
            if key in ARRAYS:
                if not isinstance(value, list):
                    raise SceneError(path, key, f"must be an array of tables [[{key}]]")
                setattr(scene, key, [_section(path, f"{key}[{i}]", ARRAYS[key], b) for i, b in enumerate(value)])
            else:
                setattr(scene, key, _typed(path, key, value, getattr(scene, key)))
        else:
            allowed = sorted(list(TOP_KEYS) + [f"[{s}]" for s in SECTIONS])
            raise SceneError(path, key, f"unknown key; {did_you_mean(key, list(TOP_KEYS) + list(SECTIONS))}"
                                        f"allowed at top level: {', '.join(allowed)}")
    _validate_effects(scene.effects, path)
    _validate_effect_sections(data, scene.effects, path)        # needs the raw keys: a section given
    _apply_slope(scene, data, path)
    validate(scene, path)
    return scene


G = 9.81            # m/s^2: gravity's magnitude where physics.slope sets its direction
SLOPE_RANGE = (-1.0, 1.0)       # physics.slope: beds up to 45 degrees either way


def _apply_slope(scene, data, path):
    """physics.slope given: gravity tilted to the bed, G (sin theta, -cos theta)
    with tan(theta) = S0, for a channel drawn horizontal (x along the bed)."""
    table = data.get("physics") or {}
    if "slope" not in table:
        return
    s0 = scene.physics.slope
    if "gravity_m_s2" in table:
        raise SceneError(path, "physics.slope", "give physics.slope or physics.gravity_m_s2, not both: the slope "
                                                "sets gravity's direction")
    if not SLOPE_RANGE[0] <= s0 <= SLOPE_RANGE[1]:
        raise SceneError(path, "physics.slope", f"must lie in [{SLOPE_RANGE[0]:g}, {SLOPE_RANGE[1]:g}] (S0 = "
                                                f"tan(theta), a bed of up to 45 degrees; got {s0:g})")
    scene.physics.gravity_m_s2 = gravity_of_slope(s0)


def gravity_of_slope(s0):
    """G (sin theta, -cos theta) with tan(theta) = S0: gravity for a channel drawn horizontal."""
    theta = math.atan(s0)
    return [G * math.sin(theta), -G * math.cos(theta)]


# what a scene misses when a section is given but its effect is not named
UNUSED_SECTION = {"outflow": "the channel has no outlet", "inflow": "no water enters"}
# keys that a scene file naming the effect must give: their defaults are placeholders, not a channel
# (outflow.x_m = 1e30 lies beyond every domain; the inflow's q = 1 m^2/s through 0.5 m is no one's river).
# A scene built in code (mpisph warmup: every effect, on the defaults) may leave them out.
REQUIRED_KEYS = {"inflow": ("discharge_m2s", "depth_m"), "outflow": ("x_m",)}


def _validate_effect_sections(data, effects, path):
    """Refuse an effect's section (effects.registry: [inflow], [outflow],
    [density_filter], ...) given in the TOML while the effect is not in
    ``effects``: nothing would read it."""
    for key in data:
        if key in EFFECT_SECTIONS and EFFECT_SECTIONS[key][1] not in effects:
            effect = EFFECT_SECTIONS[key][1]
            why = f" ({UNUSED_SECTION[key]})" if key in UNUSED_SECTION else ""
            raise SceneError(path, key, f"[{key}] is given but {effect!r} is not in effects, so nothing reads "
                                        f"it{why}: add {effect!r} to effects or remove [{key}]")


def _validate_file(scene, data, path):
    """What a scene *file* must also satisfy (load; not a scene built in
    code, which mpisph design, calibrate and warmup check themselves): the
    sections with no usable defaults given, and the bed's coefficient in its
    plausible range."""
    for effect, keys in REQUIRED_KEYS.items():
        if effect not in scene.effects:
            continue
        table = data.get(effect)
        if not isinstance(table, dict):
            raise SceneError(path, effect, f"{effect!r} is in effects but the scene has no [{effect}] section: "
                                           f"add [{effect}] with {', '.join(keys)} or remove {effect!r} "
                                           f"from effects")
        if effect == "inflow" and "discharge_series" in table:
            if "discharge_m2s" in table:
                raise SceneError(path, "inflow.discharge_series", "give inflow.discharge_m2s or "
                                                                  "inflow.discharge_series, not both: the "
                                                                  "hydrograph sets q at every time")
            keys = tuple(k for k in keys if k != "discharge_m2s")
        for k in keys:
            if k not in table:
                default = getattr(EFFECT_SECTIONS[effect][0](), k)
                raise SceneError(path, f"{effect}.{k}", f"must be given where {effect!r} is in effects (its "
                                                        f"default {default:g} is a placeholder)")
    if "x_m" in (data.get("outflow") or {}):
        _validate_outlet(scene, path, given=True)
    _validate_bed_coefficients(scene, path)


def _validate_bed_coefficients(scene, path):
    """walls.manning_n within MANNING_N_RANGE where the scene runs the
    Manning bed, walls.c_rough within C_ROUGH_RANGE where it runs E17."""
    w = scene.walls
    for effect, key, (lo, hi), unit in (("manning_friction", "manning_n", MANNING_N_RANGE, " s/m^(1/3)"),
                                        ("friction", "c_rough", C_ROUGH_RANGE, "")):
        v = getattr(w, key)
        if effect in scene.effects and not lo <= v <= hi:
            raise SceneError(path, f"walls.{key}", f"must lie in [{lo:g}, {hi:g}]{unit} where {effect!r} is in "
                                                   f"effects (got {v:g}; see mpisph.scene."
                                                   f"{'MANNING_N_RANGE' if key == 'manning_n' else 'C_ROUGH_RANGE'})")


def validate(scene: Scene, path):
    """Physical and logical checks that the types alone do not catch: the
    effects, every key's declared bounds, then the checks across keys."""
    effects = scene.effects
    _validate_effects(effects, path)
    # every key's declared bounds (bounded); an effect's section only where the scene names the effect
    for section in CORE_SECTIONS:
        check_bounds(getattr(scene, section), path, section)
    for section, (_, effect) in EFFECT_SECTIONS.items():
        if effect in effects:
            check_bounds(getattr(scene, section), path, section)
    _validate_walls(scene, path)
    _validate_domain(scene, path)
    _validate_bed(scene, path)
    _validate_outlet(scene, path)
    for e in effects:
        EFFECTS[e].check(scene, path)       # each effect's checks across keys (effects.base.Effect.check)
    _validate_time_and_output(scene, path)


def _validate_effects(effects, path):
    """Known effects, each once, each with the effects it requires."""
    if not effects:
        raise SceneError(path, "effects", f"must list at least one effect; known: {', '.join(EFFECTS)}")
    for e in effects:
        if not isinstance(e, str) or e not in EFFECTS:
            raise SceneError(path, "effects", f"unknown effect {e!r}; {did_you_mean(e, EFFECTS)}"
                                              f"known: {', '.join(EFFECTS)}")
    if len(set(effects)) != len(effects):
        raise SceneError(path, "effects", "lists an effect twice")
    for e in effects:
        for need, why in EFFECTS[e].requires.items():
            if need not in effects:
                raise SceneError(path, "effects", f"{e!r} {why}: add {need!r}")
    computed = {f for e in effects for f in EFFECTS[e].computes}
    for e in effects:
        for field in EFFECTS[e].uses:
            if field not in computed:
                by = [name for name, cls in EFFECTS.items() if field in cls.computes]
                raise SceneError(path, "effects", f"{e!r} reads the particle field {field!r}, which no effect of "
                                                  f"the scene computes: add {' or '.join(map(repr, by))}")


def _validate_walls(scene, path):
    """The kernel, the wall particles' spacing and E6's exponents, the segments, the friction count."""
    p, w = scene.particles, scene.walls
    if p.kernel not in KERNEL_NAMES:
        raise SceneError(path, "particles.kernel", f"unknown kernel {p.kernel!r}; allowed: {', '.join(KERNEL_NAMES)}")
    if p.pair_float not in PAIR_FLOATS:
        raise SceneError(path, "particles.pair_float", f"unknown {p.pair_float!r}; allowed: {', '.join(PAIR_FLOATS)}")
    if p.pair_float == "float32" and not {"pressure", "artificial_viscosity"} <= set(scene.effects):
        raise SceneError(path, "particles.pair_float", "\"float32\" is the fused pressure + viscosity loop's: "
                                                       "it needs both \"pressure\" and \"artificial_viscosity\" "
                                                       "in effects (or use \"float64\")")
    if not (w.dxc_m >= 0.05 * p.dx_m and w.dxc_m < p.dx_m):
        raise SceneError(path, "walls.dxc_m", f"must satisfy 0.05 dx <= dxc_m < dx with particles.dx_m = {p.dx_m} "
                                              f"(the paper's 0.04 m for 0.1 m; got {w.dxc_m})")
    if not w.p1 > w.p2 > 0:
        raise SceneError(path, "walls.p1", f"need p1 > p2 > 0 (got p1 = {w.p1}, p2 = {w.p2})")
    for i, s in enumerate(w.segments):
        seg = number_list(path, f"walls.segments[{i}]", s, 4)
        if seg[0] == seg[2] and seg[1] == seg[3]:
            raise SceneError(path, f"walls.segments[{i}]", "has zero length")
        w.segments[i] = seg
    n_wall = sum(math.hypot(s[2] - s[0], s[3] - s[1]) for s in w.segments) / w.dxc_m
    if n_wall > 1e8:
        raise SceneError(path, "walls.segments", f"{n_wall:.3g} wall particles at dxc = {w.dxc_m} m (more than 1e8): "
                                                 f"the walls are too long for this dxc")
    if w.friction_count not in FRICTION_COUNTS:
        raise SceneError(path, "walls.friction_count",
                         f"unknown {w.friction_count!r}; allowed: {', '.join(FRICTION_COUNTS)}")


def _validate_domain(scene, path):
    """The box, gravity, and the fluid blocks inside it."""
    p, d, ph = scene.particles, scene.domain, scene.physics
    if not d.x_max_m > d.x_min_m:
        raise SceneError(path, "domain.x_max_m", f"must be > domain.x_min_m (got {d.x_max_m} <= {d.x_min_m})")
    if not d.y_max_m > d.y_min_m:
        raise SceneError(path, "domain.y_max_m", f"must be > domain.y_min_m (got {d.y_max_m} <= {d.y_min_m})")
    ph.gravity_m_s2 = number_list(path, "physics.gravity_m_s2", ph.gravity_m_s2, 2)
    n_est = sum(max(0.0, b.x_max_m - b.x_min_m) * max(0.0, b.y_max_m - b.y_min_m) for b in scene.fluid) / p.dx_m ** 2
    if n_est > 1e9:
        raise SceneError(path, "particles.dx_m", f"dx = {p.dx_m} m gives about {n_est:.3g} fluid particles "
                                                 f"(more than 1e9): coarsen particles.dx_m")
    if not scene.fluid and "inflow" not in scene.effects:
        raise SceneError(path, "fluid", "no [[fluid]] block and no inflow: there is no water to simulate")
    for i, b in enumerate(scene.fluid):
        if not (b.x_max_m > b.x_min_m and b.y_max_m > b.y_min_m):
            raise SceneError(path, f"fluid[{i}]", "needs x_max_m > x_min_m and y_max_m > y_min_m")
        if b.y_max_m > d.y_max_m:
            raise SceneError(path, f"fluid[{i}].y_max_m", f"the block's surface y = {b.y_max_m:g} m lies above "
                                                         f"domain.y_max_m = {d.y_max_m:g}: raise domain.y_max_m "
                                                         f"above it or lower fluid[{i}].y_max_m")
        if not (d.x_min_m <= b.x_min_m and b.x_max_m <= d.x_max_m and d.y_min_m <= b.y_min_m and b.y_max_m <= d.y_max_m):
            raise SceneError(path, f"fluid[{i}]", "must lie inside the [domain] box")
    if "inflow" in scene.effects:
        c = scene.inflow
        top = c.bed_y_m + c.depth_m
        if top > d.y_max_m:
            raise SceneError(path, "inflow.depth_m", f"the inflow's surface inflow.bed_y_m + inflow.depth_m = "
                                                     f"{c.bed_y_m:g} + {c.depth_m:g} = {top:g} m lies above "
                                                     f"domain.y_max_m = {d.y_max_m:g}: raise domain.y_max_m above "
                                                     f"it or lower inflow.depth_m")


OUTLET_UNSET = OutflowParams().x_m   # outflow.x_m's default (beyond every domain): a scene built in code may keep it


def _validate_outlet(scene, path, given=False):
    """The outlet, outflow.x_m, inside the domain's x range and not past
    the downstream end of the walls (walls.segments): water must reach it
    over a bed.  Its default (OUTLET_UNSET) passes unless ``given`` (a scene
    file sets it: load)."""
    if "outflow" not in scene.effects:
        return
    d, x = scene.domain, scene.outflow.x_m
    if x == OUTLET_UNSET and not given:
        return
    if not d.x_min_m <= x <= d.x_max_m:
        raise SceneError(path, "outflow.x_m", f"must lie in the domain's x range [domain.x_min_m, domain.x_max_m] "
                                              f"= [{d.x_min_m:g}, {d.x_max_m:g}] (got {x:g})")
    if scene.walls.segments:
        end = max(max(s[0], s[2]) for s in scene.walls.segments)
        if x > end:
            raise SceneError(path, "outflow.x_m", f"lies past the end of the bed: walls.segments reach "
                                                  f"x = {end:g} m (got {x:g}); move the outlet upstream or "
                                                  f"extend the segments")



def _validate_time_and_output(scene, path):
    """The profile stations, the time-step floor against the Courant step, the samplers and the output."""
    t = scene.time
    pr = scene.profiles
    if pr.interval_s > 0:
        if not pr.dx_m > 0:
            raise SceneError(path, "profiles.dx_m", f"must be > 0 (got {pr.dx_m})")
        if not pr.x_end_m > pr.x_start_m:
            raise SceneError(path, "profiles.x_end_m", f"must be > profiles.x_start_m (got {pr.x_end_m})")
        pr.vertical_x_m = [float(v) for v in number_list(path, "profiles.vertical_x_m", pr.vertical_x_m,
                                                          len(pr.vertical_x_m))]
        d = scene.domain
        for key, values in (("x_start_m", [pr.x_start_m]), ("x_end_m", [pr.x_end_m]),
                            ("vertical_x_m", pr.vertical_x_m)):
            for v in values:
                if not d.x_min_m <= v <= d.x_max_m:
                    raise SceneError(path, f"profiles.{key}", f"must lie in the domain's x range [domain.x_min_m, "
                                                              f"domain.x_max_m] = [{d.x_min_m:g}, {d.x_max_m:g}] "
                                                              f"(got {v:g})")
    if t.integrator not in INTEGRATOR_NAMES:
        raise SceneError(path, "time.integrator", f"unknown {t.integrator!r}; allowed: {', '.join(INTEGRATOR_NAMES)}")
    if not 0 < t.dt_min_s < t.dt_max_s:
        raise SceneError(path, "time.dt_min_s", f"must be > 0 and below time.dt_max_s = {t.dt_max_s} (got {t.dt_min_s})")
    # the Courant step at the scene's sound speed and expected speed
    dt0 = t.cfl * scene.h / (scene.c_s + scene.physics.max_speed_m_s)
    if not dt0 >= t.dt_min_s:          # also a step of 0 (c_s + max speed overflowing to inf)
        steps = f"{t.end_s / dt0:.3g}" if dt0 > 0 else "endless"
        raise SceneError(path, "time.dt_min_s",
                         f"the time step would be {dt0:.3g} s (cfl h / (c_s + max speed) with h = {scene.h:.3g} m, "
                         f"c_s = {scene.c_s:.3g} m/s), below the floor {t.dt_min_s:.3g} s: the run would take "
                         f"{steps} steps; coarsen particles.dx_m, lower physics.max_speed_m_s or "
                         f"sound_speed_factor, or lower time.dt_min_s if this is meant")
    dt = min(t.dt_max_s, dt0)
    if not t.end_s / dt <= 1e15:
        raise SceneError(path, "time.end_s", f"the run would take {t.end_s / dt:.3g} steps of {dt:.3g} s (more "
                                             f"than 1e15): lower time.end_s")
    _validate_samplers(scene, path)
    o = scene.output
    allowed_fields = ("x", "y", "vx", "vy", "rho", "p", "mass", "id")
    for fname in o.fields:
        if fname not in allowed_fields:
            raise SceneError(path, "output.fields", f"unknown field {fname!r}; allowed: {', '.join(allowed_fields)}")
    if not o.folder:
        raise SceneError(path, "output.folder", "must not be empty")


NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


def _validate_samplers(scene, path):
    """[[probes]] and [[gauges]]: names unique and usable as HDF5 groups,
    points inside the domain, positive intervals; a gauge's y range defaults
    to the domain's."""
    d = scene.domain
    seen = set()
    for key in ("probes", "gauges"):
        for i, s in enumerate(getattr(scene, key)):
            where = f"{key}[{i}]"
            if not s.name or not set(s.name) <= NAME_CHARS:
                raise SceneError(path, f"{where}.name", f"must be a non-empty name of letters, digits, _ and - (got {s.name!r})")
            if (key, s.name) in seen:
                raise SceneError(path, f"{where}.name", f"{s.name!r} names two {key}")
            seen.add((key, s.name))
            if not s.interval_s > 0:
                raise SceneError(path, f"{where}.interval_s", f"must be > 0 (got {s.interval_s})")
            if not d.x_min_m <= s.x_m <= d.x_max_m:
                raise SceneError(path, f"{where}.x_m", f"must lie in the domain's x range [{d.x_min_m}, {d.x_max_m}] (got {s.x_m})")
            if key == "probes" and not d.y_min_m <= s.y_m <= d.y_max_m:
                raise SceneError(path, f"{where}.y_m", f"must lie in the domain's y range [{d.y_min_m}, {d.y_max_m}] (got {s.y_m})")
            if key == "gauges":
                s.y_min_m = d.y_min_m if math.isnan(s.y_min_m) else s.y_min_m
                s.y_max_m = d.y_max_m if math.isnan(s.y_max_m) else s.y_max_m
                if not d.y_min_m <= s.y_min_m < s.y_max_m <= d.y_max_m:
                    raise SceneError(path, f"{where}.y_max_m", f"need domain.y_min_m <= y_min_m < y_max_m <= domain.y_max_m "
                                                               f"(got {s.y_min_m}, {s.y_max_m}; domain {d.y_min_m}, {d.y_max_m})")


def _validate_bed(scene, path):
    """The friction walls: one model at a time, the Manning bed's n and its bed."""
    effects, w = scene.effects, scene.walls
    if "friction" in effects and "manning_friction" in effects:
        raise SceneError(path, "effects", "names both 'friction' (the paper's E17, walls.c_rough) and "
                                          "'manning_friction' (walls.manning_n): choose one bed model")
    if "manning_friction" not in effects:
        return
    from .effects.manning import UP_FACING, bed_segments
    if len(bed_segments(w.segments)) == 0:
        raise SceneError(path, "walls.segments", f"'manning_friction' needs a bed: a segment whose fluid side "
                                                 f"faces up (unit normal y >= {UP_FACING}, the segment running "
                                                 f"in +x with the fluid above it)")
