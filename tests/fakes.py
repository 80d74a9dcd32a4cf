"""Fake backends for fast learner tests: deterministic kinematics, no PyBullet.

They implement the :class:`snake_bullet.backends.Backend` protocol (``name``,
``begin_trial``, ``transition``, ``primitives_simulated``, ``measured_body``,
``save``, ``close``) and record every call,
so tests can check *that* the learner consulted the backend (and when it did not).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from snake_bullet.poses import Pose
from snake_bullet.propagation import ShapeGraph
from training.learner.config import TrainConfig, load_config
from training.learner.trainer import Trainer


class FakeBackend:
    """Returns ``motion(node, action)`` as the head-frame displacement of every step.

    ``pure=False`` (the default) makes the trainer ask it on every step, through the
    readable loop, so ``calls`` lists every step; ``pure=True`` lets the compiled
    loop ask once per ``(node, action)``.
    """

    name = "fake"
    pure: bool = False

    def __init__(self, motion: Callable[[int, int], Pose], pure: bool = False) -> None:
        self.motion = motion
        self.pure = pure
        self.calls: list[tuple[int, int]] = []
        self.trials = 0
        self.saves = 0
        self.closed = False

    def begin_trial(self) -> None:
        self.trials += 1

    def transition(self, node: int, action: int) -> Pose:
        self.calls.append((node, action))
        return self.motion(node, action)

    def known(self, node: int, action: int) -> None:
        """A fake holds nothing ahead of ``transition``, so every pair is asked there."""
        return None

    #: Nothing is simulated, so nothing is cached or saved.
    primitives_simulated = 0

    def measured_body(self) -> None:
        return None

    def save(self) -> None:
        self.saves += 1

    def close(self) -> None:
        self.closed = True


def constant_backend(delta: Pose, pure: bool = False) -> FakeBackend:
    """Every step moves the head by the same ``(dx, dy, dyaw)`` in its own frame."""
    return FakeBackend(lambda node, action: delta, pure)


class SteeringBackend(FakeBackend):
    """A kinematic snake: the head moves ``step`` metres forward and turns by
    ``-gain * θ1`` (radians), θ1 being the commanded head angle after the action.

    Holding the head bent steers (positive θ1 turns right), so the goal can only
    be reached by a sequence of actions that keeps the goal ahead: the task is
    learnable, but not by a fixed action.  ``graph`` may be bound after
    construction (the :class:`Trainer` builds its own graph).
    """

    def __init__(
        self,
        graph: ShapeGraph | None,
        actions_deg: tuple[int, ...],
        step: float = 0.1,
        gain: float = 0.5,
        pure: bool = True,
    ) -> None:
        super().__init__(self._move, pure)
        self.graph = graph
        self.actions_deg = actions_deg
        self.step, self.gain = step, gain

    def _move(self, node: int, action: int) -> Pose:
        assert self.graph is not None, "bind SteeringBackend.graph first"
        head = self.graph.states[node].angles[0] + self.actions_deg[action]
        return self.step, 0.0, -self.gain * math.radians(head)


#: A small, quickly learnable task: N = 3, p = 2, the goal 2.1 m away at −45°.
LEARNER_OVERRIDES: dict[str, Any] = {
    "robot.units": 3,
    "encoding.past": 2,
    "task.goal": (-1.5, 1.5),
    "task.max_steps": 100,
}


def learner_config(**overrides: Any) -> TrainConfig:
    """The small task above with further dotted overrides."""
    return load_config(**{**LEARNER_OVERRIDES, **overrides})


def steering_trainer(
    config: TrainConfig, step: float = 0.1, gain: float = 0.5, pure: bool = True
) -> tuple[Trainer, SteeringBackend]:
    """A :class:`Trainer` on a :class:`SteeringBackend` bound to the trainer's graph
    (compiled loop when ``pure``, readable loop otherwise)."""
    backend = SteeringBackend(None, config.task.actions_deg, step, gain, pure)
    trainer = Trainer(config, backend=backend)
    backend.graph = trainer.graph
    return trainer, backend


def assert_same_run(a: Trainer, b: Trainer) -> None:
    """Two trainers ran the same trials: history, Q-table kind and bytes, and the place in
    the uniform stream (the compiled loop against the readable one, bit for bit)."""
    assert a.history.outcome == b.history.outcome
    assert a.history.steps == b.history.steps
    assert a.history.returns == b.history.returns
    assert a.qtable.kind == b.qtable.kind
    qa, qb = a.qtable.to_arrays(), b.qtable.to_arrays()
    assert qa.keys() == qb.keys()
    for k in qa:
        assert qa[k].dtype == qb[k].dtype and qa[k].tobytes() == qb[k].tobytes()
    assert a.state_arrays()[1]["draw_index"] == b.state_arrays()[1]["draw_index"]
