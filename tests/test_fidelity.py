"""The primitive cache against the continuous full simulation.

100 random in-limit head actions, run continuously on the continuous backend and composed from
cached primitives.  The bounds sit a small factor (about 5x) above the measured errors,
so they detect a cache of other physics, not only a broken one; each check has negative
controls that must fail it: a backend that never moves, and a cache built with
μ_t = 0.25 instead of 0.2.  N = 13 and 15 are measured by ``benchmarks/fidelity.py``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from functools import cache

import numpy as np
import pytest

from snake_bullet import fidelity
from snake_bullet.backends import Backend, CachedBackend
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.fidelity import continuous_head_poses, random_in_limit_actions
from snake_bullet.poses import Pose
from snake_bullet.propagation import ShapeGraph
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from tests.fakes import constant_backend, learner_config
from training.learner.trainer import Trainer

STEPS = 100
START = (0.0, 0.0, math.pi)
#: Worst head-position (m) and yaw (°) error over the 100 steps: measured, and the bound.
#: Measured with `python -m pytest tests/test_fidelity.py` (pybullet 3.2.7), N = 3:
#: 4.8e-8 m, 3.0e-5°; N = 9: 1.9e-5 m, 1.4e-3°; N = 11: 1.7e-5 m, 7.7e-4°.
BOUNDS = {3: (2.5e-7, 1.5e-4), 9: (1e-4, 7e-3), 11: (1e-4, 4e-3)}


@cache
def full_run(units: int) -> tuple[ShapeGraph, tuple[int, ...], tuple[Pose, ...]]:
    """The continuous reference: the graph, the actions and the head pose after each."""
    graph = ShapeGraph((0,) * units, (-5, 5), 25)
    actions = random_in_limit_actions(graph, STEPS, np.random.default_rng(units))
    poses = continuous_head_poses(Body(UnitSpec.from_urdf(), units), graph, actions, START)
    return graph, tuple(actions), tuple(poses)


def composition_error(units: int, backend: Callable[[ShapeGraph], Backend]) -> tuple[float, float]:
    """Worst head-position (m) and yaw (°) difference between the composed ``backend``
    displacements and the continuous full run."""
    graph, actions, reference = full_run(units)
    model = backend(graph)
    try:
        return fidelity.composition_error(model, graph, actions, reference)
    finally:
        model.close()


def within_bounds(units: int, error: tuple[float, float]) -> bool:
    pos_bound, yaw_bound = BOUNDS[units]
    return error[0] <= pos_bound and error[1] <= yaw_bound


def cached(tmp_path, units: int, physics: PhysicsConfig | None = None):
    def make(graph: ShapeGraph) -> Backend:
        cache = PrimitiveCache(
            Body(UnitSpec.from_urdf(), units, physics or PhysicsConfig()), tmp_path
        )
        return CachedBackend(cache, graph)

    return make


@pytest.mark.parametrize("units", [3, 9, 11])
def test_cache_matches_continuous_simulation(units: int, tmp_path) -> None:
    error = composition_error(units, cached(tmp_path, units))
    assert within_bounds(units, error), f"head differs by {error[0]:.3g} m, {error[1]:.3g}°"
    _, _, reference = full_run(units)
    travelled = math.hypot(reference[-1][0] - reference[0][0], reference[-1][1] - reference[0][1])
    assert travelled > 100 * BOUNDS[units][0]  # the run moved far beyond the bound


@pytest.mark.parametrize("units", [3, 9, 11])
def test_a_backend_that_never_moves_fails_the_check(units: int) -> None:
    error = composition_error(units, lambda graph: constant_backend((0.0, 0.0, 0.0)))
    assert not within_bounds(units, error)


def test_a_cache_of_other_physics_fails_the_check(tmp_path) -> None:
    """μ_t = 0.25 instead of 0.2: within the old 1 cm / 1° bounds at N = 3, not these."""
    other = dataclasses.replace(PhysicsConfig(), mu_tangential=0.25)
    error = composition_error(3, cached(tmp_path, 3, other))
    assert not within_bounds(3, error)
    assert error[0] < 0.01 and error[1] < 1.0  # what the old bounds let through


def _learn(backend: str | Backend, tmp_path) -> tuple[Trainer, list[Pose]]:
    """A short seeded run, and the head poses of its greedy rollout afterwards."""
    config = learner_config(**{"learning.trials": 6, "task.goal": (-0.6, 0.6)})
    if isinstance(backend, str):
        trainer = Trainer(config.replace(backend=backend), cache_dir=str(tmp_path))
    else:
        trainer = Trainer(config, backend=backend)
    with trainer:
        trainer.learn()
        poses = trainer.greedy_rollout()["poses"]
    return trainer, poses


def test_training_outcomes_agree_between_backends(tmp_path) -> None:
    """A short seeded run: the same outcomes, step counts, returns and Q-table on both
    backends, and the same head poses along the greedy rollout of the learnt table to
    within the N = 3 fidelity bound; a backend that never moves gives another history,
    Q-table or path (so the comparison can fail).

    The history and the Q-table alone depend only on the state bins, which the few
    millimetres a 3-unit snake moves per step do not change; the poses do depend on every
    component of each displacement.

    Mutation: the cached backend's ``transition`` returning ``(dy, dx, dθ)`` instead of
    ``(dx, dy, dθ)`` (snake_bullet/backends.py) fails this: the poses differ by 4 mm
    after one step, the history and Q-table do not.
    """
    (cached_run, cached_poses), (full_run_, full_poses) = (
        _learn("cached", tmp_path),
        _learn("full", tmp_path),
    )
    assert full_run_.history == cached_run.history
    assert np.array_equal(full_run_.qtable.values, cached_run.qtable.values)
    pos_bound, yaw_bound = BOUNDS[3]
    assert len(cached_poses) == len(full_poses) > 2
    for (x, y, yaw), (fx, fy, fyaw) in zip(cached_poses, full_poses, strict=True):
        assert math.hypot(x - fx, y - fy) <= pos_bound
        assert abs(math.degrees(yaw - fyaw)) <= yaw_bound
    x0, y0, _ = full_poses[0]
    assert max(math.hypot(x - x0, y - y0) for x, y, _ in full_poses) > 100 * pos_bound
    still, still_poses = _learn(constant_backend((0.0, 0.0, 0.0)), tmp_path)
    assert (
        still.history != cached_run.history
        or not np.array_equal(still.qtable.values, cached_run.qtable.values)
        or still_poses != cached_poses
    )
