"""What every engine's world shares: its inputs, closing on ``with`` exit, a reset check.

Each engine owns a different resource (a PyBullet client, a MuJoCo model, a state
array), but a user meets one contract: ``close()`` is idempotent, ``with`` closes, and a
reset refuses the same bad pose or shape with the same one-line error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import TracebackType
from typing import Self

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose
from snake_bullet.robot.generator import validate_units
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig


class ClosesOnExit:
    """``with world: ...`` closes the world on the way out, exception or not."""

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def world_inputs(
    units: object, spec: UnitSpec | None, physics: PhysicsConfig | None
) -> tuple[int, UnitSpec, PhysicsConfig]:
    """An engine's constructor arguments: the unit count validated, the default unit and
    physics where none is given."""
    return (
        validate_units(units),
        spec if spec is not None else UnitSpec(),
        physics if physics is not None else PhysicsConfig(),
    )


def checked_reset(
    units: int, spec: UnitSpec, pose: Pose, shape_deg: Sequence[float] | None
) -> tuple[tuple[float, float, float], list[float]]:
    """``(x, y, yaw)`` and the joint angles (degrees) of a reset, refused in one line when
    the pose is not finite or the shape has the wrong length or leaves the joint limit."""
    x, y, yaw = (float(v) for v in pose)
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise ConfigError(expected("pose", "finite (x, y, yaw)", pose))
    shape = [0.0] * units if shape_deg is None else [float(a) for a in shape_deg]
    if len(shape) != units:
        raise ConfigError(expected("shape", f"{units} joint angles", len(shape)))
    limit = spec.joint_limit_deg
    if any(abs(a) > limit for a in shape):
        raise ConfigError(expected("shape", f"angles within ±{limit:g}°", shape))
    return (x, y, yaw), shape
