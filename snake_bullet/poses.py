"""Planar rigid motions: the head-frame displacement of one step, and its composition."""

from __future__ import annotations

import math
from collections.abc import Sequence

Pose = tuple[float, float, float]


def wrap_angle(angle: float) -> float:
    """Angle in (−π, π]."""
    wrapped = math.remainder(angle, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def relative(before: Pose, after: Pose) -> Pose:
    """``after`` expressed in the frame of ``before``: (dx, dy, dyaw)."""
    x0, y0, yaw0 = before
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = after[0] - x0, after[1] - y0
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(after[2] - yaw0)


def compose(pose: Pose, delta: Pose) -> Pose:
    """Apply a head-frame displacement to a world pose (inverse of :func:`relative`)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return x + c * delta[0] - s * delta[1], y + s * delta[0] + c * delta[1], yaw + delta[2]


def body_points(
    head: Pose, angles_deg: Sequence[float], link_length: float
) -> list[tuple[float, float]]:
    """Planar outline of the snake from the head pose and joint angles: the head's front
    end, then every joint, then the tail end (N + 2 points)."""
    x, y, heading = head
    half = link_length / 2
    c, s = math.cos(heading), math.sin(heading)
    points = [(x + half * c, y + half * s)]
    rear = (x - half * c, y - half * s)
    points.append(rear)
    for angle in angles_deg:
        heading += math.radians(angle)
        rear = (
            rear[0] - link_length * math.cos(heading),
            rear[1] - link_length * math.sin(heading),
        )
        points.append(rear)
    return points
