"""Physical effects: one small module each; a scene names the ones it uses.

Each effect class is registered with ``@register`` (effects.registry) and declares

* ``name``: what a scene lists in ``effects = [...]``;
* ``Params`` (optional): the dataclass of its own TOML section, with its
  keys' bounds (mpisph.params.bounded), and ``check(scene, path)``, its
  checks across keys;
* ``requires``: the effects it needs beside it, with why;
* ``reads``: the fluid fields it reads from *neighbouring* particles; the
  halo exchange moves the union of the active effects' ``reads`` and nothing
  else;
* ``reads_walls``: whether it needs wall particles near a slab face;
* ``computes``: the particle fields its ``particle_pass`` computes (on owned
  and halo particles) for other effects to read, and ``uses``: those it reads
  from another effect; a scene is refused unless every field an effect uses
  is computed by an effect it names (scene.validate), and ``register``
  refuses a name that is not a particle field (mpisph.particles);
* ``radius(scene)``: how far it reaches (the halo width is the largest);

and implements some of the hooks that the integrator calls (effects.base:
``HOOKS``).  The step never branches on an effect's name: it loops over
the hooks the scene's effects provide.

Every module of this package is imported here, so that its effects register:
adding an effect is adding a file.
"""
import importlib
import pkgutil

from .base import Effect  # noqa: F401  (re-exported for effect modules)
from .registry import EFFECTS, register, sections  # noqa: F401

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

from .fused import PressureViscosity, WallForces  # noqa: E402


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
