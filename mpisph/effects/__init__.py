"""Physical effects: one small module each; a scene names the ones it uses.

Each effect class declares

* ``reads``: the fluid fields it reads from *neighbouring* particles; the
  halo exchange moves the union of the active effects' ``reads`` and nothing
  else;
* ``reads_walls``: whether it needs wall particles near a slab face;
* ``radius(scene)``: how far it reaches (the halo width is the largest);
* ``writes``: the arrays it adds to.

and implements some of the hooks that the integrator calls:
``rates(ctx)`` at every Runge-Kutta stage, ``dt_limit(ctx)`` after the first
stage of a step.  The step never branches on an effect's name: it loops over
the hooks the scene's effects provide.
"""
from .base import Effect  # noqa: F401  (re-exported for effect modules)
from .damping import InitialDamping
from .density import DensityFilter, HydrostaticReinit
from .friction import Friction
from .fused import PressureViscosity, WallForces
from .inflow import Inflow
from .outflow import Outflow
from .gravity import Gravity
from .lennard_jones import LennardJonesWalls
from .manning import ManningFriction
from .pressure import Pressure
from .wall_pressure import WallPressure
from .viscosity import ArtificialViscosity

EFFECTS = {cls.name: cls for cls in (Pressure, ArtificialViscosity, Gravity, LennardJonesWalls, Friction,
                                       DensityFilter, HydrostaticReinit, Inflow, Outflow, InitialDamping,
                                       WallPressure, ManningFriction)}


def build(scene, fuse=True):
    """Effect objects for exactly the effects the scene names, in its order.

    With ``fuse`` (the default), pressure and artificial viscosity share one
    pair loop, and the Lennard-Jones and friction walls one wall pass, when
    both of a pair are named (effects.fused); the sums are the same up to
    rounding order."""
    effects = [EFFECTS[name](scene) for name in scene.effects]
    if fuse:
        for a, b, cls in (("pressure", "artificial_viscosity", PressureViscosity),
                          ("lennard_jones_walls", "friction", WallForces)):
            effects = _fuse(effects, a, b, cls)
    return effects


def _fuse(effects, a, b, cls):
    """``cls(A, B)`` in place of effects A and B (at the first one's position)."""
    names = [e.name for e in effects]
    if a not in names or b not in names:
        return effects
    ea, eb = effects[names.index(a)], effects[names.index(b)]
    at = min(names.index(a), names.index(b))
    rest = [e for e in effects if e is not ea and e is not eb]
    return rest[:at] + [cls(ea, eb)] + rest[at:]
