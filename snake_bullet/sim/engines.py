"""The engine seam: what every physics engine offers, and the one factory that picks one.

Everything above ``snake_bullet.sim`` (the primitive cache, the backends, rollouts)
builds its world here and talks to it only through :class:`SnakeWorld`, so an engine is
added in one place and the cache key can name the module that simulates
(:func:`engine_module`).
"""

from __future__ import annotations

from collections.abc import Sequence
from types import TracebackType
from typing import Protocol, Self

from snake_bullet.errors import ConfigError
from snake_bullet.poses import Pose
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig

#: The module that simulates each engine: the entry of its part of the cache key.
ENGINE_MODULES = {
    "pybullet": "snake_bullet.sim.world",
    "mujoco": "snake_bullet.sim.mujoco_world",
    "reduced": "snake_bullet.sim.reduced",
}
#: The distributions whose versions decide an engine's numbers (hashed into the key).
ENGINE_DISTRIBUTIONS = {
    "pybullet": ("pybullet",),
    "mujoco": ("mujoco",),
    "reduced": ("numba", "numpy"),
}
#: How a user gets an engine that is not installed.
INSTALL_HINT = {
    "pybullet": "pip install pybullet",
    "mujoco": "pip install 'snake-bullet[mujoco]'",
    "reduced": "pip install numba",
}


class SnakeWorld(Protocol):
    """A flat ground and one N-unit snake, advanced one control step at a time."""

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


def engine_module(physics: PhysicsConfig) -> str:
    """The module that simulates ``physics``: hashed, with its imports, into the key."""
    return ENGINE_MODULES[physics.engine]


def require_engine(engine: str) -> None:
    """Refuse, in one line naming the install command, an engine whose library is missing.

    Checked without importing the library (``find_spec``), so a refusal costs nothing
    and comes before any work."""
    import importlib.util

    for name in ENGINE_DISTRIBUTIONS[engine]:
        if importlib.util.find_spec(name) is None:
            raise ConfigError(
                f"engine {engine!r} needs the {name} package, which is not installed: "
                f"{INSTALL_HINT[engine]}"
            )


def engine_version(physics: PhysicsConfig) -> str:
    """The installed versions behind ``physics.engine``, e.g. ``pybullet 3.2.7``: an
    upgrade can change the numbers, so the cache key hashes them."""
    from importlib import metadata

    require_engine(physics.engine)
    names = ENGINE_DISTRIBUTIONS[physics.engine]
    return ", ".join(f"{name} {metadata.version(name)}" for name in names)


def make_world(
    units: int,
    spec: UnitSpec | None = None,
    physics: PhysicsConfig | None = None,
    pose: Pose = (0.0, 0.0, 0.0),
    shape_deg: Sequence[float] | None = None,
) -> SnakeWorld:
    """A world of the engine ``physics`` names, imported only now (the engine's library
    loads here, so bad input is refused before it)."""
    physics = physics if physics is not None else PhysicsConfig()
    require_engine(physics.engine)
    if physics.engine == "mujoco":
        from snake_bullet.sim.mujoco_world import MujocoWorld

        return MujocoWorld(units, spec, physics, pose, shape_deg)
    if physics.engine == "reduced":
        from snake_bullet.sim.reduced import ReducedWorld

        return ReducedWorld(units, spec, physics, pose, shape_deg)
    from snake_bullet.sim.world import World

    return World(units, spec, physics, pose, shape_deg)
