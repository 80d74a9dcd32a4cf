"""The engine seam: one record per physics engine, and the one factory that builds a world.

Everything above ``snake_bullet.sim`` (the primitive cache, the backends, rollouts, the
CLI) learns what an engine is from its :class:`EngineRecord` in :data:`ENGINES`: the
module that simulates (hashed into the cache key), the distributions whose versions
decide its numbers, the install hint, the cost model of one primitive, its capabilities
(friction laws, contacts beyond the ground, a torque cap) and its factory.  Adding an
engine is one module and one :func:`register` call; a test registers a toy engine the
same way (``tests/test_engine_registry.py``).
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import TYPE_CHECKING, Protocol, Self

from snake_bullet.errors import ConfigError
from snake_bullet.poses import Pose
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.scene import FLAT, Scene

if TYPE_CHECKING:
    from snake_bullet.sim.body import Body


class SnakeWorld(Protocol):
    """A ground (and its scene) and one N-unit snake, advanced one control step at a time."""

    units: int
    spec: UnitSpec
    physics: PhysicsConfig

    def reset(self, pose: Pose = ..., shape_deg: Sequence[float] | None = ...) -> None: ...
    def step(self, targets_deg: Sequence[float]) -> None: ...
    def hold(self, duration: float) -> None: ...
    def head_pose(self) -> Pose: ...
    def link_poses(self) -> list[Pose]: ...
    def joint_angles_deg(self) -> list[float]: ...
    def max_link_speed(self) -> float: ...
    def max_roll_pitch_deg(self) -> float: ...
    def close(self) -> None: ...
    def __enter__(self) -> Self: ...
    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None: ...


#: ``factory(body, scene, pose, shape_deg)``: a world of the engine, its library imported
#: only then, so a refusal (a missing library, an unknown name) costs nothing.
WorldFactory = Callable[["Body", Scene, Pose, "Sequence[float] | None"], SnakeWorld]


@dataclass(frozen=True)
class Capabilities:
    """What an engine can simulate; a request beyond it is refused before any work."""

    #: The friction laws of :data:`snake_bullet.sim.config.FRICTION_MODELS` it models.
    friction_laws: tuple[str, ...]
    #: Contacts beyond the flat ground (a :class:`~snake_bullet.sim.scene.Scene`'s pegs).
    obstacles: bool = False
    #: Whether its joint servo saturates at the unit's effort (an ideal servo does not).
    torque_cap: bool = False


@dataclass(frozen=True)
class EngineRecord:
    """Everything the rest of the package needs to know about one engine."""

    name: str
    #: The module that simulates: the entry of the engine's part of the cache key.
    module: str
    #: Distributions whose versions decide the engine's numbers (hashed into the key).
    distributions: tuple[str, ...]
    #: How a user gets the engine's library.
    install_hint: str
    #: One line for ``--engine``'s help.
    summary: str
    #: Estimated CPU milliseconds of one primitive: ``cost_ms(units, hz)``.
    cost_ms: Callable[[int, float], float]
    capabilities: Capabilities
    factory: WorldFactory
    #: The settings to raise when a step is not a rigid-motion primitive (the drift refusal).
    drift_hint: str = "physics.hz"
    #: Engine-specific refusals of a body, checked once when the :class:`Body` is made.
    check_body: Callable[[Body], None] | None = field(default=None, repr=False)

    def installed(self) -> bool:
        """Whether every library of :attr:`distributions` can be imported (``find_spec``:
        nothing is imported)."""
        return all(importlib.util.find_spec(name) is not None for name in self.distributions)


#: The engines, by the name ``physics.engine`` and ``--engine`` use.  PyBullet is the
#: design card's engine and the default.
ENGINES: dict[str, EngineRecord] = {}


def register(record: EngineRecord, *, replace: bool = False) -> EngineRecord:
    """Add ``record`` to :data:`ENGINES` (``replace`` allows redefining a name)."""
    if not replace and record.name in ENGINES:
        raise ConfigError(f"engine {record.name!r} is already registered")
    ENGINES[record.name] = record
    return record


def unregister(name: str) -> None:
    """Remove an engine (a test's toy engine) from :data:`ENGINES`."""
    ENGINES.pop(name, None)


def engine_names() -> tuple[str, ...]:
    return tuple(ENGINES)


def engine_record(name: str) -> EngineRecord:
    """The record of engine ``name``; an unknown name is one line listing the known ones."""
    record = ENGINES.get(name)
    if record is None:
        known = ", ".join(ENGINES)
        raise ConfigError(f"engine: expected one of {known}, got {name!r}")
    return record


def engine_help() -> str:
    """``--engine``'s help text, from the records."""
    return "physics engine: " + "; ".join(
        f"{r.name}{' (default)' if i == 0 else ''}: {r.summary}"
        for i, r in enumerate(ENGINES.values())
    )


def engine_module(physics: PhysicsConfig) -> str:
    """The module that simulates ``physics``: hashed, with its imports, into the key."""
    return engine_record(physics.engine).module


def require_engine(engine: str) -> None:
    """Refuse, in one line naming the install command, an engine whose library is missing.

    Checked without importing the library (``find_spec``), so a refusal costs nothing
    and comes before any work."""
    record = engine_record(engine)
    for name in record.distributions:
        if importlib.util.find_spec(name) is None:
            raise ConfigError(
                f"engine {engine!r} needs the {name} package, which is not installed: "
                f"{record.install_hint}"
            )


def engine_version(physics: PhysicsConfig) -> str:
    """The installed versions behind ``physics.engine``, e.g. ``pybullet 3.2.7``: an
    upgrade can change the numbers, so the cache key hashes them."""
    from importlib import metadata

    require_engine(physics.engine)
    names = engine_record(physics.engine).distributions
    return ", ".join(f"{name} {metadata.version(name)}" for name in names)


def check_scene(engine: str, scene: Scene) -> None:
    """Refuse a scene the engine cannot build, in one line naming the engines that can."""
    if scene.flat or engine_record(engine).capabilities.obstacles:
        return
    able = [r.name for r in ENGINES.values() if r.capabilities.obstacles]
    alternative = f"use --engine {' or '.join(able)}" if able else "no engine models them yet"
    raise ConfigError(
        f"engine {engine!r} has no contacts beyond the flat ground, so it cannot simulate "
        f"{scene.describe()}; {alternative}"
    )


def make_world(
    body: Body,
    scene: Scene = FLAT,
    pose: Pose = (0.0, 0.0, 0.0),
    shape_deg: Sequence[float] | None = None,
) -> SnakeWorld:
    """A world of the engine ``body.physics`` names, imported only now (the engine's
    library loads here, so bad input is refused before it)."""
    engine = body.physics.engine
    require_engine(engine)
    check_scene(engine, scene)
    return engine_record(engine).factory(body, scene, pose, shape_deg)


def _constructor(module: str, name: str, *, scene: bool = False) -> WorldFactory:
    """A factory calling ``module.name(units, spec, physics, pose, shape_deg)``, and
    ``scene=scene`` when the world builds scenes (an engine without obstacles never gets
    a scene that is not flat: :func:`check_scene` refused it first)."""
    return functools.partial(_construct, module, name, scene)


def _construct(
    module: str,
    name: str,
    builds_scenes: bool,
    body: Body,
    scene: Scene,
    pose: Pose,
    shape_deg: Sequence[float] | None,
) -> SnakeWorld:
    """:func:`_constructor`'s call, at module level so that it runs (and a mutation tool
    reaches it) when a world is built, not when the records are registered at import."""
    world_class = getattr(importlib.import_module(module), name)
    if builds_scenes:
        return world_class(body.units, body.spec, body.physics, pose, shape_deg, scene=scene)
    return world_class(body.units, body.spec, body.physics, pose, shape_deg)


# -- the cost models (ms per primitive at 240 Hz, scaled with the rate) ----------------
#: PyBullet: 36 ms up to N = 9, then x1.25 per unit (its solver iterations grow with N);
#: the cost tables in docs/cache.md measure it.
BULLET_MS_AT_9, BULLET_GROWTH_PER_UNIT = 36.0, 1.25


def _bullet_ms(units: int, hz: float) -> float:
    return BULLET_MS_AT_9 * BULLET_GROWTH_PER_UNIT ** max(0, units - 9) * hz / 240.0


def linear_cost(fixed_ms: float, per_link_ms: float) -> Callable[[int, float], float]:
    """A fixed part plus a part per link at 240 Hz: an engine without an iterative
    solver (docs/physics.md#speed-per-engine)."""

    def cost(units: int, hz: float) -> float:
        return (fixed_ms + per_link_ms * (units + 1)) * hz / 240.0

    return cost


def _bullet_iterations(body: Body) -> None:
    """PyBullet's solver iterations grow with N; a body past the bound is refused now."""
    body.physics.iterations_for(body.units)


ALL_FRICTION = ("coulomb", "native")

register(
    EngineRecord(
        name="pybullet",
        module="snake_bullet.sim.bullet_world",
        distributions=("pybullet",),
        install_hint="pip install pybullet",
        summary="Bullet's multibody solver, the design card's engine",
        cost_ms=_bullet_ms,
        capabilities=Capabilities(friction_laws=ALL_FRICTION, obstacles=True, torque_cap=True),
        factory=_constructor("snake_bullet.sim.bullet_world", "BulletWorld", scene=True),
        drift_hint="physics.solver_iterations(_per_unit)",
        check_body=_bullet_iterations,
    )
)
register(
    EngineRecord(
        name="mujoco",
        module="snake_bullet.sim.mujoco_world",
        distributions=("mujoco",),
        install_hint="pip install 'snake-bullet[mujoco]'",
        summary="an independent formulation (the mujoco extra)",
        cost_ms=linear_cost(1.0, 0.2),
        capabilities=Capabilities(friction_laws=("coulomb",), obstacles=True),
        factory=_constructor("snake_bullet.sim.mujoco_world", "MujocoWorld", scene=True),
    )
)
register(
    EngineRecord(
        name="reduced",
        module="snake_bullet.sim.reduced",
        distributions=("numba", "numpy"),
        install_hint="pip install numba",
        summary="the exact planar model of a chain with prescribed joints "
        "(docs/physics.md#engines)",
        cost_ms=linear_cost(0.05, 0.02),
        capabilities=Capabilities(friction_laws=("coulomb",)),
        factory=_constructor("snake_bullet.sim.reduced", "ReducedWorld"),
    )
)
