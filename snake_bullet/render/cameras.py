"""Where the render camera looks: framing a path, following a body, the grid spacing.

Plain planar geometry (no pybullet): a :class:`Camera` is a look-at point, a
distance and an angle; :meth:`Camera.view_matrix` is the one call into a client.
:mod:`snake_bullet.render.frames` draws with these, and so does the Gymnasium env.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from snake_bullet.errors import ConfigError, expected

Point = tuple[float, float]
Segment = tuple[Point, Point]
#: ``overview`` frames the whole path and the goal once; ``follow`` keeps the body centred.
CAMERAS = ("overview", "follow")


@dataclass(frozen=True)
class Camera:
    """A look-at camera south of ``target``: world +x is right, +y is up in the image."""

    target: Point
    distance: float
    #: Angle above the ground plane (90° is straight down).
    elevation_deg: float = 75.0
    fov_deg: float = 45.0

    def pixel_size(self, height: int) -> float:
        """Metres per pixel at the target, for an image ``height`` pixels high."""
        return 2.0 * self.distance * math.tan(math.radians(self.fov_deg) / 2.0) / height

    def view_matrix(self, client: Any) -> Any:
        el = math.radians(self.elevation_deg)
        tx, ty = self.target
        eye = (tx, ty - self.distance * math.cos(el), self.distance * math.sin(el))
        up = (0.0, math.sin(el), math.cos(el))  # perpendicular to the line of sight
        return client.computeViewMatrix(eye, (tx, ty, 0.0), up)


def grid_spacing(pixel: float, min_pixels: float = 25.0) -> float:
    """The finest of 1, 2, 5, 10, 20, 50 m that is at least ``min_pixels`` wide."""
    for step in (1.0, 2.0, 5.0, 10.0, 20.0):
        if step / pixel >= min_pixels:
            return step
    return 50.0


def _fit_distance(width: float, height: float, aspect: float, fov_deg: float) -> float:
    half = math.tan(math.radians(fov_deg) / 2.0)
    return max(height / (2.0 * half), width / (2.0 * half * aspect))


def overview_camera(
    points: Sequence[Point], aspect: float, margin: float = 0.4, fov_deg: float = 45.0
) -> Camera:
    """A fixed camera that frames every point with ``margin`` metres to spare."""
    if not points:
        raise ConfigError(expected("points", "at least one point to frame", points))
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    width = max(xs) - min(xs) + 2 * margin
    height = max(ys) - min(ys) + 2 * margin
    centre = ((max(xs) + min(xs)) / 2.0, (max(ys) + min(ys)) / 2.0)
    return Camera(centre, _fit_distance(width, height, aspect, fov_deg), fov_deg=fov_deg)


def follow_camera(
    segments: Sequence[Segment], aspect: float, span: float, fov_deg: float = 45.0
) -> Camera:
    """A camera on the body's centroid that shows a ``span`` × ``span`` patch around it."""
    xs = [p[0] for seg in segments for p in seg]
    ys = [p[1] for seg in segments for p in seg]
    centre = (sum(xs) / len(xs), sum(ys) / len(ys))
    return Camera(centre, _fit_distance(span, span, aspect, fov_deg), fov_deg=fov_deg)


def area_around(points: Sequence[Point], pad: float) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` of ``points`` grown by ``pad`` on every side."""
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad


def goal_points(goal: Point | None, radius: float) -> list[Point]:
    if goal is None:
        return []
    gx, gy = goal
    return [(gx - radius, gy - radius), (gx + radius, gy + radius)]
