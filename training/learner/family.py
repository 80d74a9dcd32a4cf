"""The task family beyond the paper's reach: :class:`WaypointsTask`,
:class:`ForwardTask` and :class:`PegsTask`.

Both are pure (flat ground, rules that read only the head pose), so they run on cached
primitives, in the readable :class:`~training.learner.assembly.Episode` loop (the
compiled trial loop carries only the paper's rules).  Both feed the paper's encoder:
``observe`` returns a (distance-like, direction °) pair that the same bins cut.

* Waypoints: the state sees the *current* waypoint exactly as the paper's state sees
  its goal; reaching one (within ``goal_radius``) pays ``reward_goal`` and shows the
  next; reaching the last is the success.  The direction and joint penalties are the
  paper's (the field of view is checked against the current waypoint).
* Forward: the reward of a step is ``forward_reward_per_m`` × the head's progress
  along ``direction``, so a trial's return telescopes to the head's displacement along
  it.  No goal, no direction penalty; the joint penalty is the paper's.  The state is
  the direction relative to the heading (the direction bins), the head angle and the
  past p actions; the distance slot is a constant 0 (one region).
* Pegs: the paper's goal and rules among static pegs (``task.pegs``).  Not pure: a step
  depends on where the body is among the pegs, not only on (shape, target), so it runs
  on the continuous backend, on an engine with obstacles (PyBullet, MuJoCo).
"""

from __future__ import annotations

import math

import numpy as np

from snake_bullet.errors import ConfigError
from snake_bullet.poses import Pose
from snake_bullet.sim.scene import FLAT
from training.learner.config import TrainConfig
from training.learner.encoding import goal_observation
from training.learner.peg_field import scene_of
from training.learner.task import (
    NO_TERMS,
    PENALTY_DIRECTION,
    PENALTY_JOINT,
    SUCCESS,
    ReachTask,
    StepResult,
    joint_blocked,
)


def draw_waypoints(
    start: Pose, count: int, spacing: float, turn_deg: float, rng: np.random.Generator
) -> tuple[tuple[float, float], ...]:
    """``count`` waypoints, each ``spacing`` m from the last at a bearing within
    ``±turn_deg`` of the previous leg's (the first leg's: the start heading); one
    ``rng.uniform`` per waypoint, so a seed is one sequence."""
    x, y, bearing = start
    turn = math.radians(turn_deg)
    points = []
    for _ in range(count):
        bearing += float(rng.uniform(-turn, turn))
        x, y = x + spacing * math.cos(bearing), y + spacing * math.sin(bearing)
        points.append((x, y))
    return tuple(points)


class WaypointsTask:
    """A sequence of goal discs, one shown at a time; the last one reached is success."""

    name = "waypoints"
    pure = True
    scene = FLAT

    def __init__(self, config: TrainConfig) -> None:
        self.config = task = config.task
        self.max_steps = task.max_steps
        self.targets: tuple[tuple[float, float], ...] = task.waypoints or ()
        self.index = 0  # the current waypoint
        self.reached = 0  # waypoints reached this trial

    def reset(self, rng: np.random.Generator | None = None) -> Pose:
        """The start pose; random waypoints are drawn from ``rng`` (without one, as when
        a backend only asks where trials start, none are drawn until one is given)."""
        task = self.config
        if task.waypoints is None:
            self.targets = ()
            if rng is not None:
                count, spacing, turn = task.waypoint_count or 0, task.spacing_m, task.turn_deg
                self.targets = draw_waypoints(task.start_pose, count, spacing, turn, rng)
        self.index = self.reached = 0
        return task.start_pose

    @property
    def target(self) -> tuple[float, float]:
        if not self.targets:
            raise ConfigError(
                "task.waypoint_count: random waypoints are drawn from the episode's rng, "
                "and none was given (pass rng= to Episode)"
            )
        return self.targets[self.index]

    def observe(self, pose: Pose) -> tuple[float, float]:
        return goal_observation(*pose, self.target)

    def judge(self, before: Pose, after: Pose) -> StepResult:
        task = self.config
        distance, direction = goal_observation(*after, self.target)
        if distance <= task.goal_radius:
            self.reached += 1
            terms = {**NO_TERMS, "goal": task.reward_goal}
            if self.reached == len(self.targets):
                return StepResult(task.reward_goal, SUCCESS, terms)
            self.index += 1
            return StepResult(task.reward_goal, None, terms)
        if abs(direction) > task.direction_limit_deg:
            terms = {**NO_TERMS, "direction": task.penalty_direction}
            return StepResult(task.penalty_direction, PENALTY_DIRECTION, terms)
        return StepResult(0.0, None, dict(NO_TERMS))

    def reached_in(self, outcome: int | None, ret: float) -> int:
        """How many waypoints a finished trial reached, read back from its return (every
        waypoint pays ``reward_goal``; a penalty, where it ended on one, is the rest)."""
        task = self.config
        penalty = {PENALTY_JOINT: task.penalty_joint, PENALTY_DIRECTION: task.penalty_direction}
        return round((ret - penalty.get(outcome, 0.0)) / task.reward_goal)  # type: ignore[arg-type]

    def blocked(self) -> StepResult:
        return joint_blocked(self.config)


def forward_unit(config: TrainConfig) -> tuple[float, float]:
    """The unit vector of ``task.direction`` (default: the start heading)."""
    task = config.task
    if task.direction is None:
        heading = task.start_pose[2]
        return math.cos(heading), math.sin(heading)
    dx, dy = task.direction
    length = math.hypot(dx, dy)
    return dx / length, dy / length


#: ``task.forward_reward_per_m`` when unset: 0.1 m of progress (half a link) pays 10.
FORWARD_REWARD_PER_M = 100.0


class ForwardTask:
    """Travel as far as possible along a fixed direction in ``max_steps`` steps."""

    name = "forward"
    pure = True
    scene = FLAT

    def __init__(self, config: TrainConfig) -> None:
        self.config = task = config.task
        self.max_steps = task.max_steps
        self.unit = forward_unit(config)
        self.angle = math.atan2(self.unit[1], self.unit[0])
        scale = task.forward_reward_per_m
        self.scale = FORWARD_REWARD_PER_M if scale is None else float(scale)

    def reset(self, rng: np.random.Generator | None = None) -> Pose:
        return self.config.start_pose

    def observe(self, pose: Pose) -> tuple[float, float]:
        """(0, the direction relative to the heading in (−180°, 180°])."""
        relative = math.degrees(self.angle - pose[2]) % 360.0
        if relative > 180.0:
            relative -= 360.0
        return 0.0, relative

    def judge(self, before: Pose, after: Pose) -> StepResult:
        ux, uy = self.unit
        progress = (after[0] - before[0]) * ux + (after[1] - before[1]) * uy
        reward = self.scale * progress
        return StepResult(reward, None, {**NO_TERMS, "forward": reward})

    def progress_in(self, outcome: int | None, ret: float) -> float:
        """The head's progress (m) along the direction in a finished trial, read back from
        its return (the rewards telescope; a joint penalty, where it ended on one, is the
        rest)."""
        penalty = self.config.penalty_joint if outcome == PENALTY_JOINT else 0.0
        return (ret - penalty) / self.scale

    def blocked(self) -> StepResult:
        return joint_blocked(self.config)


class PegsTask(ReachTask):
    """The paper's goal reaching among pegs: its rules, on a scene that is not flat."""

    name = "pegs"
    pure = False

    def __init__(self, config: TrainConfig) -> None:
        super().__init__(config.task)
        self.scene = scene_of(config.task.pegs or ())
