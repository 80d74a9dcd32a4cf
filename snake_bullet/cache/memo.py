"""The exact motion-primitive memo (docs/cache.md#why-it-is-exact).

On flat homogeneous ground, with rotation-invariant friction and a prescribed
joint trajectory, the body is at rest at the end of every control step, so a
step is a rigid displacement ``(dx, dy, dyaw)`` in the head frame that depends
only on the start shape and the target shape.  The memo stores it per
``(shape, target)`` pair, integer degrees, filled on demand from the full
PyBullet world and persisted next to a hash of everything that affects the
physics.  A changed parameter means a different file, never a stale hit.  The
files (a checked base plus an append-only journal) are
:mod:`snake_bullet.cache.store`'s job; simulating many pairs (pools, on demand,
the prefill) is :mod:`snake_bullet.cache.fill`'s.

What a primitive is (its simulation, its validity criterion, its mirror image) lives in
:mod:`snake_bullet.cache.primitive`, which is hashed into the key; this module's
bookkeeping is not, so editing how the memo is kept never discards a filled cache.  A
pair whose drift exceeds the bounds is refused, whether it was just simulated or read
from disk; the bounds are part of the key.  ``native`` friction is refused outright:
its friction directions depend on the world heading (docs/physics.md, table R), so a
displacement measured at one heading is wrong at another.

The key (:func:`physics_key`) covers the URDF, the physics, the validity bounds, the
source text of the simulation modules (:func:`simulation_sources`) and the PyBullet
version, so an edit to the simulator or an upgrade never serves old primitives.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from snake_bullet.cache.primitive import (
    COLUMNS,
    DEFAULT_VALIDITY,
    PROTOCOL,
    Key,
    Shape,
    Validity,
    Value,
    canonical_pair,
    mirror_value,
    simulate_primitive,
)
from snake_bullet.cache.sources import PACKAGE_ROOT, import_closure, imported_modules, module_file
from snake_bullet.cache.store import CacheStore
from snake_bullet.errors import CacheError
from snake_bullet.poses import Pose
from snake_bullet.robot.generator import urdf_text
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import engine_module, engine_record, engine_version
from snake_bullet.storage import default_cache_dir

__all__ = [
    "CACHE_FRICTION",
    "FORMAT",
    "SIMULATION_ENTRIES",
    "VERSION",
    "PrimitiveCache",
    "cache_file",
    "physics_key",
    "simulation_source",
    "simulation_sources",
]

FORMAT = "primitives"
VERSION = 2
#: The one friction model whose primitives are exact (rotation invariant).
CACHE_FRICTION = "coulomb"

#: Where every primitive's simulation starts, whatever the engine; the engine's own
#: module (:func:`snake_bullet.sim.engines.engine_module`) is the other entry.  The hashed
#: sources are their import closure (:func:`snake_bullet.cache.sources.import_closure`),
#: read off the code, so a module the simulation starts to use changes the key without
#: anyone listing it.
SIMULATION_ENTRIES = ("snake_bullet.cache.primitive",)


def simulation_sources(
    physics: PhysicsConfig | None = None, root: Path | None = None
) -> tuple[Path, ...]:
    """Every module whose code changes what a primitive of ``physics``'s engine is (the
    URDF text is hashed as such, so the robot package is covered through its output).

    An engine registered from outside the package (a plugin, a test's toy engine) adds
    its own module's file and the package modules that file imports."""
    root = PACKAGE_ROOT if root is None else root
    engine = engine_module(physics if physics is not None else PhysicsConfig())
    entries: list[str] = list(SIMULATION_ENTRIES)
    external: list[Path] = []
    if module_file(engine, root) is not None:
        entries.append(engine)
    else:
        path = external_module_file(engine)
        external.append(path)
        entries.extend(sorted(imported_modules(path, root)))
    return (*external, *import_closure(entries, root))


def external_module_file(name: str) -> Path:
    """The source file of a module outside the package (found, not imported)."""
    import importlib.util

    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        raise CacheError(f"engine module {name!r} has no Python source file to hash")
    return Path(spec.origin)


def simulation_source(physics: PhysicsConfig | None = None, root: Path | None = None) -> str:
    """The text of every simulation module, each prefixed by its path in the package
    (an engine module from outside it: by its file name)."""
    root = PACKAGE_ROOT if root is None else root

    def label(path: Path) -> str:
        return path.relative_to(root).as_posix() if path.is_relative_to(root) else path.name

    return "".join(
        f"== {label(path)}\n{path.read_text(encoding='utf-8')}"
        for path in simulation_sources(physics, root)
    )


def physics_key(body: Body, validity: Validity = DEFAULT_VALIDITY) -> str:
    """Hash of everything that changes a primitive or its acceptance: URDF text, physics
    (the engine's name included), validity bounds, simulation source, the engine's
    library versions, protocol and format."""
    payload = json.dumps(
        {
            "urdf": urdf_text(body.spec, body.units),
            "physics": body.physics.as_dict(),
            "validity": validity.as_dict(),
            "source": hashlib.sha256(simulation_source(body.physics).encode()).hexdigest(),
            "engine": engine_version(body.physics),
            "protocol": PROTOCOL,
            "version": VERSION,
        },
        sort_keys=True,
    )
    return hashlib.sha256(payload.encode()).hexdigest()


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
        body: Body,
        cache_dir: str | os.PathLike[str] | None = None,
        validity: Validity = DEFAULT_VALIDITY,
        notify: Callable[[str], None] | None = None,
    ) -> None:
        physics, units = body.physics, body.units
        if physics.friction != CACHE_FRICTION:
            raise CacheError(
                f"the primitive cache needs rotation-invariant friction: expected friction "
                f"{CACHE_FRICTION!r}, got {physics.friction!r} (its motion depends on the world "
                "heading); use --backend continuous"
            )
        self.body = body
        self.validity = validity
        self.key = physics_key(body, validity)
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

    @property
    def units(self) -> int:
        return self.body.units

    @property
    def physics(self) -> PhysicsConfig:
        return self.body.physics

    # -- persistence (snake_bullet.cache.store: checked base file + journal) -----------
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
        """The validity criterion, applied to fresh and loaded entries alike.  A value
        that is not finite is refused first: the drift bounds alone let a NaN
        displacement through (the store drops such entries on load; a simulation that
        returns one is refused here, before anything is stored)."""
        if not all(math.isfinite(x) for x in value):
            raise CacheError(
                f"the step {key[0]} -> {key[1]} gave a non-finite primitive "
                f"({', '.join(f'{x:g}' for x in value)}: {', '.join(COLUMNS)}); the physics "
                "diverged with these settings, so it is not stored: check the config's "
                "[physics], or use --backend continuous"
            )
        if not self.validity.accepts(value):
            v = self.validity
            raise CacheError(
                f"the step {key[0]} -> {key[1]} is not a rigid-motion primitive with these "
                f"physics: {v.coast_duration:g} s after it the head still drifts "
                f"{value[4]:.3g} m and turns {math.degrees(value[5]):.3g}° (cache limits "
                f"{v.max_drift:g} m, {math.degrees(v.max_turn):.3g}°); raise "
                + engine_record(self.physics.engine).drift_hint
                + " or use --backend continuous"
            )

    def get(self, shape: Shape, target: Shape) -> Pose:
        """The head-frame displacement of one step, simulating it on a miss."""
        key, mirrored = canonical_pair((shape, target))
        value = self.entries.get(key)
        if value is None:
            if self._world is None:
                from snake_bullet.sim.engines import make_world

                self._world = make_world(self.body)
            value = simulate_primitive(self._world, key[0], key[1], self.validity.coast_duration)
            self.misses += 1
            self.add([(key, value)])
        else:
            self._check(key, value)
        if mirrored:
            value = mirror_value(value)
        return value[0], value[1], value[2]

    def peek(self, shape: Shape, target: Shape) -> Pose | None:
        """:meth:`get` for a pair the memo holds, ``None`` (nothing simulated) for one it lacks."""
        key, mirrored = canonical_pair((shape, target))
        value = self.entries.get(key)
        if value is None:
            return None
        self._check(key, value)
        if mirrored:
            value = mirror_value(value)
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
