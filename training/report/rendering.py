"""Pictures of a run: the physics layer's renderer driven by a run's config.

:mod:`snake_bullet.render.frames` and :mod:`snake_bullet.render.viewer` know bodies
and scenes, not configs; this adapter reads the unit, N, goal and goal radius from a
:class:`TrainConfig`, so the physics layer never imports the learning layer.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose
from snake_bullet.render import viewer
from snake_bullet.render.cameras import area_around, goal_points
from snake_bullet.render.frames import render_frames
from training.learner.config import TrainConfig

#: How many control steps the GUI window keeps showing the last state before it closes.
HOLD_STEPS = 4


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


def watch_rollout(
    config: TrainConfig,
    poses: Sequence[Pose | Sequence[float]],
    shapes: Sequence[Sequence[float]],
    *,
    speed: float = 1.0,
) -> None:
    """Play a recorded trajectory in PyBullet's GUI window, then close the window.

    State ``i`` (head pose ``poses[i]``, joint angles ``shapes[i]`` in degrees) appears
    ``i × control_dt / speed`` seconds after the first, so ``speed = 1`` is real time
    (one control step per 0.5 s) and ``inf`` never waits; the last state stays
    :data:`HOLD_STEPS` steps longer.  Raises a one-line ``ConfigError`` before any
    window without a display.
    """
    period = viewer.step_period(config.physics.control_dt, speed)
    viewer.require_display()
    if len(poses) != len(shapes) or not poses:
        raise ConfigError(
            expected("poses and shapes", "equally long, non-empty", (len(poses), len(shapes)))
        )
    points = [(float(p[0]), float(p[1])) for p in poses]
    points += goal_points(config.task.goal, config.task.goal_radius)
    span = config.robot.spec.link_length * (config.robot.units + 1) + 1.0
    with viewer.GuiViewer(
        config.robot.spec,
        config.robot.units,
        goal=config.task.goal,
        goal_radius=config.task.goal_radius,
        area=area_around(points, span),
        period=period,
    ) as window:
        for pose, shape in zip(poses, shapes, strict=True):
            window.show(pose, shape)
        time.sleep(HOLD_STEPS * period)
