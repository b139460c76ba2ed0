"""The Manning bed (mpisph.effects.manning, kernels.bed): its geometry, its
stress per unit length of bed against E8, and that the stress does not
depend on how many particles sit in the band."""
import math

import numpy as np
import pytest

from mpisph.effects.manning import bed_segments
from mpisph.kernels import bed as kbed
from mpisph.kernels import grid as kgrid
from mpisph.scene import SceneError, from_dict

G = 9.81


def test_bed_distance_and_tangent_segments_and_periodic_wrap():
    seg = np.array([[0.0, 0.0, 10.0, 0.0], [10.0, 0.0, 20.0, 1.0]])
    x = np.array([5.0, 15.0, -0.3, 25.0, 10.0])
    y = np.array([0.3, 2.0, 0.4, 0.5, 0.0])
    d, tx, ty = np.zeros(5), np.zeros(5), np.zeros(5)
    kbed.bed_distance(5, x, y, seg, 0.0, 0.0, d, tx, ty)
    c = 10.0 / math.sqrt(101.0)          # the slope's cosine: the line y = (x - 10) / 10
    # above the first segment; above the slope; beyond the ends: to the ends
    assert d[0] == pytest.approx(0.3) and (tx[0], ty[0]) == (1.0, 0.0)
    assert d[1] == pytest.approx(1.5 * c) and (tx[1], ty[1]) == (pytest.approx(c), pytest.approx(0.1 * c))
    assert d[2] == pytest.approx(math.hypot(0.3, 0.4))
    assert d[3] == pytest.approx(math.hypot(5.0, 0.5))
    assert d[4] == 0.0
    # periodic over [0, 20): x = -0.3 is x = 19.7 (above the slope), x = 25 is x = 5
    kbed.bed_distance(5, x, y, seg, 0.0, 20.0, d, tx, ty)
    assert d[2] == pytest.approx(0.57 * c)
    assert d[3] == pytest.approx(0.5)


def test_bed_segments_are_the_up_facing_ones():
    segs = [[0, 0, 10, 0], [10, 0, 10, 2], [10, 2, 0, 2], [0, 0, 1, 1.5]]   # bed, wall, lid, a 56 degree ramp
    assert bed_segments(segs).tolist() == [[0, 0, 10, 0], [0, 0, 1, 1.5]]


def strip_fixture(depth, dx, u, band_rows, h_over_dx=1.5, length=6.0, extra_band=0, seed=0):
    """A periodic lattice column of ``depth`` over a bed at y = 0, ``band_rows``
    of its rows in the band (within dx of the bed), with ``extra_band`` more
    band particles at random x; the owned particles first, then their
    periodic images within 3.3 h of the ends (the halo), all binned in a
    grid of cells of 0.5 * 3.3 h, as the step's lists' grid."""
    rng = np.random.default_rng(seed)
    h = h_over_dx * dx
    nxl = int(round(length / dx))
    rows = int(round(depth / dx))
    levels = np.concatenate([(np.arange(band_rows) + 0.5) / band_rows, np.arange(rows - band_rows) + 1.5]) * dx
    xs, ys = np.meshgrid((np.arange(nxl) + 0.5) * dx, levels, indexing="ij")
    x, y = xs.ravel(), ys.ravel()
    if extra_band:
        x = np.concatenate([x, rng.uniform(0, length, extra_band)])
        y = np.concatenate([y, rng.uniform(0.3, 0.9, extra_band) * dx])
    owned = len(x)
    width = 3.3 * h
    left, right = x > length - width, x < width
    x = np.concatenate([x, x[left] - length, x[right] + length])
    y = np.concatenate([y, y[left], y[right]])
    n = len(x)
    rho = np.full(n, 1000.0)
    s = dict(x=x, y=y, vx=np.full(n, u), vy=np.zeros(n), rho=rho, mass=rho * dx * dx, h=h, dx=dx, owned=owned,
             length=length, n=n)
    cs = 0.5 * width
    nx, ny = int(math.ceil((length + 2 * width) / cs)) + 4, int(math.ceil((depth + dx) / cs)) + 1
    s["order"], s["cell_start"] = np.zeros(n, np.int64), np.zeros(nx * ny + 1, np.int64)
    ids = np.concatenate([np.arange(owned), np.flatnonzero(left), np.flatnonzero(right)]).astype(np.int64)
    kgrid.bin_particles(x, y, ids, n, 0.0, 0.0, 1.0 / cs, -3, nx, ny, s["cell_start"], s["order"])
    s["dist"], s["tx"], s["ty"] = np.zeros(n), np.zeros(n), np.zeros(n)
    kbed.bed_distance(n, x, y, np.array([[0.0, 0.0, length, 0.0]]), 0.0, length, s["dist"], s["tx"], s["ty"])
    return s


def run_bed(s, n_manning, band, delta=None, min_depth=1e-3, x0=-1.0):
    """The Manning bed's passes with stations every ``delta`` (default dx)
    from x = x0; returns (ax, ay, fx, fy, count, lost)."""
    n, delta = s["n"], delta or s["dx"]
    ax, ay = np.zeros(n), np.zeros(n)
    k0 = int(round(x0 / delta))
    ns = int((s["length"] + 2.0 - x0) / delta) + 2
    sums = [np.zeros(ns) for _ in range(5)]
    accel, lost = np.zeros(ns), np.zeros(ns, np.int64)
    layer = 1.5 * s["h"]                                  # half the Gaussian's support, as the effect's
    top, occupied = np.zeros(ns, np.int64), np.zeros((ns, int(10.0 / layer) + 2), np.uint8)
    kbed.station_tops(n, s["order"], s["x"], s["dist"], 0.0, k0, 1.0 / delta, layer, occupied, top)
    kbed.deposit(n, s["order"], s["x"], s["dist"], top, layer, s["mass"] / s["rho"], s["mass"], s["vx"], s["vy"],
                 s["tx"], s["ty"], band, 0.0, k0, 1.0 / delta, *sums)
    kbed.station_forces(*sums, delta, G * n_manning ** 2, min_depth, accel, lost)
    fx, fy, count = kbed.band_forces(s["owned"], s["x"], s["mass"], s["dist"], band, s["tx"], s["ty"], 0.0, k0,
                                     1.0 / delta, accel, ax, ay)
    return ax, ay, fx, fy, count, int(lost.sum())


@pytest.mark.parametrize("band_rows", [1, 2])
def test_bed_force_per_length_is_e8(band_rows):
    """The band's force per metre of bed is rho g n^2 U^2 / H^(1/3) (E8 as a
    stress) to rounding (1e-12), with one or two rows in the band: the stress
    does not follow the band's count; and it acts on the band only.  (On a
    lattice of spacing D the stations' linear weights sum to one exactly.)"""
    depth, dx, u, n_m = 1.0, 0.1, 3.0, 0.02
    s = strip_fixture(depth, dx, u, band_rows)
    ax, ay, fx, fy, count, lost = run_bed(s, n_m, dx)
    band = s["dist"][:s["owned"]] < dx
    assert band.sum() == 60 * band_rows == count and lost == 0
    tau = 1000.0 * G * n_m ** 2 * u * u / depth ** (1.0 / 3.0)
    assert fx / s["length"] == pytest.approx(-tau, rel=1e-12)
    assert fy == 0.0 and np.all(ay == 0.0)
    assert np.all(ax[:s["owned"]][~band] == 0.0)
    # every band particle of the uniform column gets the same acceleration
    assert np.ptp(ax[:s["owned"]][band]) <= 1e-12 * abs(ax[:s["owned"]][band][0])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_bed_force_does_not_depend_on_how_many_particles_pack_the_band(seed):
    """Forty more band particles at random x over 6 m (the band's count up by
    two thirds): the force per metre of bed is the stress of the (deeper)
    column to 0.2 %, where E17 would scale it by the count."""
    depth, dx, u, n_m = 1.0, 0.1, 3.0, 0.02
    s = strip_fixture(depth, dx, u, 1, extra_band=40, seed=seed)
    _, _, fx, _, count, lost = run_bed(s, n_m, dx)
    assert count == 100 and lost == 0
    deeper = depth + 40 * dx * dx / 6.0
    tau = 1000.0 * G * n_m ** 2 * u * u / deeper ** (1.0 / 3.0)
    assert abs(fx / s["length"] / -tau - 1) < 0.002


def test_bed_force_opposes_the_depth_mean_velocity_and_vanishes_at_rest():
    s = strip_fixture(0.6, 0.1, -2.0, 1)
    ax = run_bed(s, 0.02, 0.1)[0][:s["owned"]]
    band = s["dist"][:s["owned"]] < 0.1
    assert np.all(ax[band] > 0)
    s = strip_fixture(0.6, 0.1, 0.0, 1)
    ax = run_bed(s, 0.02, 0.1)[0]
    assert np.all(ax == 0.0)


def cloud_fixture(x, y, vx, vy, mass, dx, segments, rho=1000.0):
    """Any particles over non-periodic bed ``segments``, all owned, binned in a
    grid of cells of 2 dx (for the sums only their order matters)."""
    n = len(x)
    cs = 2.0 * dx
    nx, ny = int(math.ceil((x.max() + 2.0) / cs)) + 4, int(math.ceil((y.max() + 1.0) / cs)) + 1
    s = dict(x=x, y=y, vx=vx, vy=vy, rho=np.full(n, rho), mass=mass, dx=dx, h=1.5 * dx, owned=n, n=n,
             length=float(x.max()) + 1.0, order=np.zeros(n, np.int64), cell_start=np.zeros(nx * ny + 1, np.int64))
    kgrid.bin_particles(x, y, np.arange(n, dtype=np.int64), n, 0.0, 0.0, 1.0 / cs, -3, nx, ny, s["cell_start"],
                        s["order"])
    s["dist"], s["tx"], s["ty"] = np.zeros(n), np.zeros(n), np.zeros(n)
    kbed.bed_distance(n, x, y, np.array(segments, float), 0.0, 0.0, s["dist"], s["tx"], s["ty"])
    return s


def inclined_lattice(theta_deg, depth=1.0, dx=0.05, u=3.0, length=12.0):
    """A lattice of ``depth`` (normal to the bed) over a bed falling at theta
    from (0, y0) for ``length`` m of bed, moving at u along it; with its bed
    coordinate s of every particle."""
    th = math.radians(theta_deg)
    cos, sin = math.cos(th), math.sin(th)
    y0 = length * sin + 1.0
    ss, nn = np.meshgrid((np.arange(int(round(length / dx))) + 0.5) * dx,
                         (np.arange(int(round(depth / dx))) + 0.5) * dx, indexing="ij")
    ss, nn = ss.ravel(), nn.ravel()
    x, y = ss * cos + nn * sin, y0 - ss * sin + nn * cos
    n = len(x)
    s = cloud_fixture(x, y, np.full(n, u * cos), np.full(n, -u * sin), np.full(n, 1000.0 * dx * dx), dx,
                      [[0.0, y0, length * cos, y0 - length * sin]])
    s["s"] = ss
    return s


@pytest.mark.parametrize("theta", [0.0, 30.0])
def test_bed_drawn_with_a_slope_takes_the_stress_per_unit_bed_length(theta):
    """On a bed drawn at 30 degrees (not gravity tilted) the band carries
    rho g n^2 U^2 / h^(1/3) per metre of bed, h the depth normal to the bed,
    within 1 % over the reach away from the ends; the vertical-strip geometry
    of before gave 1 - cos^(4/3)(30 deg) = 17 % less."""
    depth, dx, u, n_m = 1.0, 0.05, 3.0, 0.02
    s = inclined_lattice(theta, depth, dx, u)
    ax, ay, _, _, count, lost = run_bed(s, n_m, dx)
    th = math.radians(theta)
    along = ax * math.cos(th) - ay * math.sin(th)          # the component along the bed, downhill positive
    inner = (s["s"] > 3.0) & (s["s"] < 9.0)
    force_per_m = float(np.sum(s["mass"][inner] * along[inner])) / 6.0
    tau = 1000.0 * G * n_m ** 2 * u * u / depth ** (1.0 / 3.0)
    assert count > 0 and lost <= 4                      # corner stations at the ends of the slanted lattice
    assert abs(force_per_m / -tau - 1) < 0.01, force_per_m / -tau


def test_a_bed_drawn_at_20_degrees_gives_the_force_of_tilted_gravity():
    """The same water (1 m deep normal to the bed, 3 m/s along it) over a bed
    drawn at 20 degrees and over a horizontal bed (the frame of tilted
    gravity): the Manning force along the bed per metre of bed agrees within
    1 % (the vertical-strip geometry of before was 1 - cos^(4/3)(20 deg) = 8 % low)."""
    per_m = []
    for theta in (0.0, 20.0):
        s = inclined_lattice(theta, 1.0, 0.05, 3.0)
        ax, ay, _, _, count, _ = run_bed(s, 0.02, 0.05)
        th = math.radians(theta)
        along = ax * math.cos(th) - ay * math.sin(th)
        inner = (s["s"] > 3.0) & (s["s"] < 9.0)
        per_m.append(float(np.sum(s["mass"][inner] * along[inner])) / 6.0)
        assert count > 0
    assert abs(per_m[1] / per_m[0] - 1) < 0.01, per_m


def test_spray_above_the_surface_does_not_count_in_the_column():
    """Fast drops 0.5 m above a column (a gap of 5 dx) change nothing: the
    band's accelerations are bitwise those without them; counted in the
    column, as the vertical strips of before counted them, they would add
    to its depth and speed."""
    dx = 0.1
    xs, ys = np.meshgrid((np.arange(60) + 0.5) * dx, (np.arange(10) + 0.5) * dx, indexing="ij")
    x, y = xs.ravel(), ys.ravel()
    n, drops = len(x), np.arange(100, 500, 50)
    bed = [[0.0, 0.0, 6.0, 0.0]]
    calm = cloud_fixture(x, y, np.full(n, 3.0), np.zeros(n), np.full(n, 10.0), dx, bed)
    xd = np.concatenate([x, x[drops]])
    spray = cloud_fixture(xd, np.concatenate([y, np.full(len(drops), 1.5)]),
                          np.concatenate([np.full(n, 3.0), np.full(len(drops), 12.0)]), np.zeros(len(xd)),
                          np.full(len(xd), 10.0), dx, bed)
    a0, a1 = run_bed(calm, 0.02, dx)[0], run_bed(spray, 0.02, dx)[0][:n]
    assert np.array_equal(a0, a1) and np.all(a0[y < dx] < 0.0)


def test_water_on_a_deck_over_dry_bed_gives_no_force_and_a_bandless_column_is_lost():
    """A slab of water 2 m above the bed (on a deck) is not the bed's column:
    no force, nothing lost.  A column whose lowest row is 1.5 dx above the bed
    (within the 2 dx gap, outside the band r0 = dx) is: no band, so its
    stations are counted as lost and give no force."""
    dx = 0.1
    xs, ys = np.meshgrid((np.arange(40) + 0.5) * dx, np.arange(5) * dx, indexing="ij")
    x, y = xs.ravel(), ys.ravel()
    n = len(x)
    deck = cloud_fixture(x, y + 2.0, np.full(n, 3.0), np.zeros(n), np.full(n, 10.0), dx, [[0.0, 0.0, 6.0, 0.0]])
    ax, ay, fx, fy, count, lost = run_bed(deck, 0.02, dx)
    assert count == 0 and lost == 0 and fx == 0.0 and np.all(ax == 0.0)
    low = cloud_fixture(x, y + 1.5 * dx, np.full(n, 3.0), np.zeros(n), np.full(n, 10.0), dx, [[0.0, 0.0, 6.0, 0.0]])
    ax, ay, fx, fy, count, lost = run_bed(low, 0.02, dx)
    assert count == 0 and fx == 0.0 and lost == 41        # the 41 stations 0 .. 4 m that hold its water


def test_the_stress_follows_the_depth_mean_velocity_not_the_bands():
    """A sheared column, u rising linearly from 0.5 m/s at the bed row to
    4.5 m/s at the top: the stress is that of the depth-mean velocity (to
    1e-12), five times the band's own speed."""
    depth, dx, n_m = 1.0, 0.1, 0.02
    s = strip_fixture(depth, dx, 0.0, 1)
    s["vx"] = 0.5 + 4.0 * (s["y"] - 0.05) / (depth - 0.1)
    _, _, fx, _, _, lost = run_bed(s, n_m, dx)
    u_mean = float(np.mean(s["vx"][:s["owned"]]))
    tau = 1000.0 * G * n_m ** 2 * u_mean ** 2 / depth ** (1.0 / 3.0)
    assert lost == 0 and u_mean == pytest.approx(2.5, rel=1e-12)
    assert fx / s["length"] == pytest.approx(-tau, rel=1e-12)


def test_band_shares_go_by_mass_not_by_count():
    """Band particles of masses m and 3 m side by side get the same
    acceleration (their force in proportion to their mass), and the band
    still carries the stress of its column."""
    depth, dx, u, n_m = 1.0, 0.1, 3.0, 0.02
    s = strip_fixture(depth, dx, u, 1)
    band = s["dist"] < dx
    heavy = band & (np.floor(s["x"] / dx).astype(int) % 2 == 0)
    s["mass"] = np.where(heavy, 3.0, 1.0) * s["mass"]
    s["rho"] = np.where(heavy, 3.0, 1.0) * s["rho"]            # the same volumes: the column's depth stays
    ax, _, fx, _, _, _ = run_bed(s, n_m, dx)
    owned_band = band[:s["owned"]]
    a = ax[:s["owned"]][owned_band]
    assert np.ptp(a) <= 1e-12 * abs(a[0])
    m = s["mass"][:s["owned"]][owned_band]
    column_mass = float(np.sum(s["mass"][:s["owned"]])) / s["length"]
    rho = column_mass / depth
    tau = rho * G * n_m ** 2 * u * u / depth ** (1.0 / 3.0)
    assert float(np.sum(m * a)) / s["length"] == pytest.approx(-tau, rel=1e-12)


def test_a_film_thinner_than_min_depth_gets_no_force():
    """The min_depth guard: a column thinner than min_depth gives no force
    and is not counted as lost."""
    dx = 0.1
    x = (np.arange(30) + 0.5) * dx
    n = len(x)
    s = cloud_fixture(x, np.full(n, 0.05), np.full(n, 3.0), np.zeros(n), np.full(n, 1000.0 * dx * 1e-4), dx,
                      [[0.0, 0.0, 6.0, 0.0]])
    ax, _, fx, _, count, lost = run_bed(s, 0.02, dx, min_depth=1e-3)      # depth 1e-4 m
    assert count == n and fx == 0.0 and lost == 0 and np.all(ax == 0.0)
    ax, _, fx, _, _, _ = run_bed(s, 0.02, dx, min_depth=1e-5)
    assert fx < 0.0


BASE = {"effects": ["pressure", "gravity", "lennard_jones_walls", "manning_friction"],
        "walls": {"segments": [[0, 0, 4, 0]], "manning_n": 0.02},
        "fluid": [{"x_min_m": 0, "x_max_m": 4, "y_min_m": 0.05, "y_max_m": 0.5}],
        "domain": {"x_max_m": 4, "y_min_m": -0.2, "y_max_m": 1.0}}


def _scene(**change):
    import copy
    d = copy.deepcopy(BASE)
    for k, v in change.items():
        d[k] = v
    return d


def test_scene_refuses_two_bed_models_a_missing_bed_or_wall_and_a_negative_n():
    from_dict(_scene())
    with pytest.raises(SceneError, match="choose one bed model"):
        from_dict(_scene(effects=["pressure", "gravity", "lennard_jones_walls", "manning_friction", "friction"]))
    with pytest.raises(SceneError, match="walls.segments.*needs a bed"):
        from_dict(_scene(walls={"segments": [[4, 0, 0, 0]], "manning_n": 0.02}))
    with pytest.raises(SceneError, match="walls.manning_n.*>= 0"):
        from_dict(_scene(walls={"segments": [[0, 0, 4, 0]], "manning_n": -0.01}))
    with pytest.raises(SceneError, match="add 'pressure'"):
        from_dict(_scene(effects=["gravity", "lennard_jones_walls", "manning_friction"]))
    with pytest.raises(SceneError, match="add 'lennard_jones_walls'"):
        from_dict(_scene(effects=["pressure", "gravity", "manning_friction"]))


def manning_reach(n_in, n_target=0.022, jitter_dx=0.0, t_end=10.0):
    """A 4 m periodic reach of 4 rows at dx = 0.1 m (D_a 0.25), the Manning
    bed at ``n_in``, started at the normal velocity of its depth for
    ``n_target`` (E8), its start moved by offsets up to ``jitter_dx`` dx
    (another arrangement of the particles next to the bed); returns the
    reach's depth, its mean velocity sampled every 0.5 s and the E8 velocity."""
    import tomllib

    from mpisph import calibration as cal
    from mpisph import design as des
    from mpisph.calibrate import jitter
    from decomposition.comm import SlabDecomposition, world
    from mpisph.simulation import Simulation
    depth = 0.4
    v = float(cal.manning_n(depth, 1.0, 0.01) / n_target)
    d = dict(cal.design(depth * v, n_target, 0.01, alpha=0.01, dx=0.1), manning_in=n_in)
    text = des.scene_text(d, "periodic", 4.0, end_s=t_end, bed_model="manning")
    sc = from_dict(tomllib.loads(text))
    comm = world()
    sim = Simulation(sc, SlabDecomposition.factory(comm), None, log=None)
    if jitter_dx:
        jitter(sim, jitter_dx * 0.1, seed=1)
    f = sim.fluid
    speeds = []
    while sim.stepper.t < t_end - 1e-9:
        sim.run(t_end=sim.stepper.t + 0.5, write=False)
        speeds.append(float(np.sum(f.mass[:f.n_owned] * f.vx[:f.n_owned]) / np.sum(f.mass[:f.n_owned])))
    return depth, np.array(speeds), v


@pytest.fixture(scope="module")
def reaches():
    return {"lattice": manning_reach(0.022), "jittered": manning_reach(0.022, jitter_dx=0.25),
            "n + 15 %": manning_reach(0.022 * 1.15)}


def test_a_manning_reach_flows_at_its_n_from_any_arrangement_of_the_bed(reaches):
    """The transfer the E17 wall lost (docs/log/channels.md): started at E8's
    normal velocity for its n, the reach keeps it within 2 % over 5-10 s,
    whether its particles start on the lattice or moved by up to 0.25 dx
    (the start that moved the paper wall's n by +7.5 % on row 0.004:2,
    docs/log/developing_channel.md), and the two starts agree within 1 %.
    Measured 2026-12-18: -0.3 ... -1.0 % and -0.6 ... -1.2 % over 5-10 s
    (the Lennard-Jones bed's own drag slows the reach towards an n about
    2 % above n_in), 0.2 % apart."""
    means = {}
    for key in ("lattice", "jittered"):
        depth, speeds, v = reaches[key]
        means[key] = speeds[9:].mean()
        assert abs(means[key] / v - 1) < 0.02, (key, means[key], v)
    assert abs(means["jittered"] / means["lattice"] - 1) < 0.01


def test_a_manning_coefficient_15_percent_high_is_caught(reaches):
    """The negative control: n_in 15 % above the n the start is normal for
    slows the reach by more than 4 % within 10 s, twice the test's tolerance
    (measured: -9.0 %; its equilibrium is V_n / 1.15, -13 %), steadily."""
    _, speeds, v = reaches["n + 15 %"]
    assert speeds[-1] / v - 1 < -0.04
    assert np.all(np.diff(speeds) < 0)
