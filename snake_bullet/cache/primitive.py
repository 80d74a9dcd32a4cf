"""What one motion primitive is: how it is simulated, when it counts, its mirror image.

This module is hashed into the primitive-cache key (with the world, the physics and
the rest of its import closure: :func:`snake_bullet.cache.memo.simulation_sources`);
the cache's bookkeeping in :mod:`snake_bullet.cache.memo` is not, so editing how the
memo is stored never throws away a user's filled cache, while editing how a primitive is
simulated always does.

Validity comes from the error, not from a speed (:class:`Validity`): after the step the
joints keep holding for a short coast, and the head's drift over it, in position and
heading, is the part of the motion that a primitive started from rest would miss.

Mirror symmetry: the body and the friction law are symmetric under y → −y, so the
pair ``(−shape, −target)`` moves by ``(dx, −dy, −dyaw)``.  Only the canonical member of
each mirror couple (:func:`canonical_pair`) is simulated and stored; the other is
derived (``benchmarks/mirror.py`` checks the derivation on every N = 9 pair).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from snake_bullet.poses import relative
from snake_bullet.sim.config import require_positive

#: Bump when the simulation of a primitive changes in a way the hash cannot see.
PROTOCOL = "reset-settle-cosine-coast-v2"

#: Columns of a stored value: the displacement, then the validity measurements.
COLUMNS = ("dx", "dy", "dyaw", "residual_speed", "drift", "turn")


Shape = tuple[int, ...]
Key = tuple[Shape, Shape]
#: ``(dx, dy, dyaw, residual speed m/s, drift m, turn rad)``
Value = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Validity:
    """When a simulated step counts as a rigid-motion primitive.

    After the step the joints hold their targets for ``coast_duration``; the head must
    then have moved by at most ``max_drift`` and turned by at most ``max_turn``.  That
    drift is what the next step, started from rest in the cache, would not see.  Added
    up with one sign over 100 steps, the defaults bound the composition error by
    100 × 2.5e-5 m = 2.5 mm plus 100 × 2.5e-5 rad (0.14°) of heading acting over the
    net travel D, 2.5e-3 × D: within the 1 cm / 1° fidelity target for D ≤ 3 m
    (100 random actions travel 1.5-2.2 m; docs/cache.md).
    """

    coast_duration: float = 0.1  # s
    max_drift: float = 2.5e-5  # m
    max_turn: float = 2.5e-5  # rad

    def __post_init__(self) -> None:
        for name in ("coast_duration", "max_drift", "max_turn"):
            require_positive(f"validity.{name}", getattr(self, name))

    def accepts(self, value: Value) -> bool:
        return value[4] <= self.max_drift and value[5] <= self.max_turn

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


DEFAULT_VALIDITY = Validity()


# -- mirror symmetry --------------------------------------------------------------------
def mirror_pair(key: Key) -> Key:
    """The mirror image of a step: every joint angle negated."""
    shape, target = key
    return tuple(-a for a in shape), tuple(-a for a in target)


def canonical_pair(key: Key) -> tuple[Key, bool]:
    """The member of ``key``'s mirror couple that is simulated, and whether ``key`` is
    its mirror image (so its value is :func:`mirror_value` of the canonical one).

    The canonical member is the lexicographically larger one, so a straight start's
    first ``+`` step is canonical.  Only an all-zero pair (possible with a 0 action) is
    its own mirror; it is canonical.
    """
    image = mirror_pair(key)
    return (key, False) if key >= image else (image, True)


def canonical_pairs(pairs: Iterable[Key]) -> list[Key]:
    """The distinct canonical pairs that cover ``pairs``: what a fill must simulate."""
    return sorted({canonical_pair(k)[0] for k in pairs})


def mirror_value(value: Value) -> Value:
    """The value of the mirrored pair: y and yaw change sign, magnitudes do not."""
    dx, dy, dyaw, residual, drift, turn = value
    return dx, -dy, -dyaw, residual, drift, turn


def simulate_primitive(
    world: Any, shape: Sequence[int], target: Sequence[int], coast_duration: float
) -> Value:
    """One step from rest in ``shape`` to ``target``, then a coast that measures how
    far the body still drifts: ``(dx, dy, dyaw, residual speed, drift, turn)``."""
    world.reset((0.0, 0.0, 0.0), shape)
    before = world.head_pose()
    world.step(target)
    after = world.head_pose()
    residual = world.max_link_speed()
    world.hold(coast_duration)
    cx, cy, cyaw = relative(after, world.head_pose())
    dx, dy, dyaw = relative(before, after)
    return dx, dy, dyaw, residual, math.hypot(cx, cy), abs(cyaw)
