"""A toy engine for tests/test_engine_registry.py, registered from the test alone.

Kinematic and exact: a step moves the head forward by 1 cm per degree of joint change and
turns it by the mean target angle, in the head frame, whatever the world pose.  It is
mirror symmetric (negated angles negate dy and dyaw) and at rest after every step, so
its steps are primitives the cache accepts, and any code that bypassed the seam would
not find it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from snake_bullet.poses import Pose, compose
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.lifecycle import ClosesOnExit, checked_reset, world_inputs

#: Every world the toy engine built, so a test can see that the seam used it.
BUILT: list[ToyWorld] = []


class ToyWorld(ClosesOnExit):
    def __init__(
        self,
        units: int,
        spec: UnitSpec | None = None,
        physics: PhysicsConfig | None = None,
        pose: Pose = (0.0, 0.0, 0.0),
        shape_deg: Sequence[float] | None = None,
    ) -> None:
        self.units, self.spec, self.physics = world_inputs(units, spec, physics)
        self.closed = False
        self.steps = 0
        self.reset(pose, shape_deg)
        BUILT.append(self)

    def reset(self, pose: Pose = (0.0, 0.0, 0.0), shape_deg: Sequence[float] | None = None) -> None:
        self.pose, self.shape = checked_reset(self.units, self.spec, pose, shape_deg)

    def step(self, targets_deg: Sequence[float]) -> None:
        change = sum(abs(t - s) for t, s in zip(targets_deg, self.shape, strict=True))
        mean = sum(targets_deg) / len(targets_deg)
        delta = (0.01 * change, 0.002 * mean, -math.radians(mean) / 10)
        self.pose = compose(self.pose, delta)
        self.shape = [float(t) for t in targets_deg]
        self.steps += 1

    def hold(self, duration: float) -> None:
        return None

    def head_pose(self) -> Pose:
        return self.pose

    def link_poses(self) -> list[Pose]:
        return [self.pose] * (self.units + 1)

    def joint_angles_deg(self) -> list[float]:
        return list(self.shape)

    def max_link_speed(self) -> float:
        return 0.0

    def max_roll_pitch_deg(self) -> float:
        return 0.0

    def close(self) -> None:
        self.closed = True
