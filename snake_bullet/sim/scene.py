"""What lies on the ground besides the snake: nothing today (flat ground), pegs next.

A scene is a value handed to the world through the engine seam
(:func:`snake_bullet.sim.engines.make_world`); an engine whose capability record has no
contacts beyond the ground refuses any scene that is not flat, before any work.  Only a
flat scene keeps a step a pure function of (shape, target), which is what the primitive
cache stores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from snake_bullet.errors import ConfigError, expected

#: Most pegs one scene may hold: each is a collision body the engine tests every substep.
MAX_PEGS = 256
#: Height of every peg (m): far above a link's diameter, so a link can only meet its side.
PEG_HEIGHT_M = 0.2


@dataclass(frozen=True)
class Peg:
    """A vertical cylinder standing on the ground (m)."""

    x: float
    y: float
    radius: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(expected(f"peg {name}", "a number", value))
            if not math.isfinite(value):
                raise ConfigError(expected(f"peg {name}", "a finite number", value))
        if self.radius <= 0:
            raise ConfigError(expected("peg radius", "> 0 m", self.radius))


@dataclass(frozen=True)
class Scene:
    """Static bodies on the flat ground; the default is none."""

    pegs: tuple[Peg, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.pegs, tuple) or not all(isinstance(p, Peg) for p in self.pegs):
            raise ConfigError(expected("scene pegs", "a tuple of Peg", self.pegs))
        if len(self.pegs) > MAX_PEGS:
            raise ConfigError(expected("scene pegs", f"at most {MAX_PEGS}", len(self.pegs)))

    @property
    def flat(self) -> bool:
        """Nothing but the ground: a step is then a pure function of (shape, target)."""
        return not self.pegs

    def describe(self) -> str:
        return "flat ground" if self.flat else f"a scene with {len(self.pegs)} peg(s)"


#: Flat, homogeneous ground: the paper's scene.
FLAT = Scene()
