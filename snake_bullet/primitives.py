"""The exact motion-primitive memo (docs/cache.md#why-it-is-exact).

On flat homogeneous ground, with rotation-invariant friction and a prescribed
joint trajectory, the body is at rest at the end of every control step, so a
step is a rigid displacement ``(dx, dy, dyaw)`` in the head frame that depends
only on the start shape and the target shape.  The memo stores it per
``(shape, target)`` pair, integer degrees, filled on demand from the full
PyBullet world and persisted next to a hash of everything that affects the
physics.  A changed parameter means a different file, never a stale hit.  The
files (a checked base plus an append-only journal) are
:mod:`snake_bullet.cache_store`'s job; simulating many pairs (pools, on demand,
the prefill) is :mod:`snake_bullet.fill`'s.

Validity comes from the error, not from a speed (:class:`Validity`): after the step the
joints keep holding for a short coast, and the head's drift over it, in position and
heading, is the part of the motion that a primitive started from rest would miss.  A
pair whose drift exceeds the bounds is refused, whether it was just simulated or read
from disk; the bounds are part of the key.  ``native`` friction is refused outright:
its friction directions depend on the world heading (docs/physics.md, table R), so a
displacement measured at one heading is wrong at another.

Mirror symmetry: the body and the friction law are symmetric under y → −y, so the
pair ``(−shape, −target)`` moves by ``(dx, −dy, −dyaw)``.  Only the canonical member of
each mirror couple (:func:`canonical_pair`) is simulated and stored; the other is
derived.  :func:`canonical_pairs` turns a list of reachable pairs into the pairs a fill
must simulate (``benchmarks/mirror.py`` checks the derivation on every N = 9 pair).

The key (:func:`physics_key`) covers the URDF, the physics, the validity bounds, the
source text of the simulation modules (:data:`SIMULATION_SOURCES`) and the PyBullet
version, so an edit to the simulator or an upgrade never serves old primitives.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from snake_bullet.cache_store import CacheStore
from snake_bullet.errors import CacheError
from snake_bullet.generator import urdf_text
from snake_bullet.io import default_cache_dir
from snake_bullet.physics import PhysicsConfig, require_positive
from snake_bullet.poses import Pose, relative
from snake_bullet.unit import UnitSpec

FORMAT = "primitives"
VERSION = 2
#: Bump when the simulation of a primitive changes in a way the hash cannot see.
PROTOCOL = "reset-settle-cosine-coast-v2"
#: The one friction model whose primitives are exact (rotation invariant).
CACHE_FRICTION = "coulomb"
#: Columns of a stored value: the displacement, then the validity measurements.
COLUMNS = ("dx", "dy", "dyaw", "residual_speed", "drift", "turn")

_PACKAGE = Path(__file__).resolve().parent
#: Every module whose code changes what a primitive is.  The URDF text is hashed as
#: such, so the generator is covered through its output.
SIMULATION_SOURCES: tuple[Path, ...] = tuple(
    _PACKAGE / f"{name}.py"
    for name in (
        "client",
        "friction",
        "physics",
        "poses",
        "primitives",
        "trajectory",
        "world",
    )
)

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


def simulation_source() -> str:
    """The text of every simulation module, each prefixed by its name."""
    return "".join(
        f"== {path.name}\n{path.read_text(encoding='utf-8')}" for path in SIMULATION_SOURCES
    )


def pybullet_version() -> str:
    return metadata.version("pybullet")


def physics_key(
    spec: UnitSpec, units: int, physics: PhysicsConfig, validity: Validity = DEFAULT_VALIDITY
) -> str:
    """Hash of everything that changes a primitive or its acceptance: URDF text, physics,
    validity bounds, simulation source, PyBullet version, protocol and format."""
    payload = json.dumps(
        {
            "urdf": urdf_text(spec, units),
            "physics": physics.as_dict(),
            "validity": validity.as_dict(),
            "source": hashlib.sha256(simulation_source().encode()).hexdigest(),
            "pybullet": pybullet_version(),
            "protocol": PROTOCOL,
            "version": VERSION,
        },
        sort_keys=True,
    )
    return hashlib.sha256(payload.encode()).hexdigest()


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


def cache_file(directory: Path, units: int, key: str) -> Path:
    """Where the primitives of ``units`` under ``key`` live in ``directory``."""
    return directory / f"primitives-N{units}-{key[:16]}.sbc"


class PrimitiveCache:
    """In-memory memo with atomic, checksummed persistence.

    ``entries`` holds canonical pairs only (:func:`canonical_pair`); :meth:`get` and
    :meth:`missing` take any pair.
    """

    def __init__(
        self,
        spec: UnitSpec,
        units: int,
        physics: PhysicsConfig,
        cache_dir: str | os.PathLike[str] | None = None,
        validity: Validity = DEFAULT_VALIDITY,
        notify: Callable[[str], None] | None = None,
    ) -> None:
        if physics.friction != CACHE_FRICTION:
            raise CacheError(
                f"the primitive cache needs rotation-invariant friction: expected friction "
                f"{CACHE_FRICTION!r}, got {physics.friction!r} (its motion depends on the world "
                "heading); use --backend full"
            )
        self.spec, self.units, self.physics = spec, units, physics
        self.validity = validity
        self.key = physics_key(spec, units, physics, validity)
        directory = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.path = cache_file(directory, units, self.key)
        self.notify = notify or (lambda message: print(message, file=sys.stderr))
        self.entries: dict[Key, Value] = {}
        self.dirty = False
        self._world: Any = None
        self.misses = 0
        self.store = CacheStore(
            self.path,
            kind=FORMAT,
            version=VERSION,
            key=self.key,
            units=units,
            width=len(COLUMNS),
            meta={
                "physics": physics.as_dict(),
                "validity": validity.as_dict(),
                "columns": list(COLUMNS),
            },
            notify=self.notify,
        )
        self._unflushed: list[tuple[Key, Value]] = []
        self._load()

    # -- persistence (snake_bullet.cache_store: checked base file + journal) -----------
    def _load(self) -> None:
        entries, rewrite = self.store.load()
        if any(canonical_pair(k)[1] for k in entries):
            self.notify(
                f"primitive cache {self.path} is corrupted (holds a non-canonical mirror "
                "pair); rebuilding it"
            )
            entries, rewrite = {}, True
        self.entries.update(entries)  # type: ignore[arg-type]
        self.dirty = rewrite and bool(self.path.exists() or entries)

    def flush(self) -> None:
        """Journal the entries added since the last flush (one fsync); cheap, crash-safe."""
        if self._unflushed:
            self.store.append(self._unflushed)
            self._unflushed = []

    def poll(self) -> int:
        """Adopt primitives other processes sharing this cache have journaled; how many."""
        new = {
            k: v
            for k, v in self.store.poll().items()
            if k not in self.entries and not canonical_pair(k)[1]
        }
        self.entries.update(new)  # type: ignore[arg-type]
        return len(new)

    def save(self) -> Path | None:
        """Fold the journal into the base file if anything changed (atomic, checksummed)."""
        if not self.dirty:
            return None
        self._unflushed = []
        self.entries.update(self.store.compact(self.entries))  # type: ignore[arg-type]
        self.dirty = False
        return self.path

    # -- lookups ------------------------------------------------------------------
    def _check(self, key: Key, value: Value) -> None:
        """The validity criterion, applied to fresh and loaded entries alike."""
        if not self.validity.accepts(value):
            v = self.validity
            raise CacheError(
                f"the step {key[0]} -> {key[1]} is not a rigid-motion primitive with these "
                f"physics: {v.coast_duration:g} s after it the head still drifts "
                f"{value[4]:.3g} m and turns {math.degrees(value[5]):.3g}° (cache limits "
                f"{v.max_drift:g} m, {math.degrees(v.max_turn):.3g}°); raise "
                "physics.solver_iterations(_per_unit) or use --backend full"
            )

    def get(self, shape: Shape, target: Shape) -> Pose:
        """The head-frame displacement of one step, simulating it on a miss."""
        key, mirrored = canonical_pair((shape, target))
        value = self.entries.get(key)
        if value is None:
            if self._world is None:
                from snake_bullet.world import World

                self._world = World(self.units, self.spec, self.physics)
            value = simulate_primitive(self._world, key[0], key[1], self.validity.coast_duration)
            self.misses += 1
            self.add([(key, value)])
        else:
            self._check(key, value)
        if mirrored:
            return value[0], -value[1], -value[2]
        return value[0], value[1], value[2]

    def missing(self, pairs: Iterable[Key]) -> list[Key]:
        """The canonical pairs still to simulate for ``pairs``, each once, in order."""
        todo: dict[Key, None] = {}
        for pair in pairs:
            key = canonical_pair(pair)[0]
            if key not in self.entries:
                todo[key] = None
        return list(todo)

    def add(self, results: Iterable[tuple[Key, Value]]) -> None:
        for pair, value in results:
            key, mirrored = canonical_pair(pair)
            stored = mirror_value(value) if mirrored else value
            self._check(key, stored)
            self.entries[key] = stored
            self._unflushed.append((key, stored))
            self.dirty = True
        self.flush()

    def max_residual(self) -> float:
        """Largest link speed at a step end (m/s), for information."""
        return max((v[3] for v in self.entries.values()), default=0.0)

    def worst_drift(self) -> tuple[float, float]:
        """Largest coast drift (m) and turn (rad) over the entries."""
        drift = max((v[4] for v in self.entries.values()), default=0.0)
        turn = max((v[5] for v in self.entries.values()), default=0.0)
        return drift, turn

    def close(self) -> None:
        self.flush()
        if self._world is not None:
            self._world.close()
            self._world = None

    def __len__(self) -> int:
        return len(self.entries)
