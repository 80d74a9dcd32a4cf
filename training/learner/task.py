"""The paper's goal-reaching task (§6): rewards, penalties, termination, resets.

The rules live here once: :func:`joint_blocked` (an action that would take a
joint past the task's limit is penalised and the body does not move) and
:func:`judge` (after a move: the goal, the field-of-view penalty, the step cap, in
that order).  :class:`ReachTask` is the readable, stepwise form used by the greedy
rollout, the Gymnasium env and the baselines; the whole-body baseline judges its
moves with the same two functions.  The trainer's hot loop inlines the same rules
for speed; ``tests/test_trainer.py`` checks that both give identical trajectories.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from snake_bullet.backends import Backend, make_backend
from snake_bullet.poses import Pose, compose
from snake_bullet.propagation import ShapeGraph, reachable_pair_count
from training.learner.config import TaskConfig, TrainConfig
from training.learner.encoding import StateEncoder, goal_observation

SUCCESS, PENALTY_DIRECTION, PENALTY_JOINT, TIMEOUT = range(4)
OUTCOMES = ("success", "penalty_direction", "penalty_joint", "timeout")


def make_graph(config: TrainConfig) -> ShapeGraph:
    return ShapeGraph(
        config.task.shape(config.robot.units), config.task.actions_deg, config.task.joint_limit_deg
    )


def backend_for(
    config: TrainConfig,
    graph: ShapeGraph,
    cache_dir: str | None = None,
    *,
    name: str | None = None,
    notify: Callable[[str], None] | None = None,
    jobs: int = 1,
    progress: bool = True,
) -> Backend:
    """The config's backend (or ``name``) on ``graph``: node ids are per graph, so the
    task that steps it must share the graph.  ``jobs`` workers simulate missing
    primitives on demand (cached backend)."""
    return make_backend(
        name or config.backend,
        config.robot.spec,
        config.robot.units,
        config.physics,
        graph,
        config.task.start_pose,
        cache_dir,
        notify,
        jobs=jobs,
        progress=progress,
    )


#: Fill an N's cache completely before learning when it has at most this many reachable
#: pairs (N <= 11 from a straight start).  A 20,000-trial paper-like run reaches 97.9%
#: of them at N = 9 and 85.7% at N = 11, which is 97% of the simulations a prefill
#: makes (mirror couples count once), so there a parallel prefill, which never makes
#: the learner wait, is the cheaper way (docs/cache.md).  Larger N fill on demand.
PREFILL_MAX_PAIRS = 20_000


def should_prefill(config: TrainConfig) -> bool:
    """Whether a cached-backend ``config`` fills its whole cache before learning: its
    reachable pair count (:func:`snake_bullet.propagation.reachable_pair_count`) is
    known and at most :data:`PREFILL_MAX_PAIRS`."""
    if config.backend != "cached":
        return False
    task = config.task
    pairs = reachable_pair_count(
        task.shape(config.robot.units), task.actions_deg, task.joint_limit_deg
    )
    return pairs is not None and pairs <= PREFILL_MAX_PAIRS


@dataclass
class StepResult:
    reward: float
    #: Outcome code when the trial ended on this step, else ``None``.
    outcome: int | None
    terms: dict[str, float]


#: The reward terms of a step with nothing to report (the env's ``info`` carries all three).
_NO_TERMS = {"goal": 0.0, "direction": 0.0, "joint": 0.0}


def joint_blocked(task: TaskConfig) -> StepResult:
    """The action would take a joint past ``task.joint_limit_deg``: penalised, no motion."""
    return StepResult(task.penalty_joint, PENALTY_JOINT, {**_NO_TERMS, "joint": task.penalty_joint})


def judge(task: TaskConfig, pose: Pose, steps: int, max_steps: int | None = None) -> StepResult:
    """The outcome of a move that ended at ``pose`` on step ``steps`` of a trial, capped
    at ``max_steps`` (default ``task.max_steps``)."""
    distance, direction = goal_observation(*pose, task.goal)
    if distance <= task.goal_radius:
        return StepResult(task.reward_goal, SUCCESS, {**_NO_TERMS, "goal": task.reward_goal})
    if abs(direction) > task.direction_limit_deg:
        terms = {**_NO_TERMS, "direction": task.penalty_direction}
        return StepResult(task.penalty_direction, PENALTY_DIRECTION, terms)
    if steps >= (task.max_steps if max_steps is None else max_steps):
        return StepResult(0.0, TIMEOUT, dict(_NO_TERMS))
    return StepResult(0.0, None, dict(_NO_TERMS))


class ReachTask:
    """One trial at a time: ``reset()``, then ``step(action)`` until an outcome."""

    def __init__(
        self,
        config: TrainConfig,
        backend: Backend,
        graph: ShapeGraph,
        encoder: StateEncoder,
        max_steps: int | None = None,
    ) -> None:
        """``max_steps`` replaces ``task.max_steps`` as the step cap (the env passes
        ``sys.maxsize``: its truncation is the TimeLimit wrapper's)."""
        self.config, self.backend, self.graph, self.encoder = config, backend, graph, encoder
        self.task = config.task
        self.max_steps = max_steps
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
        self.steps += 1
        succ = self.graph.successors(self.node)[action]
        if succ < 0:
            return joint_blocked(self.task)
        self.pose = compose(self.pose, self.backend.transition(self.node, action))
        self.node = succ
        self.history = self.encoder.history.push(*self.history, action)
        return judge(self.task, self.pose, self.steps, self.max_steps)
