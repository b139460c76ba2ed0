"""The Manning bed: a friction wall whose bed stress is Manning's (not the paper's E17).

The paper's friction wall (mpisph.effects.friction, E17) gives each particle
within r0 of the wall C_rough |v|^2 / r0, so the bed stress is C_rough
times the band's mass times its mean v^2: it grows with how many particles
happen to pack into the band next to the bed, and a fed channel packs
another band than a periodic reach started from a lattice
(docs/log/channels.md).  This effect fixes the stress per unit length of bed
instead, from the water column above it:

    tau_b = rho g n^2 |U| U / H^(1/3)     (E8 read as a stress, E7 with S_f)

at each station of the bed (vertical strips one dx wide, kernels.bed),
with H, U and rho the depth, depth-mean velocity and mean density of the
water column there, and shares each station's force among the band's
particles near it with weights that sum to one, so the band carries tau_b
per unit length of bed whatever its count.  In steady uniform flow
gravity's pull rho g H S0 then meets the Manning stress at S_f = S0: the
flow's n is the n asked for, up to the Lennard-Jones wall's own share of
the bed shear (docs/log/channels.md measures it).  The shallow-water models
engineers calibrate (HEC-RAS 2D, TELEMAC-2D) close the bed the same way.

Which walls: segments whose fluid side faces up (unit normal n_y >= 0.5,
beds sloping up to 60 degrees).  The stations are vertical strips spaced
horizontally; H is their vertical depth, the stress acts along the bed at
the depth normal to it, h = H cos(theta), over the bed length under each
strip, D / cos(theta) (kernels.bed): a bed drawn with a real slope and the
same channel as a horizontal bed under tilted gravity get the same stress.
Other walls (a gate, a tank's sides) get none.  The band: fluid particles
closer than r0 to a bed segment (E17's r0).  The water column of a station
is its connected water: from the bed up to the first empty layer, half
the kernel's support high, by distance to the bed (kernels.bed.station_tops),
so spray, a jump's detached drops or water on a deck above dry ground do not
count in H and U.  A station under
water with no band particle near gives no force: ``lost`` counts them
(the counter ``friction_lost_stations``, each station once over the ranks;
a flowing band is dense).
"""
import math

import numpy as np

from ..kernels import bed as kbed
from .base import TalliedForce
from .registry import register

UP_FACING = 0.5     # a segment is a bed when its unit normal's y component is at least this


def bed_segments(segments):
    """The scene's up-facing wall segments, as an (k, 4) array."""
    rows = []
    for x0, y0, x1, y1 in segments:
        length = math.hypot(x1 - x0, y1 - y0)
        if (x1 - x0) / length >= UP_FACING:        # the fluid-side normal is (-(y1 - y0), x1 - x0) / length
            rows.append((x0, y0, x1, y1))
    return np.array(rows, float).reshape(-1, 4)


@register
class ManningFriction(TalliedForce):
    name = "manning_friction"
    reads = ("x", "y", "vx", "vy", "rho", "mass")
    requires = {"pressure": "reads the water column through the pressure effect's halo",
                "lennard_jones_walls": "acts on the band the bed's Lennard-Jones wall holds"}

    def __init__(self, scene):
        super().__init__(scene)
        self.n = scene.walls.manning_n
        self.g = math.hypot(*scene.physics.gravity_m_s2)
        d, dx = scene.domain, scene.particles.dx_m
        self.x_min = d.x_min_m
        self.period = d.x_max_m - d.x_min_m if d.periodic_x else 0.0
        # stations every dx (a whole number of them in a periodic box, so that their grid is periodic too)
        self.delta = self.period / max(1, round(self.period / dx)) if self.period else dx
        self.band = scene.r0
        self.min_depth = 0.01 * dx
        # the connected column's layers: half the kernel's support, to the domain's height
        self.layer = 0.5 * scene.support
        self.layers = int(math.ceil((d.y_max_m - d.y_min_m) / self.layer)) + 2
        self.x_max = d.x_max_m
        self.segments = bed_segments(scene.walls.segments)
        self.dist = self.tx = self.ty = self.vol = np.zeros(0)
        self.touching = 0
        self.k0 = 0
        self.s_lost = np.zeros(0, np.int64)

    def radius(self):
        # a band particle reads its stations within D, a station's sums the particles within D of it and
        # its column the particles within 2 D; the halo adds a skin of a tenth of the radius
        return 3.0 * self.delta / 0.9

    def _stations(self, g):
        """The global index of the first local station (at x_min + k0 D), and
        the station arrays, covering the lists' grid."""
        k0 = math.floor((g.x0 + g.col0 * g.cell_size - self.x_min) / self.delta) - 1
        ns = int(math.ceil(g.nx * g.cell_size / self.delta)) + 3
        if len(getattr(self, "s_vol", ())) != ns:
            self.s_vol, self.s_mass, self.s_q, self.s_band, self.s_sin, self.accel = (np.zeros(ns) for _ in range(6))
            self.s_lost, self.top = np.zeros(ns, np.int64), np.zeros(ns, np.int64)
            self.occupied = np.zeros((ns, self.layers), np.uint8)
        return k0

    def rates(self, ctx):
        f, g = ctx.fluid, ctx.list_grid
        n = f.n_total
        if len(self.dist) < f.capacity:
            self.dist, self.tx, self.ty, self.vol = (np.zeros(f.capacity) for _ in range(4))
        kbed.bed_distance(n, f.x, f.y, self.segments, self.x_min, self.period, self.dist, self.tx, self.ty)
        np.divide(f.mass[:n], f.rho[:n], out=self.vol[:n])
        k0 = self._stations(g)
        inv = 1.0 / self.delta
        n_grid = g.cell_start[-1]
        kbed.station_tops(n_grid, ctx.order, f.x, self.dist, self.x_min, k0, inv, self.layer, self.occupied, self.top)
        kbed.deposit(n_grid, ctx.order, f.x, self.dist, self.top, self.layer, self.vol, f.mass, f.vx, f.vy, self.tx,
                     self.ty, self.band, self.x_min, k0, inv, self.s_vol, self.s_mass, self.s_q, self.s_band,
                     self.s_sin)
        kbed.station_forces(self.s_vol, self.s_mass, self.s_q, self.s_band, self.s_sin, self.delta,
                            self.g * self.n * self.n, self.min_depth, self.accel, self.s_lost)
        self.k0 = k0
        fx, fy, count = kbed.band_forces(f.n_owned, f.x, f.mass, self.dist, self.band, self.tx, self.ty, self.x_min,
                                         k0, inv, self.accel, f.ax, f.ay)
        self.tally.add_stage(fx, fy)
        self.touching = count

    def counters(self):
        """As the paper's friction wall's (mpisph.effects.friction): the bed
        force of the last stage and its impulse since the start, summed over
        the ranks (collective); profiles.h5 records the impulse as
        ``impulse/friction_x``."""
        if self.decomp is None:
            return {}
        out = self.tally.summed(self.decomp, "friction", self.touching)
        out["friction_lost_stations"] = int(self.decomp.sum([self.lost_here()])[0])
        return out

    def lost_here(self):
        """Stations of the last stage with water but no band particle, counted
        where this rank owns the station's centre (inside the domain: a
        periodic image is not counted twice)."""
        if not self.s_lost.any():
            return 0
        xs = self.x_min + (self.k0 + np.arange(len(self.s_lost))) * self.delta
        inside = (xs >= self.x_min) & (xs < self.x_max)
        return int(np.count_nonzero((self.s_lost > 0) & inside & self.decomp.owns(xs)))
