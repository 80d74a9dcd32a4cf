"""Pictures of the snake: planar body outlines, TinyRenderer frames and animated GIFs.

:func:`body_segments` is pure planar kinematics (no pybullet), for matplotlib
plots.  :class:`SceneRenderer` owns one PyBullet DIRECT client that is never
stepped: it holds a ground, the snake and an optional goal disc, poses the
snake kinematically (``resetBasePositionAndOrientation`` + ``resetJointState``)
and draws it with the CPU ``ER_TINY_RENDERER``, so it needs no GUI, display or
GPU.  The cached backend has no live scene at all, and the continuous backend's
world is left untouched by rendering.  :func:`render_frames` turns a recorded
trajectory into frames and :func:`write_gif` writes them with imageio.  Where
the camera looks is :mod:`snake_bullet.render.cameras` (plain geometry).

Pose convention (``docs/physics.md``): the head pose ``(x, y, yaw)`` is the
centre of ``link_0`` and the direction it points; joint ``n`` sits one link
length behind link ``n-1``'s front end and turns link ``n`` by ``θn`` about +z;
each link's body trails along −x of its frame.
"""

from __future__ import annotations

import itertools
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose, body_points
from snake_bullet.render.cameras import (
    CAMERAS,
    Camera,
    Point,
    Segment,
    area_around,
    follow_camera,
    goal_points,
    grid_spacing,
    overview_camera,
)
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.client import ClientOwner, quiet_stdout
from snake_bullet.storage import atomic_write_bytes

#: Small frames keep GIFs at a few hundred kB and TinyRenderer at a few ms a frame.
DEFAULT_SIZE = (240, 180)
#: Frames a GIF or a rendered rollout keeps at most (evenly subsampled, ends kept).
MAX_FRAMES = 120
#: Largest frame side (pixels): a 4096 x 4096 RGBA frame is 64 MiB; ``width=10**9``
#: would ask TinyRenderer for exabytes.
MAX_FRAME_SIDE = 4096

#: The pegs of a peg field: dark grey, so the body stays readable in front of them.
PEG_RGBA = (0.3, 0.3, 0.32, 1.0)
GOAL_RGBA = (0.2, 0.75, 0.3, 1.0)
TRAIL_RGBA = (0.95, 0.75, 0.2, 1.0)
GROUND_RGBA = (0.93, 0.93, 0.9, 1.0)
GRID_RGBA = (0.7, 0.7, 0.66, 1.0)


def check_frame_size(width: object, height: object) -> None:
    """Refuse a frame side that is not an integer in 8..:data:`MAX_FRAME_SIDE` pixels."""
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 8:
            raise ConfigError(expected(f"render {name}", "an integer >= 8 pixels", value))
        if value > MAX_FRAME_SIDE:
            raise ConfigError(expected(f"render {name}", f"at most {MAX_FRAME_SIDE} pixels", value))


# -- planar kinematics ----------------------------------------------------------------
def body_segments(
    head_pose: Sequence[float], angles_deg: Sequence[float], link_length: float
) -> list[Segment]:
    """Front and back end of every link, head first: ``N + 1`` segments in the plane."""
    x, y, yaw = (float(v) for v in head_pose)
    points = body_points((x, y, yaw), angles_deg, link_length)
    return list(itertools.pairwise(points))


def subsample_indices(count: int, max_frames: int = MAX_FRAMES) -> list[int]:
    """At most ``max_frames`` evenly spaced indices into ``range(count)``, first and last kept."""
    if max_frames < 2:
        raise ConfigError(expected("max_frames", "an integer >= 2", max_frames))
    if count <= max_frames:
        return list(range(count))
    return sorted({round(i * (count - 1) / (max_frames - 1)) for i in range(max_frames)})


# -- the render scene -------------------------------------------------------------------
class SceneRenderer(ClientOwner):
    """One never-stepped PyBullet client: ground, snake, goal disc and head trail.

    ``area`` bounds the grid lines (every ``grid`` metres); ``pixel`` is the
    expected metres per pixel, which keeps lines and trail markers at least about
    a pixel wide in a wide view (see :meth:`Camera.pixel_size`).
    """

    _kind = "SceneRenderer"

    def __init__(
        self,
        spec: UnitSpec,
        units: int,
        *,
        goal: Point | None = None,
        goal_radius: float = 0.5,
        width: int = DEFAULT_SIZE[0],
        height: int = DEFAULT_SIZE[1],
        area: tuple[float, float, float, float] = (-6.0, 6.0, -6.0, 6.0),
        grid: float = 1.0,
        pixel: float = 0.02,
    ) -> None:
        from snake_bullet.robot.generator import urdf_text, validate_units
        from snake_bullet.sim.client import pybullet

        check_frame_size(width, height)
        self.units = validate_units(units)
        self.spec, self.width, self.height = spec, width, height
        self.goal, self.goal_radius = goal, goal_radius
        self._pb = pybullet
        self._client = self._connect()
        self._pixel = pixel
        try:
            self._build(urdf_text(spec, self.units), area, grid)
        except BaseException:
            self.close()
            raise
        self._trail: list[int] = []
        self._trail_points: list[Point] = []
        self._trail_shape: int | None = None

    def _connect(self) -> Any:
        """The client the scene lives in: a headless one (the GUI viewer opens a window)."""
        from snake_bullet.sim.client import connect_direct

        return connect_direct()

    @property
    def aspect(self) -> float:
        return self.width / self.height

    @property
    def client(self) -> Any:
        if self._client is None:
            raise ConfigError("this SceneRenderer is closed")
        return self._client

    def _visual_body(self, position: Sequence[float], **shape: Any) -> int:
        client = self.client
        visual = client.createVisualShape(**shape)
        return client.createMultiBody(
            baseMass=0.0, baseVisualShapeIndex=visual, basePosition=list(position)
        )

    def _build(self, urdf: str, area: tuple[float, float, float, float], grid: float) -> None:
        pb, client = self._pb, self.client
        # Ground: a large flat slab, with grid lines every ``grid`` metres over ``area``
        # so that motion reads in a following camera.  Lines cost render time, so
        # they cover only the area of interest; flat colours keep GIFs small.
        self._visual_body(
            (0.0, 0.0, -0.002),
            shapeType=pb.GEOM_BOX,
            halfExtents=[200.0, 200.0, 0.001],
            rgbaColor=GROUND_RGBA,
        )
        x0, x1, y0, y1 = area
        xs = range(math.ceil(x0 / grid), math.floor(x1 / grid) + 1)
        ys = range(math.ceil(y0 / grid), math.floor(y1 / grid) + 1)
        half_width = max(0.015, 0.6 * self._pixel)  # thinner lines alias into dashes
        for k in xs:
            self._visual_body(
                (k * grid, (y0 + y1) / 2, 0.0),
                shapeType=pb.GEOM_BOX,
                halfExtents=[half_width, (y1 - y0) / 2, 0.0005],
                rgbaColor=GRID_RGBA,
            )
        for k in ys:
            self._visual_body(
                ((x0 + x1) / 2, k * grid, 0.0),
                shapeType=pb.GEOM_BOX,
                halfExtents=[(x1 - x0) / 2, half_width, 0.0005],
                rgbaColor=GRID_RGBA,
            )
        if self.goal is not None:
            gx, gy = self.goal
            self._visual_body(
                (gx, gy, 0.001),
                shapeType=pb.GEOM_CYLINDER,
                radius=self.goal_radius,
                length=0.002,
                rgbaColor=GOAL_RGBA,
            )
            self._visual_body(
                (gx, gy, 0.05),
                shapeType=pb.GEOM_SPHERE,
                radius=0.05,
                rgbaColor=(0.1, 0.45, 0.15, 1.0),
            )
        with tempfile.TemporaryDirectory(prefix="snake_bullet_render_") as tmp:
            path = Path(tmp) / f"snake_{self.units}.urdf"
            path.write_text(urdf, encoding="utf-8")
            with quiet_stdout():
                self.body = client.loadURDF(str(path), [0.0, 0.0, self.spec.radius])
        self._joints = list(range(client.getNumJoints(self.body)))

    def add_pegs(self, pegs: Sequence[tuple[float, float, float]]) -> None:
        """Draw static pegs, ``(x, y, radius)`` each, at the simulated height."""
        from snake_bullet.sim.scene import PEG_HEIGHT_M

        for x, y, radius in pegs:
            self._visual_body(
                (x, y, PEG_HEIGHT_M / 2),
                shapeType=self._pb.GEOM_CYLINDER,
                radius=radius,
                length=PEG_HEIGHT_M,
                rgbaColor=PEG_RGBA,
            )

    # -- posing -------------------------------------------------------------------------
    def set_pose(self, head_pose: Sequence[float], angles_deg: Sequence[float]) -> None:
        """Place the head centre at ``head_pose`` with the given joint angles (degrees)."""
        if len(angles_deg) != self.units:
            raise ConfigError(expected("angles", f"{self.units} joint angles", len(angles_deg)))
        client = self.client
        x, y, yaw = (float(v) for v in head_pose)
        orientation = client.getQuaternionFromEuler((0.0, 0.0, yaw))
        client.resetBasePositionAndOrientation(self.body, (x, y, self.spec.radius), orientation)
        for joint, angle in zip(self._joints, angles_deg, strict=True):
            client.resetJointState(self.body, joint, math.radians(float(angle)), 0.0)

    def add_trail_point(self, point: Point) -> None:
        """Drop a small marker on the ground (the head's path so far); repeats are skipped."""
        pb, client = self._pb, self.client
        point = (float(point[0]), float(point[1]))
        if self._trail_points and self._trail_points[-1] == point:
            return
        self._trail_points.append(point)
        if self._trail_shape is None:
            self._trail_shape = client.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=max(0.025, 1.2 * self._pixel),
                length=0.001,
                rgbaColor=TRAIL_RGBA,
            )
        self._trail.append(
            client.createMultiBody(
                baseMass=0.0,
                baseVisualShapeIndex=self._trail_shape,
                basePosition=[point[0], point[1], 0.0015],
            )
        )

    def clear_trail(self) -> None:
        for body in self._trail:
            self.client.removeBody(body)
        self._trail, self._trail_points = [], []

    def link_centres(self) -> list[Point]:
        """Centre of every link as PyBullet places it (for checking :func:`body_segments`)."""
        client = self.client
        centres = [tuple(client.getBasePositionAndOrientation(self.body)[0][:2])]
        for state in client.getLinkStates(self.body, self._joints, computeForwardKinematics=1):
            centres.append(tuple(state[0][:2]))
        return [(float(x), float(y)) for x, y in centres]

    # -- drawing ------------------------------------------------------------------------
    def image(self, camera: Camera) -> np.ndarray:
        """An ``(height, width, 3)`` uint8 RGB frame from ``camera``."""
        client = self.client
        projection = client.computeProjectionMatrixFOV(
            camera.fov_deg, self.aspect, 0.05, camera.distance * 4.0 + 10.0
        )
        _, _, rgba, _, _ = client.getCameraImage(
            self.width,
            self.height,
            viewMatrix=camera.view_matrix(client),
            projectionMatrix=projection,
            renderer=self._pb.ER_TINY_RENDERER,
            lightDirection=[0.4, -0.6, 1.0],
            shadow=0,
            flags=self._pb.ER_NO_SEGMENTATION_MASK,
        )
        frame = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)
        return np.ascontiguousarray(frame[:, :, :3])

    def segments(self, head_pose: Sequence[float], angles_deg: Sequence[float]) -> list[Segment]:
        return body_segments(head_pose, angles_deg, self.spec.link_length)


# -- trajectories -> frames -> GIF ------------------------------------------------------


def render_frames(
    spec: UnitSpec,
    units: int,
    poses: Sequence[Pose | Sequence[float]],
    shapes: Sequence[Sequence[float]],
    *,
    goal: Point | None = None,
    goal_radius: float = 0.5,
    width: int = DEFAULT_SIZE[0],
    height: int = DEFAULT_SIZE[1],
    camera: str = "overview",
    max_frames: int = MAX_FRAMES,
    trail: bool = True,
) -> list[np.ndarray]:
    """One frame per recorded state (subsampled to ``max_frames``), oldest first.

    ``poses[i]`` is the head pose and ``shapes[i]`` the joint angles (degrees) of
    state ``i``.  ``camera="overview"`` frames the whole path and the goal once;
    ``"follow"`` keeps the body centred.  ``trail`` marks the head's path so far.
    """
    if len(poses) != len(shapes) or not poses:
        raise ConfigError(
            expected("poses and shapes", "equally long, non-empty", (len(poses), len(shapes)))
        )
    if camera not in CAMERAS:
        raise ConfigError(expected("camera", f"one of {CAMERAS}", camera))
    indices = subsample_indices(len(poses), max_frames)
    link = spec.link_length
    bodies = [body_segments(poses[i], shapes[i], link) for i in indices]
    points = [p for segs in bodies for seg in segs for p in seg] + goal_points(goal, goal_radius)
    span = max(1.5, 1.4 * link * (units + 1))
    aspect = width / height
    fixed = overview_camera(points, aspect) if camera == "overview" else None
    pixel = (fixed or follow_camera(bodies[0], aspect, span)).pixel_size(height)
    frames: list[np.ndarray] = []
    with SceneRenderer(
        spec,
        units,
        goal=goal,
        goal_radius=goal_radius,
        width=width,
        height=height,
        area=area_around(points, span if camera == "follow" else 1.0),
        grid=grid_spacing(pixel),
        pixel=pixel,
    ) as scene:
        for i, segs in zip(indices, bodies, strict=True):
            scene.set_pose(poses[i], shapes[i])
            if trail:
                scene.add_trail_point((float(poses[i][0]), float(poses[i][1])))
            frames.append(scene.image(fixed or follow_camera(segs, scene.aspect, span)))
    return frames


def write_gif(
    frames: Sequence[np.ndarray],
    path: str | os.PathLike[str],
    fps: float = 8.0,
    max_frames: int = MAX_FRAMES,
) -> Path:
    """Write ``frames`` as a looping animated GIF (imageio), atomically; returns the path.

    More than ``max_frames`` frames are evenly subsampled (first and last kept),
    so a 400-step rollout stays a small file.
    """
    import imageio.v3 as iio

    if not frames:
        raise ConfigError(expected("frames", "at least one frame", len(frames)))
    if not (isinstance(fps, int | float) and math.isfinite(fps) and fps > 0):
        raise ConfigError(expected("fps", "a number > 0", fps))
    stack = np.stack(
        [np.asarray(frames[i], dtype=np.uint8) for i in subsample_indices(len(frames), max_frames)]
    )
    if stack.ndim != 4 or stack.shape[-1] not in (3, 4):
        raise ConfigError(expected("frames", "(H, W, 3) RGB images", stack.shape[1:]))
    data = iio.imwrite("<bytes>", stack, extension=".gif", duration=1000.0 / fps, loop=0)
    try:
        return atomic_write_bytes(path, data)
    except OSError as exc:
        raise ConfigError(
            expected("GIF path", "a writable file path", str(path)) + f" ({exc.strerror})"
        ) from exc
