"""The peg field of the ``pegs`` task: ``task.pegs`` checked at load, and the start pose
kept clear of it.

Why a module of its own: the checks need the body (a peg may not overlap the snake at
its start, which depends on N, the unit and the start shape), so they run in
``TrainConfig.__post_init__``, before any physics, while the rules of the task live in
:mod:`training.learner.family`.  Every refusal is one line naming ``task.pegs[i]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.scene import MAX_PEGS, Peg, Scene

PegRow = tuple[float, float, float]


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(expected(name, "a finite number", value))
    return float(value)


def check_pegs(raw: object, arena_half_width: float) -> tuple[PegRow, ...]:
    """``task.pegs`` as (x, y, radius) rows: a list of at most :data:`MAX_PEGS`, each
    finite, inside the arena, with a radius > 0 (an empty list is flat ground)."""
    if not isinstance(raw, tuple | list):
        raise ConfigError(expected("task.pegs", "a list of [x, y, radius]", raw))
    if len(raw) > MAX_PEGS:
        raise ConfigError(expected("task.pegs", f"at most {MAX_PEGS} pegs", len(raw)))
    rows = []
    for i, row in enumerate(raw):
        name = f"task.pegs[{i}]"
        if not isinstance(row, tuple | list) or len(row) != 3:
            raise ConfigError(expected(name, "[x, y, radius]", row))
        x, y, radius = (_number(name, v) for v in row)
        if radius <= 0:
            raise ConfigError(expected(f"{name} radius", "> 0 m", radius))
        if max(abs(x), abs(y)) > arena_half_width:
            raise ConfigError(expected(name, f"within the arena ±{arena_half_width:g} m", row))
        rows.append((x, y, radius))
    return tuple(rows)


def scene_of(rows: Sequence[PegRow]) -> Scene:
    return Scene(tuple(Peg(x, y, r) for x, y, r in rows))


def link_axes(spec: UnitSpec, start: Pose, shape_deg: Sequence[float]) -> list[Pose]:
    """Centre and heading of every link at the start (head first): joint n sits at the
    rear end of link n − 1 and turns link n by θ_n (the worlds' kinematics)."""
    x, y, yaw = start
    half = spec.link_length / 2
    links = [(x, y, yaw)]
    for angle in shape_deg:
        jx, jy = x - half * math.cos(yaw), y - half * math.sin(yaw)
        yaw += math.radians(angle)
        x, y = jx - half * math.cos(yaw), jy - half * math.sin(yaw)
        links.append((x, y, yaw))
    return links


def check_clear_of_start(
    rows: Sequence[PegRow], spec: UnitSpec, start: Pose, shape_deg: Sequence[float]
) -> None:
    """Refuse a peg that touches the body at its start pose (the links as cylinders of
    the unit's radius about their axis segments)."""
    half = spec.link_length / 2
    axes = link_axes(spec, start, shape_deg)
    for i, (px, py, radius) in enumerate(rows):
        for n, (x, y, yaw) in enumerate(axes):
            ux, uy = math.cos(yaw), math.sin(yaw)
            t = max(-half, min(half, (px - x) * ux + (py - y) * uy))
            gap = math.hypot(px - x - t * ux, py - y - t * uy) - radius - spec.radius
            if gap < 0:
                raise ConfigError(
                    f"task.pegs[{i}]: expected clear of the body at task.start, got a peg "
                    f"overlapping link {n} by {-gap:.3g} m"
                )
