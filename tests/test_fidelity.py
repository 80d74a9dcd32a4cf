"""The primitive cache against the continuous full simulation (issue: primitive cache).

100 random in-limit head actions, run continuously on the full backend and composed from
cached primitives: head position within 1 cm and yaw within 1° at every step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from snake_bullet.backends import CachedBackend, FullBackend
from snake_bullet.physics import PhysicsConfig
from snake_bullet.poses import compose
from snake_bullet.primitives import PrimitiveCache
from snake_bullet.propagation import ShapeGraph
from snake_bullet.unit import UnitSpec
from training.config import load_config
from training.trainer import Trainer


def random_in_limit_actions(graph: ShapeGraph, steps: int, seed: int) -> list[int]:
    rng = np.random.default_rng(seed)
    node, actions = graph.root, []
    for _ in range(steps):
        options = [a for a, succ in enumerate(graph.successors(node)) if succ >= 0]
        action = int(rng.choice(options))
        actions.append(action)
        node = graph.successors(node)[action]
    return actions


@pytest.mark.parametrize("units", [3, 9])
def test_cache_matches_continuous_simulation(units: int, tmp_path) -> None:
    spec, physics = UnitSpec.from_urdf(), PhysicsConfig()
    graph = ShapeGraph((0,) * units, (-5, 5), 25)
    actions = random_in_limit_actions(graph, 100, seed=units)
    start = (0.0, 0.0, math.pi)
    full = FullBackend(spec, units, physics, graph, start)
    cached = CachedBackend(PrimitiveCache(spec, units, physics, tmp_path), graph)
    try:
        full.begin_trial()
        node, pose = graph.root, full.world.head_pose()
        worst_pos = worst_yaw = 0.0
        for action in actions:
            pose = compose(pose, cached.transition(node, action))
            full.transition(node, action)
            node = graph.successors(node)[action]
            x, y, yaw = full.world.head_pose()
            worst_pos = max(worst_pos, math.hypot(x - pose[0], y - pose[1]))
            worst_yaw = max(worst_yaw, abs(math.remainder(yaw - pose[2], 2 * math.pi)))
    finally:
        full.close()
        cached.close()
    assert worst_pos < 0.01, f"head position differs by {worst_pos:.4f} m"
    assert math.degrees(worst_yaw) < 1.0, f"yaw differs by {math.degrees(worst_yaw):.3f} deg"


def test_training_outcomes_agree_between_backends(tmp_path) -> None:
    """A short seeded run: the same outcomes and step counts on both backends."""
    config = load_config(
        **{
            "robot.units": 3,
            "encoding.past": 2,
            "learning.trials": 4,
            "task.goal": [-1.0, 1.0],
            "task.max_steps": 25,
        }
    )
    with Trainer(config, cache_dir=str(tmp_path)) as cached:
        cached.learn()
    with Trainer(config.replace(backend="full")) as full:
        full.learn()
    assert full.history.outcome == cached.history.outcome
    assert full.history.steps == cached.history.steps
