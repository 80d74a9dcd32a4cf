"""Pictures of a run: the physics layer's renderer driven by a run's config.

:mod:`snake_bullet.render.frames` knows bodies and scenes, not configs; this adapter
reads the unit, N, goal and goal radius from a :class:`TrainConfig`, so the
physics layer never imports the learning layer.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from snake_bullet.poses import Pose
from snake_bullet.render.frames import render_frames
from training.learner.config import TrainConfig


def render_rollout_frames(
    config: TrainConfig,
    poses: Sequence[Pose | Sequence[float]],
    shapes: Sequence[Sequence[float]],
    **options: Any,
) -> list[np.ndarray]:
    """:func:`~snake_bullet.render.frames.render_frames` for a run's config.

    ``poses``/``shapes`` are e.g. ``Trainer.greedy_rollout()``'s; ``options`` go to
    ``render_frames`` (``width``, ``height``, ``camera``, ``max_frames``, ``trail``).
    """
    return render_frames(
        config.robot.spec,
        config.robot.units,
        poses,
        shapes,
        goal=config.task.goal,
        goal_radius=config.task.goal_radius,
        **options,
    )
