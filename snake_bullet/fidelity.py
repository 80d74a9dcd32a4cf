"""The primitive memo checked against continuous physics (docs/cache.md).

A run of random in-limit head actions is simulated once on the continuous backend; any
other backend's displacements are then composed along the same actions and compared
pose by pose.  The fidelity test and ``benchmarks/fidelity.py`` both use this, so the
bounds in the test and the figures in the docs measure the same thing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from snake_bullet.backends import Backend, ContinuousBackend
from snake_bullet.poses import Pose, compose, wrap_angle
from snake_bullet.propagation import ShapeGraph
from snake_bullet.sim.body import Body


def random_in_limit_actions(graph: ShapeGraph, steps: int, rng: np.random.Generator) -> list[int]:
    """``steps`` head actions, each drawn uniformly among those that keep every joint
    within its limit (a limit-breaking action would end a trial, not move the body)."""
    node, actions = graph.root, []
    for _ in range(steps):
        options = [a for a, succ in enumerate(graph.successors(node)) if succ >= 0]
        action = int(rng.choice(options))
        actions.append(action)
        node = graph.successors(node)[action]
    return actions


def continuous_head_poses(
    body: Body,
    graph: ShapeGraph,
    actions: Sequence[int],
    start: Pose,
) -> list[Pose]:
    """The measured head pose at the start and after each action, simulated continuously."""
    full = ContinuousBackend(body, graph, start)
    try:
        full.begin_trial()
        poses = [full.world.head_pose()]
        node = graph.root
        for action in actions:
            full.transition(node, action)
            node = graph.successors(node)[action]
            poses.append(full.world.head_pose())
    finally:
        full.close()
    return poses


def composition_error(
    backend: Backend, graph: ShapeGraph, actions: Sequence[int], reference: Sequence[Pose]
) -> tuple[float, float]:
    """Worst head-position (m) and yaw (°) difference between ``backend``'s displacements,
    composed from ``reference[0]``, and the continuous ``reference`` poses."""
    node, pose = graph.root, reference[0]
    worst_pos = worst_yaw = 0.0
    for action, (x, y, yaw) in zip(actions, reference[1:], strict=True):
        pose = compose(pose, backend.transition(node, action))
        node = graph.successors(node)[action]
        worst_pos = max(worst_pos, math.hypot(x - pose[0], y - pose[1]))
        worst_yaw = max(worst_yaw, abs(wrap_angle(yaw - pose[2])))
    return worst_pos, math.degrees(worst_yaw)
