"""The paper's goal-reaching task (§6): rewards, penalties, termination, resets.

:class:`ReachTask` is the readable, stepwise form used by the greedy rollout,
the Gymnasium env and the baselines.  The trainer's hot loop inlines the same
rules for speed; ``tests/test_trainer.py`` checks that both give identical
trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass

from snake_bullet.backends import Backend
from snake_bullet.poses import compose
from snake_bullet.propagation import ShapeGraph
from training.config import TrainConfig
from training.encoding import StateEncoder, goal_observation

SUCCESS, PENALTY_DIRECTION, PENALTY_JOINT, TIMEOUT = range(4)
OUTCOMES = ("success", "penalty_direction", "penalty_joint", "timeout")


def make_graph(config: TrainConfig) -> ShapeGraph:
    return ShapeGraph(
        config.task.shape(config.robot.units), config.task.actions_deg, config.task.joint_limit_deg
    )


@dataclass
class StepResult:
    reward: float
    #: Outcome code when the trial ended on this step, else ``None``.
    outcome: int | None
    terms: dict[str, float]


class ReachTask:
    """One trial at a time: ``reset()``, then ``step(action)`` until an outcome."""

    def __init__(
        self, config: TrainConfig, backend: Backend, graph: ShapeGraph, encoder: StateEncoder
    ) -> None:
        self.config, self.backend, self.graph, self.encoder = config, backend, graph, encoder
        self.task = config.task
        self.reset()

    def reset(self) -> int:
        self.backend.begin_trial()
        self.pose = self.task.start_pose
        self.node = self.graph.root
        self.history = (0, 0)  # (length, value) of the action memory
        self.steps = 0
        return self.state()

    @property
    def angles(self) -> tuple[int, ...]:
        return self.graph.states[self.node].angles

    def observation(self) -> tuple[float, float]:
        x, y, yaw = self.pose
        return goal_observation(x, y, yaw, self.task.goal)

    def state(self) -> int:
        distance, direction = self.observation()
        return self.encoder.index(
            distance, direction, self.angles[0], self.encoder.history.code(*self.history)
        )

    def step(self, action: int) -> StepResult:
        """Apply one head action; the caller resets after any outcome."""
        task = self.task
        self.steps += 1
        terms = {"goal": 0.0, "direction": 0.0, "joint": 0.0}
        succ = self.graph.successors(self.node)[action]
        if succ < 0:
            terms["joint"] = task.penalty_joint
            return StepResult(task.penalty_joint, PENALTY_JOINT, terms)
        self.pose = compose(self.pose, self.backend.transition(self.node, action))
        self.node = succ
        self.history = self.encoder.history.push(*self.history, action)
        distance, direction = self.observation()
        if distance <= task.goal_radius:
            terms["goal"] = task.reward_goal
            return StepResult(task.reward_goal, SUCCESS, terms)
        if abs(direction) > task.direction_limit_deg:
            terms["direction"] = task.penalty_direction
            return StepResult(task.penalty_direction, PENALTY_DIRECTION, terms)
        if self.steps >= task.max_steps:
            return StepResult(0.0, TIMEOUT, terms)
        return StepResult(0.0, None, terms)
