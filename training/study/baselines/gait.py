"""The fastest periodic head patterns: how fast any head-only policy can move a body.

The designed steered gait itself is a learner (:mod:`training.learners.gait`); this
module measures open-loop patterns, ignoring the goal, for the baselines table and the
body-scaled task family.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

from snake_bullet.backends import Backend
from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import compose
from snake_bullet.propagation import ShapeGraph
from training.learner.assembly import assemble
from training.learner.config import TrainConfig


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
    n_actions = len(config.task.actions_deg)
    if n_actions != 2:
        raise ConfigError(expected("task.actions_deg for +/- patterns", "two actions", n_actions))
    results: list[dict[str, Any]] = []
    with assemble(config, backend_name="cached", cache_dir=cache_dir) as parts:
        for length in range(2, max_period + 1, 2):
            for pattern in itertools.product((0, 1), repeat=length):
                if 2 * sum(pattern) != length:
                    continue
                result = pattern_speed(parts.graph, parts.backend, pattern, steps)
                if result is not None:
                    results.append(result)
    results.sort(key=lambda r: -r["speed_m_per_step"])
    return results[:top]
