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
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path


class SceneError(Exception):
    """A scene file that cannot be used: names the file, the key and what is allowed."""

    def __init__(self, path, key, message):
        self.path, self.key, self.message = str(path), key, message
        where = f"{self.path}: key '{key}'" if key else self.path
        super().__init__(f"{where}: {message}")


H_OVER_DX_RANGE = (0.8, 2.5)


def sound_speed_of(data):
    """c_s of a scene kept as a dict (the ``scene_json`` of mpisph's files):
    the rule of Scene.c_s, sound_speed_factor x max_speed_m_s; KeyError if
    the dict lacks either."""
    ph = data["physics"]
    return ph["sound_speed_factor"] * ph["max_speed_m_s"]


def bounded(default, lo=None, hi=None, *, open_lo=False, open_hi=False, note=""):
    """A key whose value must lie in [lo, hi] (None: unbounded on that side;
    open_lo / open_hi exclude the end), checked by validate's one loop
    (check_bounds); ``note`` is added to the message."""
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
    rho0_kg_m3: float = bounded(1000.0, 0, open_lo=True)  # reference density of E3


@dataclass
class Physics:
    gravity_m_s2: list = field(default_factory=lambda: [0.0, -9.81])  # gravity vector (x along the channel, y up)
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
class Inflow:
    discharge_m2s: float = bounded(1.0, 0, open_lo=True)  # inflow: unit discharge q (m^2/s per metre of width)
    depth_m: float = bounded(0.5, 0, open_lo=True)  # inflow: depth of the injected layers (rounded to whole dx)
    x_m: float = 0.0                # inflow: x of the inlet (new layers start here)
    bed_y_m: float = 0.0            # inflow: y of the bed wall at the inlet
    controlled_zone_dx: float = bounded(10.0, 0)  # inflow: length of the controlled-velocity zone in dx (0: inlet buffer only)
    row_speeds_m_s: list = field(default_factory=list)  # inflow: a velocity profile, one speed per row from the bed up, scaled to carry the discharge ([]: uniform)


@dataclass
class Profiles:
    interval_s: float = bounded(0.0, 0)  # simulated time between profile records (0: no profiles.h5)
    dx_m: float = 0.5               # station spacing along the axis
    x_start_m: float = 0.0          # first station's upstream edge
    x_end_m: float = 1.0            # last station's downstream edge
    bed_y_m: float = 0.0            # y of the bed (depths and vertical profiles are measured from it)
    vertical_x_m: list = field(default_factory=list)  # stations with vertical velocity profiles


@dataclass
class DensityFilterParams:
    k_std: float = bounded(2.0, 0, open_lo=True)  # density_filter: reset densities outside cell mean +- k_std * std
    period_steps: int = bounded(20, 1)  # density_filter: run every this many steps


@dataclass
class HydrostaticReinitParams:
    period_steps: int = bounded(200, 1)  # hydrostatic_reinit: run every this many steps
    gap_over_dx: float = bounded(2.0, 0, open_lo=True)  # hydrostatic_reinit: a vertical gap > this * dx ends the connected water
    level_weight: float = bounded(0.1, 0, 1, note=", 0 meaning the literal surface")  # hydrostatic_reinit: eta = top + dx/2 + delta, delta averaged with this weight per reset (0: literal, drifts)


@dataclass
class Outflow:
    x_m: float = 1.0e30             # outflow: particles at x >= x_m leave the channel
    buffer_m: float = bounded(0.0, 0, note=", 0 meaning none")  # outflow: particles in [x_m - buffer_m, x_m) glide along the bed at the mean speed of the water just upstream, keeping their density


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
class Scene:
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
    inflow: Inflow = field(default_factory=Inflow)
    outflow: Outflow = field(default_factory=Outflow)
    profiles: Profiles = field(default_factory=Profiles)
    density_filter: DensityFilterParams = field(default_factory=DensityFilterParams)
    hydrostatic_reinit: HydrostaticReinitParams = field(default_factory=HydrostaticReinitParams)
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


SECTIONS = {"domain": Domain, "particles": Particles, "physics": Physics,
            "walls": Walls, "time": Time, "output": Output, "inflow": Inflow, "outflow": Outflow,
            "profiles": Profiles, "density_filter": DensityFilterParams,
            "hydrostatic_reinit": HydrostaticReinitParams, "checkpoint": Checkpoint,
            "guard": Guard}
TOP_KEYS = {"name": str, "description": str, "effects": list, "fluid": list, "probes": list, "gauges": list}
ARRAYS = {"fluid": FluidBlock, "probes": Probe, "gauges": Gauge}     # arrays of tables [[fluid]], ...
KERNEL_NAMES = ("gaussian", "wendland_c2")
FRICTION_COUNTS = ("particle", "pair")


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
            raise SceneError(path, f"{name}.{key}", f"unknown key; allowed in [{name}]: {', '.join(allowed)}")
        setattr(obj, key, _typed(path, f"{name}.{key}", value, getattr(obj, key)))
    return obj


def _number_list(path, key, value, length):
    if (not isinstance(value, list) or len(value) != length
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise SceneError(path, key, f"must be a list of {length} finite numbers (got {value!r})")
    return [float(v) for v in value]


def with_settings(text, settings, who="mpisph"):
    """Scene text with ``section.key=value`` settings applied (each value read
    as TOML), its comment lines kept and the settings noted after them: a
    variant of a scene, for experiments (scripts/table1.py --set)."""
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
    """Read and validate a scene file; raise :class:`SceneError` on bad input."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SceneError(path, None, f"cannot read the scene file ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(path, None, f"malformed TOML: {exc}") from None
    return from_dict(data, path)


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
            raise SceneError(path, key, f"unknown key; allowed at top level: {', '.join(allowed)}")
    validate(scene, path)
    return scene


def validate(scene: Scene, path):
    """Physical and logical checks that the types alone do not catch: the
    effects, every key's declared bounds, then the checks across keys."""
    effects = scene.effects
    _validate_effects(effects, path)
    # every key's declared bounds (bounded); [inflow] only where the scene feeds one
    for section in SECTIONS:
        if section != "inflow" or "inflow" in effects:
            check_bounds(getattr(scene, section), path, section)
    _validate_walls(scene, path)
    _validate_domain(scene, path)
    _validate_bed(scene, path)
    if "inflow" in effects:
        _validate_inflow(scene, path)
    _validate_time_and_output(scene, path)


def _validate_effects(effects, path):
    """Known effects, each once, each with the effects it requires."""
    from .effects import EFFECTS
    if not effects:
        raise SceneError(path, "effects", f"must list at least one effect; known: {', '.join(EFFECTS)}")
    for e in effects:
        if not isinstance(e, str) or e not in EFFECTS:
            raise SceneError(path, "effects", f"unknown effect {e!r}; known: {', '.join(EFFECTS)}")
    if len(set(effects)) != len(effects):
        raise SceneError(path, "effects", "lists an effect twice")
    for e in effects:
        for need, why in EFFECTS[e].requires.items():
            if need not in effects:
                raise SceneError(path, "effects", f"{e!r} {why}: add {need!r}")


def _validate_walls(scene, path):
    """The kernel, the wall particles' spacing and E6's exponents, the segments, the friction count."""
    p, w = scene.particles, scene.walls
    if p.kernel not in KERNEL_NAMES:
        raise SceneError(path, "particles.kernel", f"unknown kernel {p.kernel!r}; allowed: {', '.join(KERNEL_NAMES)}")
    if not (w.dxc_m >= 0.05 * p.dx_m and w.dxc_m < p.dx_m):
        raise SceneError(path, "walls.dxc_m", f"must satisfy 0.05 dx <= dxc_m < dx with particles.dx_m = {p.dx_m} "
                                              f"(the paper's 0.04 m for 0.1 m; got {w.dxc_m})")
    if not w.p1 > w.p2 > 0:
        raise SceneError(path, "walls.p1", f"need p1 > p2 > 0 (got p1 = {w.p1}, p2 = {w.p2})")
    for i, s in enumerate(w.segments):
        seg = _number_list(path, f"walls.segments[{i}]", s, 4)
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
    ph.gravity_m_s2 = _number_list(path, "physics.gravity_m_s2", ph.gravity_m_s2, 2)
    n_est = sum(max(0.0, b.x_max_m - b.x_min_m) * max(0.0, b.y_max_m - b.y_min_m) for b in scene.fluid) / p.dx_m ** 2
    if n_est > 1e9:
        raise SceneError(path, "particles.dx_m", f"dx = {p.dx_m} m gives about {n_est:.3g} fluid particles "
                                                 f"(more than 1e9): coarsen particles.dx_m")
    if not scene.fluid and "inflow" not in scene.effects:
        raise SceneError(path, "fluid", "no [[fluid]] block and no inflow: there is no water to simulate")
    for i, b in enumerate(scene.fluid):
        if not (b.x_max_m > b.x_min_m and b.y_max_m > b.y_min_m):
            raise SceneError(path, f"fluid[{i}]", "needs x_max_m > x_min_m and y_max_m > y_min_m")
        if not (d.x_min_m <= b.x_min_m and b.x_max_m <= d.x_max_m and d.y_min_m <= b.y_min_m and b.y_max_m <= d.y_max_m):
            raise SceneError(path, f"fluid[{i}]", "must lie inside the [domain] box")


def _validate_inflow(scene, path):
    """The inlet's depth and profile, its place, and the speed it needs against physics.max_speed_m_s."""
    p, d, c = scene.particles, scene.domain, scene.inflow
    if c.depth_m < 0.5 * p.dx_m:
        raise SceneError(path, "inflow.depth_m", f"must be at least dx/2 = {p.dx_m / 2} (got {c.depth_m})")
    rows = max(1, int(round(c.depth_m / p.dx_m)))
    if c.row_speeds_m_s:
        speeds = _number_list(path, "inflow.row_speeds_m_s", c.row_speeds_m_s, rows)
        if not all(v > 0 for v in speeds):
            raise SceneError(path, "inflow.row_speeds_m_s", f"every speed must be > 0 (got {c.row_speeds_m_s})")
        c.row_speeds_m_s = speeds
    if not d.x_min_m <= c.x_m < d.x_max_m:
        raise SceneError(path, "inflow.x_m", f"must lie in the [domain] box [{d.x_min_m}, {d.x_max_m})")
    if d.periodic_x:
        raise SceneError(path, "effects", "inflow needs a non-periodic domain (domain.periodic_x = false)")
    # what the inlet can deliver: rows of round(depth/dx) particles carrying q
    layers = rows
    shape = c.row_speeds_m_s or [1.0]
    u = c.discharge_m2s / (layers * p.dx_m) * max(shape) / (sum(shape) / len(shape))
    if u > scene.physics.max_speed_m_s:
        raise SceneError(path, "inflow.discharge_m2s",
                         f"q = {c.discharge_m2s} m^2/s through {layers} layers of dx = {p.dx_m} m "
                         f"(inflow.depth_m = {c.depth_m}) needs an inflow velocity of {u:.3g} m/s, above "
                         f"physics.max_speed_m_s = {scene.physics.max_speed_m_s} (which sets the sound speed); "
                         f"raise physics.max_speed_m_s to at least {u:.3g} or inflow.depth_m to at least "
                         f"{c.discharge_m2s / scene.physics.max_speed_m_s:.3g} m")
    full = (min(scene.outflow.x_m, d.x_max_m) - c.x_m) * c.depth_m / p.dx_m ** 2
    if not full <= 1e9:
        raise SceneError(path, "inflow.depth_m", f"the channel full at the inflow depth holds {full:.3g} particles "
                                                 f"(more than 1e9): shorten the channel or coarsen particles.dx_m")
    if "outflow" in scene.effects and not scene.outflow.x_m > c.x_m:
        raise SceneError(path, "outflow.x_m", f"must lie downstream of inflow.x_m = {c.x_m} (got {scene.outflow.x_m})")
    if "outflow" in scene.effects and not scene.outflow.x_m - scene.outflow.buffer_m > c.x_m:
        raise SceneError(path, "outflow.buffer_m", f"the buffer [outflow.x_m - buffer_m, outflow.x_m) must lie "
                                                   f"downstream of inflow.x_m = {c.x_m} (got buffer_m = "
                                                   f"{scene.outflow.buffer_m} with x_m = {scene.outflow.x_m})")


def _validate_time_and_output(scene, path):
    """The profile stations, the time-step floor against the Courant step, the samplers and the output."""
    t = scene.time
    pr = scene.profiles
    if pr.interval_s > 0:
        if not pr.dx_m > 0:
            raise SceneError(path, "profiles.dx_m", f"must be > 0 (got {pr.dx_m})")
        if not pr.x_end_m > pr.x_start_m:
            raise SceneError(path, "profiles.x_end_m", f"must be > profiles.x_start_m (got {pr.x_end_m})")
        pr.vertical_x_m = [float(v) for v in _number_list(path, "profiles.vertical_x_m", pr.vertical_x_m,
                                                          len(pr.vertical_x_m))]
    if not 0 < t.dt_min_s < t.dt_max_s:
        raise SceneError(path, "time.dt_min_s", f"must be > 0 and below time.dt_max_s = {t.dt_max_s} (got {t.dt_min_s})")
    # the Courant step at the scene's sound speed and expected speed
    dt0 = t.cfl * scene.h / (scene.c_s + scene.physics.max_speed_m_s)
    dt = min(t.dt_max_s, dt0)
    if not t.end_s / dt <= 1e15:
        raise SceneError(path, "time.end_s", f"the run would take {t.end_s / dt:.3g} steps of {dt:.3g} s (more "
                                             f"than 1e15): lower time.end_s")
    if dt0 < t.dt_min_s:
        raise SceneError(path, "time.dt_min_s",
                         f"the time step would be {dt0:.3g} s (cfl h / (c_s + max speed) with h = {scene.h:.3g} m, "
                         f"c_s = {scene.c_s:.3g} m/s), below the floor {t.dt_min_s:.3g} s: the run would take "
                         f"{t.end_s / dt0:.3g} steps; coarsen particles.dx_m, lower physics.max_speed_m_s or "
                         f"sound_speed_factor, or lower time.dt_min_s if this is meant")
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
