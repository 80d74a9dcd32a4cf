"""PyBullet's GUI window on the snake: a live view of a body simulated somewhere else.

:class:`GuiViewer` is a :class:`~snake_bullet.render.frames.SceneRenderer` whose client
is a second ``BulletClient``, in GUI mode.  Like the offscreen scene it is never
stepped: each :meth:`GuiViewer.show` places the generated URDF (with its visuals) at a
head pose and joint angles with ``resetBasePositionAndOrientation`` and
``resetJointState``, drops a trail marker, and points the debug visualizer camera at
the head (``resetDebugVisualizerCamera``).  Whatever produced the state (the primitive
memo, or a live world of the continuous backend) is left alone.

``show`` paces itself: it waits until ``period`` seconds have passed since the previous
``show`` and then draws, so frame ``k`` appears ``k × period`` after the first (one
control step per 0.5 s is real time).  ``period = 0`` never waits.

PyBullet allows one GUI window per process, and without a display it ends the whole
process with ``exit(1)`` ("cannot connect to X server"; "Error in gladLoadGLX" without
OpenGL), which no ``except`` can catch.  So :func:`connect_gui` checks first
(:func:`display_problem`) and raises a one-line :class:`~snake_bullet.errors.ConfigError`
before any window.  ``close()`` closes the window; so does ``with``.

The GUI connection lives here, not in :mod:`snake_bullet.sim.client` (which it takes
``pybullet`` from): that module is part of the simulation's sources, hashed into the
primitive-cache key (:mod:`snake_bullet.cache.sources`), and a viewer must not make
every filled cache refill.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, expected
from snake_bullet.render.cameras import Point
from snake_bullet.render.frames import TRAIL_RGBA, SceneRenderer
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.client import BulletClient, pybullet, quiet_stdout

#: The window's size in pixels.
WINDOW = (800, 600)
#: The camera's angle below the horizon (degrees) and its yaw: 0 looks along +y, so
#: world +x is to the right, as in the offscreen frames.
PITCH_DEG = -60.0
YAW_DEG = 0.0
#: Trail markers; once all are down, the oldest moves to the newest point.
TRAIL_MARKERS = 400
#: Where unused trail markers wait, under the ground.
_HIDDEN = (0.0, 0.0, -1.0)


# -- the display ----------------------------------------------------------------------
def display_problem() -> str | None:
    """Why PyBullet's GUI cannot open a window here, or ``None`` when it can.

    On Linux and the BSDs the window is an X11 one: it needs ``DISPLAY``, libX11, an X
    server that accepts the connection (``XOpenDisplay``, so authorisation counts) and
    its GLX extension (OpenGL).  macOS and Windows open native windows and report a
    failure as a ``pybullet.error``, so nothing is probed there.
    """
    if sys.platform == "darwin" or sys.platform.startswith(("win", "cygwin")):
        return None
    display = os.environ.get("DISPLAY", "")
    if not display:
        return "DISPLAY is not set (run on a desktop, or under xvfb-run)"
    x11 = _load_x11()
    if x11 is None:
        return "libX11 is not installed, so no X11 window can open"
    handle = x11.XOpenDisplay(display.encode())
    if not handle:
        return f"cannot connect to the X server at DISPLAY={display}"
    try:
        codes = [ctypes.c_int() for _ in range(3)]
        if not x11.XQueryExtension(handle, b"GLX", *(ctypes.byref(c) for c in codes)):
            return f"the X server at DISPLAY={display} has no GLX (OpenGL) extension"
    finally:
        x11.XCloseDisplay(handle)
    return None


def _load_x11() -> Any:
    for name in ("libX11.so.6", ctypes.util.find_library("X11")):
        if name is None:
            continue
        try:
            x11 = ctypes.CDLL(name)
        except OSError:
            continue
        x11.XOpenDisplay.restype = ctypes.c_void_p
        x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x11.XQueryExtension.restype = ctypes.c_int
        int_p = ctypes.POINTER(ctypes.c_int)
        x11.XQueryExtension.argtypes = [ctypes.c_void_p, ctypes.c_char_p, int_p, int_p, int_p]
        x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        return x11
    return None


def step_period(control_dt: float, speed: float) -> float:
    """Seconds between two drawn control steps at ``speed`` × real time (``inf``: 0)."""
    if isinstance(speed, bool) or not isinstance(speed, int | float) or not speed > 0:
        raise ConfigError(expected("speed", "a number > 0 (inf: never wait)", speed))
    return 0.0 if math.isinf(speed) else float(control_dt) / float(speed)


def require_display() -> None:
    """Raise :class:`ConfigError` (one line) when :func:`display_problem` finds a problem."""
    problem = display_problem()
    if problem is not None:
        raise ConfigError(f"no display for the PyBullet GUI window: {problem}")


def connect_gui(width: int, height: int) -> BulletClient:
    """A new client with PyBullet's GUI window of ``width`` × ``height`` pixels.

    Raises :class:`ConfigError` (one line) before any window when there is no usable
    display, and when this process already has a GUI window: PyBullet allows one.
    """
    require_display()
    # Made in two steps so that a refused connection leaves an object whose ``__del__``
    # sees ``_client = -1`` (it reads the attribute that the failed ``__init__`` never set).
    client = BulletClient.__new__(BulletClient)
    client._client = -1
    try:
        with quiet_stdout():
            client.__init__(
                connection_mode=pybullet.GUI, options=f"--width={width} --height={height}"
            )
        return client
    except pybullet.error as exc:
        if "Only one" in str(exc):
            raise ConfigError(
                "a PyBullet GUI window is already open in this process (PyBullet allows "
                "one); close it first"
            ) from None
        raise ConfigError(f"cannot open the PyBullet GUI window: {exc}") from None


# -- the window -----------------------------------------------------------------------


class GuiViewer(SceneRenderer):
    """A PyBullet GUI window showing one snake, its goal disc and its head's trail.

    ``period`` is the least time (s) between two :meth:`show` calls; ``distance`` is
    the camera's distance to the head (m), by default enough for the whole body.
    """

    _kind = "GuiViewer"

    def __init__(
        self,
        spec: UnitSpec,
        units: int,
        *,
        goal: Point | None = None,
        goal_radius: float = 0.5,
        width: int = WINDOW[0],
        height: int = WINDOW[1],
        area: tuple[float, float, float, float] = (-6.0, 6.0, -6.0, 6.0),
        grid: float = 1.0,
        period: float = 0.0,
        distance: float | None = None,
    ) -> None:
        if (
            isinstance(period, bool)
            or not isinstance(period, int | float)
            or not (math.isfinite(period) and period >= 0)
        ):
            raise ConfigError(expected("period", "a finite number of seconds >= 0", period))
        if distance is not None and not (
            isinstance(distance, int | float) and math.isfinite(distance) and distance > 0
        ):
            raise ConfigError(expected("camera distance", "a number of metres > 0", distance))
        self.period = float(period)
        self._last_show: float | None = None
        self._target: tuple[float, float, float] | None = None
        # Quiet throughout: the window's thread prints its OpenGL vendor to stdout.
        with quiet_stdout():
            super().__init__(
                spec,
                units,
                goal=goal,
                goal_radius=goal_radius,
                width=width,
                height=height,
                area=area,
                grid=grid,
                pixel=0.005,
            )
        body = spec.link_length * (self.units + 1)
        self.distance = float(distance) if distance is not None else max(1.0, 0.6 * body + 0.4)

    def _connect(self) -> Any:
        pb = pybullet
        client = connect_gui(self.width, self.height)
        try:
            for flag in (
                pb.COV_ENABLE_GUI,  # the side panels
                pb.COV_ENABLE_RGB_BUFFER_PREVIEW,
                pb.COV_ENABLE_DEPTH_BUFFER_PREVIEW,
                pb.COV_ENABLE_SEGMENTATION_MARK_PREVIEW,
                pb.COV_ENABLE_RENDERING,  # off while the scene is built, on below
            ):
                client.configureDebugVisualizer(flag, 0)
        except BaseException:
            with quiet_stdout():
                client.disconnect()
            raise
        return client

    def _build(self, urdf: str, area: tuple[float, float, float, float], grid: float) -> None:
        super()._build(urdf, area, grid)
        client, pb = self.client, self._pb
        # The trail: markers made now, in one batch, and moved into place later.  Making
        # a body while the window shows costs about 0.2-0.5 s in software OpenGL.
        shape = client.createVisualShape(
            pb.GEOM_CYLINDER, radius=0.025, length=0.001, rgbaColor=TRAIL_RGBA
        )
        self._markers = list(
            client.createMultiBody(
                baseMass=0.0,
                baseVisualShapeIndex=shape,
                batchPositions=[list(_HIDDEN)] * TRAIL_MARKERS,
            )
        )
        client.configureDebugVisualizer(pb.COV_ENABLE_RENDERING, 1)
        # One OpenGL frame before the caller goes on: the window's thread prints its
        # OpenGL vendor to stdout when it starts drawing, and that stays muted this way.
        client.getCameraImage(8, 8, renderer=pb.ER_BULLET_HARDWARE_OPENGL)

    def add_trail_point(self, point: Point) -> None:
        """Move the next marker to ``point`` (the oldest one once all are in use)."""
        point = (float(point[0]), float(point[1]))
        if self._trail_points and self._trail_points[-1] == point:
            return
        marker = self._markers[len(self._trail_points) % len(self._markers)]
        self._trail_points.append(point)
        self.client.resetBasePositionAndOrientation(
            marker, (point[0], point[1], 0.0015), (0.0, 0.0, 0.0, 1.0)
        )

    def clear_trail(self) -> None:
        for marker in self._markers[: len(self._trail_points)]:
            self.client.resetBasePositionAndOrientation(marker, _HIDDEN, (0.0, 0.0, 0.0, 1.0))
        self._trail_points = []

    def set_pose(self, head_pose: Sequence[float], angles_deg: Sequence[float]) -> None:
        """As :meth:`SceneRenderer.set_pose`, in two commands instead of ``N + 1``: each
        command to a GUI client can wait for the window's next frame."""
        if len(angles_deg) != self.units:
            raise ConfigError(expected("angles", f"{self.units} joint angles", len(angles_deg)))
        client = self.client
        x, y, yaw = (float(v) for v in head_pose)
        orientation = client.getQuaternionFromEuler((0.0, 0.0, yaw))
        client.resetBasePositionAndOrientation(self.body, (x, y, self.spec.radius), orientation)
        client.resetJointStatesMultiDof(
            self.body, self._joints, targetValues=[[math.radians(float(a))] for a in angles_deg]
        )

    # -- drawing ------------------------------------------------------------------------
    def show(self, head_pose: Sequence[float], angles_deg: Sequence[float]) -> None:
        """Wait out ``period``, then draw the body at ``head_pose`` with ``angles_deg``
        (degrees), extend the trail, and centre the camera on the head."""
        self.wait()
        self._last_show = time.monotonic()  # periods run from draw to draw
        x, y = float(head_pose[0]), float(head_pose[1])
        try:
            self.set_pose(head_pose, angles_deg)
            self.add_trail_point((x, y))
            self._target = (x, y, 0.0)
            self.client.resetDebugVisualizerCamera(
                cameraDistance=self.distance,
                cameraYaw=YAW_DEG,
                cameraPitch=PITCH_DEG,
                cameraTargetPosition=list(self._target),
            )
        except self._pb.error as exc:  # the window went away under us
            raise ConfigError(f"the PyBullet GUI window is gone ({exc})") from None

    def wait(self) -> None:
        """Sleep until ``period`` seconds have passed since the last :meth:`show` began
        to draw.  (A command to a GUI client can wait for the window's next frame: under
        Xvfb's software OpenGL a draw takes about 40-250 ms on a busy machine, which
        bounds the rate whatever ``period`` says.)"""
        if self._last_show is None or self.period == 0:
            return
        left = self._last_show + self.period - time.monotonic()
        if left > 0:
            time.sleep(left)

    def window_image(self) -> np.ndarray:
        """What the window shows, as ``(height, width, 3)`` uint8: an OpenGL render from
        the debug visualizer camera's own view and projection matrices."""
        client = self.client
        camera = client.getDebugVisualizerCamera()
        # The window's thread applies a camera reset at its next frame: wait for it, so
        # the image shows the last ``show`` (about one frame; at most 2 s).
        deadline = time.monotonic() + 2.0
        while self._target is not None and time.monotonic() < deadline:
            wanted = (YAW_DEG, PITCH_DEG, self.distance, *self._target)
            shown = (*camera[8:11], *camera[11])
            if max(abs(a - b) for a, b in zip(shown, wanted, strict=True)) < 1e-4:
                break
            time.sleep(0.005)
            camera = client.getDebugVisualizerCamera()
        width, height, view, projection = camera[:4]
        _, _, rgba, _, _ = client.getCameraImage(
            width,
            height,
            viewMatrix=view,
            projectionMatrix=projection,
            renderer=self._pb.ER_BULLET_HARDWARE_OPENGL,
            flags=self._pb.ER_NO_SEGMENTATION_MASK,
        )
        frame = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
        return np.ascontiguousarray(frame[:, :, :3])

    def close(self) -> None:
        """Close the window (idempotent); PyBullet's shutdown chatter on stdout is muted."""
        with quiet_stdout():
            super().close()
