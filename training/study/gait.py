"""The designed steered gait, and the fastest periodic head patterns: hand-written
controllers on the paper's task, for the baselines table.

The head angle runs a triangle wave of amplitude A around a centre c in action
steps, propagated down the body as usual; the centre steers:
``c = clip(-gain · d̄, ±c_max)``, d̄ the goal direction (degrees, head frame)
averaged over the last period.  Positive joint angles turn the body clockwise
(yaw decreases) with the default unit, so a goal to the right (d̄ < 0) shifts c
up.  Trials are :class:`training.learner.task.ReachTask` trials: the learner's rules.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from snake_bullet.backends import Backend
from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import compose
from snake_bullet.propagation import ShapeGraph
from training.learner.config import TrainConfig
from training.learner.encoding import StateEncoder
from training.learner.task import OUTCOMES, TIMEOUT, ReachTask, backend_for, make_graph


@dataclass(frozen=True)
class GaitParams:
    """Triangle head wave (amplitude, degrees) with a steering offset of its centre."""

    amplitude_deg: int = 20
    steer_gain: float = 0.2
    max_offset_deg: int = 10

    def __post_init__(self) -> None:
        if self.amplitude_deg <= 0 or self.max_offset_deg < 0:
            raise ConfigError(expected("gait amplitude / offset", "> 0 / >= 0", self))
        if not math.isfinite(self.steer_gain):
            raise ConfigError(expected("gait steer_gain", "a finite number", self.steer_gain))


class DesignedGait:
    """Head controller: next action index from the goal direction history."""

    def __init__(self, config: TrainConfig, params: GaitParams) -> None:
        actions = config.task.actions_deg
        if len(actions) != 2 or actions[0] != -actions[1]:
            raise ConfigError(
                expected("task.actions_deg for the designed gait", "(-d, +d)", actions)
            )
        self.step = abs(actions[0])
        self.up = actions.index(self.step)
        self.limit = config.task.joint_limit_deg
        self.params = params
        self.period = max(2, 4 * params.amplitude_deg // self.step)
        self.reset()

    def reset(self) -> None:
        self.theta, self.direction_up = 0, True
        self.seen: list[float] = []

    def centre(self) -> int:
        window = self.seen[-self.period :]
        mean = sum(window) / len(window) if window else 0.0
        raw = -self.params.steer_gain * mean
        cmax = self.params.max_offset_deg
        return int(self.step * round(max(-cmax, min(cmax, raw)) / self.step))

    def act(self, direction_deg: float) -> int:
        self.seen.append(direction_deg)
        c = self.centre()
        hi = min(self.limit, c + self.params.amplitude_deg)
        lo = max(-self.limit, c - self.params.amplitude_deg)
        if self.direction_up and self.theta + self.step > hi:
            self.direction_up = False
        elif not self.direction_up and self.theta - self.step < lo:
            self.direction_up = True
        self.theta += self.step if self.direction_up else -self.step
        return self.up if self.direction_up else 1 - self.up


def gait_rollout(
    config: TrainConfig, params: GaitParams, backend: Backend, graph: ShapeGraph
) -> dict[str, Any]:
    """One deterministic trial of the designed gait on ``backend`` (built on ``graph``)."""
    task = ReachTask(config, backend, graph, StateEncoder(config.encoding, 2))
    gait = DesignedGait(config, params)
    outcome = TIMEOUT
    for _ in range(config.task.max_steps):
        _, direction = task.observation()
        result = task.step(gait.act(direction))
        if result.outcome is not None:
            outcome = result.outcome
            break
    return {
        "outcome": OUTCOMES[outcome],
        "steps": task.steps,
        "final_distance": task.observation()[0],
    }


GAIT_GRID = tuple(GaitParams(a, g, 10) for a in (10, 15, 20, 25) for g in (0.0, 0.1, 0.2, 0.4, 0.8))


def pattern_speed(
    graph: ShapeGraph, backend: Backend, pattern: Sequence[int], steps: int
) -> dict[str, Any] | None:
    """Repeat the action ``pattern`` from the straight start for ``steps`` steps, ignoring
    the goal; the speed is the head displacement over the second half divided by its
    steps.  ``None`` if the pattern breaks a joint limit."""
    backend.begin_trial()
    node, x, y, yaw, half = graph.root, 0.0, 0.0, 0.0, (0.0, 0.0)
    for k in range(steps):
        a = pattern[k % len(pattern)]
        succ = graph.successors(node)[a]
        if succ < 0:
            return None
        x, y, yaw = compose((x, y, yaw), backend.transition(node, a))
        node = succ
        if k == steps // 2 - 1:
            half = (x, y)
    return {
        "pattern": "".join("-+"[a] for a in pattern),
        "speed_m_per_step": math.hypot(x - half[0], y - half[1]) / (steps - steps // 2),
        "turn_deg": math.degrees(yaw),
    }


def periodic_gait_speeds(
    config: TrainConfig,
    max_period: int = 12,
    steps: int = 120,
    cache_dir: str | None = None,
    top: int = 3,
) -> list[dict[str, Any]]:
    """The fastest zero-mean periodic head-action patterns (period <= ``max_period``).

    Each pattern (a string of ``+``/``-`` with as many of each) runs through
    :func:`pattern_speed`.  It bounds what any head-only policy can do at this N: a
    body that cannot move fast enough under *every* such pattern cannot reach a
    distant goal.
    """
    graph = make_graph(config)
    backend = backend_for(config, graph, cache_dir, name="cached")
    n_actions = len(config.task.actions_deg)
    if n_actions != 2:
        raise ConfigError(expected("task.actions_deg for +/- patterns", "two actions", n_actions))
    results: list[dict[str, Any]] = []
    try:
        for length in range(2, max_period + 1, 2):
            for pattern in itertools.product((0, 1), repeat=length):
                if 2 * sum(pattern) != length:
                    continue
                result = pattern_speed(graph, backend, pattern, steps)
                if result is not None:
                    results.append(result)
    finally:
        backend.close()
    results.sort(key=lambda r: -r["speed_m_per_step"])
    return results[:top]
