"""The Task seam: what a task is, the paper's goal-reaching task (§6), and the task table.

A task owns its rules and nothing else: where a trial starts (:meth:`Task.reset`), what
the head-only state sees of the world (:meth:`Task.observe`), and the judgement of one
move (:meth:`Task.judge`: reward, outcome) or of an action that would break a joint
limit (:meth:`Task.blocked`).  It says whether it can run on cached primitives
(:attr:`Task.pure`: flat ground, rules that read only the head pose) and which scene the
world must hold (:attr:`Task.scene`).  Stepping the body (the backend, the propagation
graph, the encoder) is :class:`training.learner.assembly.Episode`'s job, the same for
every task, so a new task is one class and one :func:`register_task` line.

:class:`ReachTask` is the paper's task and the reference: the compiled trial loop
(:mod:`training.learner.kernel`) keeps a copy of its rules, and ``tests/test_kernel.py``
checks that both give identical trajectories.  The rules live once, in :func:`judge`
(the goal, then the field-of-view penalty, in that order) and :func:`joint_blocked`; the
whole-body baseline judges its moves with the same two functions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from snake_bullet.errors import ConfigError
from snake_bullet.poses import Pose
from snake_bullet.sim.scene import FLAT, Scene
from training.learner.config import TaskConfig, TrainConfig
from training.learner.encoding import goal_observation

SUCCESS, PENALTY_DIRECTION, PENALTY_JOINT, TIMEOUT = range(4)
OUTCOMES = ("success", "penalty_direction", "penalty_joint", "timeout")
#: Outcomes that end a trial without bootstrapping (the step cap is a truncation).
TERMINAL = (SUCCESS, PENALTY_DIRECTION, PENALTY_JOINT)


@dataclass
class StepResult:
    reward: float
    #: Outcome code when the trial ended on this step, else ``None``.
    outcome: int | None
    terms: dict[str, float]


class Task(Protocol):
    """The rules of one task; stateful only where the task itself is (a waypoint index)."""

    name: str
    #: ``judge`` reads only the head pose and the scene is flat, so a step may be looked
    #: up in the primitive cache instead of simulated.
    pure: bool
    #: What the world holds besides the snake (refused by an engine that cannot build it).
    scene: Scene
    #: The step cap of a trial (a truncation, not an outcome of the rules).
    max_steps: int

    def reset(self, rng: np.random.Generator | None = None) -> Pose:
        """A trial starts: the head's start pose (the shape is the graph's root)."""
        ...

    def observe(self, pose: Pose) -> tuple[float, float]:
        """The (distance m, direction °) of the target in the head frame, which the
        encoder bins beside the head angle and the action memory."""
        ...

    def judge(self, before: Pose, after: Pose) -> StepResult:
        """The reward and outcome (``None``: the trial goes on) of a move."""
        ...

    def blocked(self) -> StepResult:
        """An action that would take a joint past the limit: judged, and no motion."""
        ...


#: The reward terms of a step with nothing to report (the env's ``info`` carries all three).
NO_TERMS = {"goal": 0.0, "direction": 0.0, "joint": 0.0}


def joint_blocked(task: TaskConfig) -> StepResult:
    """The action would take a joint past ``task.joint_limit_deg``: penalised, no motion."""
    return StepResult(task.penalty_joint, PENALTY_JOINT, {**NO_TERMS, "joint": task.penalty_joint})


def judge(task: TaskConfig, pose: Pose) -> StepResult:
    """The outcome of a move that ended at ``pose``: the goal, then the field of view."""
    distance, direction = goal_observation(*pose, task.goal)
    if distance <= task.goal_radius:
        return StepResult(task.reward_goal, SUCCESS, {**NO_TERMS, "goal": task.reward_goal})
    if abs(direction) > task.direction_limit_deg:
        terms = {**NO_TERMS, "direction": task.penalty_direction}
        return StepResult(task.penalty_direction, PENALTY_DIRECTION, terms)
    return StepResult(0.0, None, dict(NO_TERMS))


def timed_out(last: StepResult | None = None) -> StepResult:
    """A trial that reached its step cap: outcome ``TIMEOUT``, with the reward of its
    last move (0 in the paper's task, where every nonzero reward ends the trial; a
    waypoint or a forward step on the last move keeps its reward)."""
    if last is None:
        return StepResult(0.0, TIMEOUT, dict(NO_TERMS))
    return StepResult(last.reward, TIMEOUT, last.terms)


class ReachTask:
    """The paper's task: steer the head into a goal disc, keeping the goal in view."""

    name = "reach"
    pure = True
    scene = FLAT

    def __init__(self, task: TaskConfig) -> None:
        self.config = task
        self.max_steps = task.max_steps

    def reset(self, rng: np.random.Generator | None = None) -> Pose:
        return self.config.start_pose

    def observe(self, pose: Pose) -> tuple[float, float]:
        return goal_observation(*pose, self.config.goal)

    def judge(self, before: Pose, after: Pose) -> StepResult:
        return judge(self.config, after)

    def blocked(self) -> StepResult:
        return joint_blocked(self.config)


def _waypoints(config: TrainConfig) -> Task:
    from training.learner.family import WaypointsTask  # the family imports this module

    return WaypointsTask(config)


def _forward(config: TrainConfig) -> Task:
    from training.learner.family import ForwardTask

    return ForwardTask(config)


def _pegs(config: TrainConfig) -> Task:
    from training.learner.family import PegsTask

    return PegsTask(config)


#: Task name -> how to build it from a run's config (``task.name``, ``train --task``).
TASKS: dict[str, Callable[[TrainConfig], Task]] = {
    "reach": lambda config: ReachTask(config.task),
    "waypoints": _waypoints,
    "forward": _forward,
    "pegs": _pegs,
}
#: Tasks whose rules the compiled trial loop carries (tested bit for bit against the task).
COMPILED_TASKS = ("reach",)


def register_task(name: str, factory: Callable[[TrainConfig], Task]) -> None:
    """Add a task to :data:`TASKS` (a name already there is refused)."""
    if name in TASKS:
        raise ConfigError(f"task {name!r} is already registered")
    TASKS[name] = factory


def make_task(config: TrainConfig) -> Task:
    """The task ``config.task.name`` names; an unknown one is a line listing the known."""
    factory = TASKS.get(config.task.name)
    if factory is None:
        raise ConfigError(
            f"task.name: expected one of {', '.join(TASKS)}, got {config.task.name!r}"
        )
    return factory(config)
