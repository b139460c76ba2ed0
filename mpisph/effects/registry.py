"""The effects a scene may name.

Each effect module decorates its class with :func:`register`; importing
``mpisph.effects`` imports every module of the package, so a new effect is
one new file.  An effect that has parameters of its own declares them as a
dataclass, ``Params`` (its TOML section, named as the effect), beside its code; ``mpisph.scene`` makes each such section a
field of the Scene and checks its declared bounds where the scene names the
effect.
"""
from ..particles import FLOAT_FIELDS

EFFECTS = {}


def register(cls):
    """Class decorator: ``cls.name`` becomes a name a scene may list."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    if EFFECTS.get(cls.name, cls) is not cls:
        raise ValueError(f"two effects are named {cls.name!r}: {EFFECTS[cls.name].__name__} and {cls.__name__}")
    unknown = [f for f in tuple(cls.computes) + tuple(cls.uses) if f not in FLOAT_FIELDS]
    if unknown:
        raise ValueError(f"{cls.__name__}: {unknown[0]!r} in computes/uses is not a particle field "
                         f"(mpisph.particles.FLOAT_FIELDS)")
    EFFECTS[cls.name] = cls
    return cls


def sections():
    """{section: (parameter dataclass, effect name)} of the registered effects that own one
    (the section is named as its effect)."""
    return {cls.name: (cls.Params, cls.name) for cls in EFFECTS.values() if cls.Params is not None}
