"""The exact motion-primitive memo (docs/cache.md#why-it-is-exact).

On flat homogeneous ground, with rotation-invariant friction and a prescribed
joint trajectory, the body is at rest at the end of every control step, so a
step is a rigid displacement ``(dx, dy, dyaw)`` in the head frame that depends
only on the start shape and the target shape.  The memo stores it per
``(shape, target)`` pair, integer degrees, filled on demand from the full
PyBullet world and persisted next to a hash of everything that affects the
physics.  A changed parameter means a different file, never a stale hit.

Validity: each primitive records the residual body speed at the end of the
step; above ``max_residual_speed`` the cache refuses (the body still slides,
so steps are not independent).  ``native`` friction is refused outright: its
friction directions depend on the world heading (docs/physics.md, table R), so a
displacement measured at one heading is wrong at another, and keying on a
continuous heading would not be exact.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import CacheError, CorruptFileError
from snake_bullet.generator import urdf_text
from snake_bullet.io import read_checked_arrays, write_checked_arrays
from snake_bullet.physics import PhysicsConfig
from snake_bullet.poses import Pose, relative
from snake_bullet.unit import UnitSpec

FORMAT = "primitives"
VERSION = 1
#: Bump when the simulation of a primitive changes in a way the hash cannot see.
PROTOCOL = "reset-restore-settle-cosine-v1"
DEFAULT_MAX_RESIDUAL = 0.02  # m/s
#: The one friction model whose primitives are exact (rotation invariant).
CACHE_FRICTION = "coulomb"

Shape = tuple[int, ...]
Key = tuple[Shape, Shape]


def default_cache_dir() -> Path:
    env = os.environ.get("SNAKE_BULLET_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "snake-bullet"


def physics_key(spec: UnitSpec, units: int, physics: PhysicsConfig) -> str:
    """Hash of everything that changes a primitive: URDF text, physics, protocol, format."""
    payload = json.dumps(
        {
            "urdf": urdf_text(spec, units),
            "physics": physics.as_dict(),
            "protocol": PROTOCOL,
            "version": VERSION,
        },
        sort_keys=True,
    )
    return hashlib.sha256(payload.encode()).hexdigest()


def simulate_primitive(
    world: Any, shape: Sequence[int], target: Sequence[int]
) -> tuple[float, float, float, float]:
    """One step from rest in ``shape`` to ``target``: ``(dx, dy, dyaw, residual speed)``."""
    world.reset((0.0, 0.0, 0.0), shape)
    before = world.head_pose()
    world.step(target)
    dx, dy, dyaw = relative(before, world.head_pose())
    return dx, dy, dyaw, world.max_link_speed()


class PrimitiveCache:
    """In-memory memo with atomic, checksummed persistence."""

    def __init__(
        self,
        spec: UnitSpec,
        units: int,
        physics: PhysicsConfig,
        cache_dir: str | os.PathLike[str] | None = None,
        max_residual_speed: float = DEFAULT_MAX_RESIDUAL,
        notify: Callable[[str], None] | None = None,
    ) -> None:
        if physics.friction != CACHE_FRICTION:
            raise CacheError(
                f"the primitive cache needs rotation-invariant friction: expected friction "
                f"{CACHE_FRICTION!r}, got {physics.friction!r} (its motion depends on the world "
                "heading); use --backend full"
            )
        self.spec, self.units, self.physics = spec, units, physics
        self.max_residual_speed = max_residual_speed
        self.key = physics_key(spec, units, physics)
        directory = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.path = directory / f"primitives-N{units}-{self.key[:16]}.sbc"
        self.notify = notify or (lambda message: print(message, file=sys.stderr))
        self.entries: dict[Key, tuple[float, float, float, float]] = {}
        self.dirty = False
        self._world: Any = None
        self.misses = 0
        self._load()

    # -- persistence --------------------------------------------------------------
    def _load(self) -> None:
        if not self.path.exists():
            return
        try:
            arrays, meta = read_checked_arrays(self.path, kind=FORMAT, version=VERSION)
            if meta.get("key") != self.key:
                raise CorruptFileError(f"{self.path}: physics key mismatch")
            shapes, targets = arrays["shapes"], arrays["targets"]
            values = arrays["values"]
            if (
                shapes.shape != targets.shape
                or shapes.shape[1:] != (self.units,)
                or values.shape != (len(shapes), 4)
            ):
                raise CorruptFileError(f"{self.path}: inconsistent array shapes")
        except (CorruptFileError, KeyError) as exc:
            self.notify(f"primitive cache {self.path} is corrupted ({exc}); rebuilding it")
            self.dirty = True
            return
        for shape, target, value in zip(
            shapes.tolist(), targets.tolist(), values.tolist(), strict=True
        ):
            dx, dy, dyaw, residual = value
            self.entries[(tuple(shape), tuple(target))] = (dx, dy, dyaw, residual)

    def save(self) -> Path | None:
        """Persist if anything changed (atomic, checksummed)."""
        if not self.dirty:
            return None
        keys = sorted(self.entries)
        shapes = np.array([k[0] for k in keys], dtype=np.int16).reshape(-1, self.units)
        targets = np.array([k[1] for k in keys], dtype=np.int16).reshape(-1, self.units)
        values = np.array([self.entries[k] for k in keys], dtype=np.float64).reshape(-1, 4)
        write_checked_arrays(
            self.path,
            {"shapes": shapes, "targets": targets, "values": values},
            kind=FORMAT,
            version=VERSION,
            meta={"key": self.key, "units": self.units, "physics": self.physics.as_dict()},
        )
        self.dirty = False
        return self.path

    # -- lookups ------------------------------------------------------------------
    def _check(self, key: Key, value: tuple[float, float, float, float]) -> None:
        if value[3] > self.max_residual_speed:
            raise CacheError(
                f"the body is still moving at {value[3]:.3g} m/s at the end of the step "
                f"{key[0]} -> {key[1]} (cache limit {self.max_residual_speed:g} m/s): steps are "
                "not independent rigid motions with these physics; use --backend full"
            )

    def get(self, shape: Shape, target: Shape) -> Pose:
        """The head-frame displacement of one step, simulating it on a miss."""
        key = (shape, target)
        value = self.entries.get(key)
        if value is None:
            if self._world is None:
                from snake_bullet.world import World

                self._world = World(self.units, self.spec, self.physics)
            value = simulate_primitive(self._world, shape, target)
            self._check(key, value)
            self.entries[key] = value
            self.dirty = True
            self.misses += 1
        return value[0], value[1], value[2]

    def missing(self, pairs: Iterable[Key]) -> list[Key]:
        return [k for k in pairs if k not in self.entries]

    def add(self, results: Iterable[tuple[Key, tuple[float, float, float, float]]]) -> None:
        for key, value in results:
            self._check(key, value)
            self.entries[key] = value
            self.dirty = True

    def max_residual(self) -> float:
        return max((v[3] for v in self.entries.values()), default=0.0)

    def close(self) -> None:
        if self._world is not None:
            self._world.close()
            self._world = None

    def __len__(self) -> int:
        return len(self.entries)


# -- parallel fill ----------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init_worker(spec: UnitSpec, units: int, physics: PhysicsConfig) -> None:
    from snake_bullet.world import World

    _WORKER["world"] = World(units, spec, physics)


def _simulate_chunk(chunk: list[Key]) -> list[tuple[Key, tuple[float, float, float, float]]]:
    world = _WORKER["world"]
    return [(key, simulate_primitive(world, key[0], key[1])) for key in chunk]


def fill(
    cache: PrimitiveCache,
    pairs: Sequence[Key],
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    chunk_size: int = 16,
) -> int:
    """Simulate every missing pair, in ``jobs`` worker processes; returns how many."""
    todo = cache.missing(pairs)
    if not todo:
        return 0
    chunks = [todo[i : i + chunk_size] for i in range(0, len(todo), chunk_size)]
    if jobs <= 1:
        _init_worker(cache.spec, cache.units, cache.physics)
        try:
            for chunk in chunks:
                cache.add(_simulate_chunk(chunk))
                if progress:
                    progress(len(chunk))
        finally:
            _WORKER.pop("world").close()
    else:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        with context.Pool(
            jobs, initializer=_init_worker, initargs=(cache.spec, cache.units, cache.physics)
        ) as pool:
            for results in pool.imap_unordered(_simulate_chunk, chunks):
                cache.add(results)
                if progress:
                    progress(len(results))
    return len(todo)
