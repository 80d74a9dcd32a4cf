"""``SnakeBullet/Reach-v0``: the paper's goal-reaching task (§6) as a Gymnasium env.

The env is a thin shell around :class:`training.learner.assembly.Episode` on the
paper's :class:`training.learner.task.ReachTask`, the same stepper the trainer's greedy
rollout uses, so rewards, penalties and the
propagation of motion are those of the learner, bit for bit.
"""

from __future__ import annotations

import math
import operator
import sys
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from snake_bullet.errors import ConfigError, expected
from snake_bullet.propagation import MAX_STEPS
from snake_bullet.render.cameras import CAMERAS
from snake_bullet.render.viewer import display_problem, require_display, step_period
from training.learner.assembly import assemble, make_graph
from training.learner.config import TrainConfig
from training.learner.encoding import bin_index
from training.learner.task import OUTCOMES, SUCCESS, TIMEOUT

OBS_MODES = ("paper", "continuous")
#: ``full``: every step's ``info`` has the state, distance, direction, pose, angles and
#: steps besides the reward terms, the outcome and ``is_success``; ``minimal``: only
#: ``is_success``, and the outcome and reward terms on the step that ends an episode,
#: which a vector env copies cheaply (SB3's DummyVecEnv deep-copies every info).
INFO_MODES = ("full", "minimal")
#: Frame size (pixels) of ``rgb_array`` frames and of the ``human`` window.
FRAME_SIZE = (240, 180)
WINDOW_SIZE = (800, 600)
#: The task's own step cap, switched off: truncation belongs to the TimeLimit wrapper.
_NO_CAP = sys.maxsize


def available_render_modes(render_mode: str | None) -> list[str]:
    """The render modes an env can open *here*: ``human`` only where a display is.

    Gymnasium's ``check_env`` makes the env once per mode in the instance's
    ``metadata["render_modes"]``, and on a headless server ``human`` cannot open its
    window; the class's ``metadata`` keeps both, so ``gymnasium.make`` passes
    ``render_mode="human"`` on to the constructor, which refuses it in one line."""
    if render_mode == "human" or display_problem() is None:
        return ["human", "rgb_array"]
    return ["rgb_array"]


class ReachEnv(gymnasium.Env[np.ndarray, np.int64]):
    """A modular snake on flat ground steers its head to a goal disc.

    ## Description
    The paper "Q-learning with propagation of motion" (§6): an ``N``-unit snake
    (``N`` yaw joints, ``N + 1`` links of 0.2 m) lies straight with its head at
    the origin pointing to −x; the goal is a disc of radius 0.5 m at (−3, 3).
    Only the head joint is driven.  Each step (0.5 s of PyBullet physics,
    anisotropic Coulomb friction) changes the head joint's target by ±5°, and
    *propagation of motion* hands every joint the change its front neighbour
    made one step earlier.  The snake slithers; the agent picks when to bend.

    With ``backend="cached"`` a step is an exact rigid displacement looked up in
    (or simulated once into) the primitive memo, which needs the default
    ``coulomb`` friction; ``backend="continuous"`` runs the simulation continuously.

    ## Action Space
    ``Discrete(2)``: ``0`` turns the head joint by −5°, ``1`` by +5°
    (``task.actions_deg``; more actions give a larger ``Discrete``).  Joints
    2..N follow by propagation, never by the agent.

    ## Observation Space
    ``obs_mode="paper"`` (default): the paper's head-only state as
    ``MultiDiscrete([6, 10, 6] + [3] * p)``:

    | index | meaning | values |
    |-------|---------|--------|
    | 0 | goal distance region, 0.5 m bins over [0, 2.5] m | 0..4, 5 = farther |
    | 1 | goal direction relative to the head, 20° bins over [−90°, 90°] | 0..8, 9 = else |
    | 2 | commanded head-joint angle, 10° bins over [−25°, 25°] | 0..4, 5 = else |
    | 3 + k | head action of ``k + 1`` steps ago (``k = 0`` newest) | 0 = none yet, 1 + action |

    Early in an episode fewer than ``p`` actions exist; their slots hold the extra
    symbol 0 ("empty"), so start-up histories never alias full ones (the learner's
    encoder gives them distinct codes for the same reason).  ``info["state"]``
    is the learner's flat state index of the same observation.

    ``obs_mode="continuous"``: ``Box`` of ``3 + N`` float64 values: the goal
    distance (m), sin and cos of the goal direction relative to the heading, and
    the ``N`` commanded joint angles (rad, within ±25°).

    ## Rewards
    +100 (``reward_goal``) on reaching the goal, −50 (``reward_direction``) when
    the goal leaves the head's ±90° field of view, −50 (``reward_joint``) for an
    action that would take any joint beyond ±25° (the snake does not move), and 0
    otherwise.  ``info`` carries the three terms; ``reward`` is their sum.

    ## Starting State
    Deterministic: ``task.start`` and ``task.initial_shape`` of the config
    (straight, head at the origin facing −x).  ``reset(seed=...)`` seeds only
    ``self.np_random``; ``options`` are not used.

    ## Episode End
    ``terminated`` on reaching the goal, or on either penalty
    (``info["outcome"]`` is ``"success"``, ``"penalty_direction"`` or
    ``"penalty_joint"``).  ``truncated`` after ``max_episode_steps`` steps: by
    the TimeLimit wrapper (the registration's 400, the paper task's cap), or by
    the env itself when it is built with ``max_episode_steps`` (then
    ``info["outcome"] == "timeout"``).  ``config.task.max_steps`` is not used;
    pass ``max_episode_steps=config.task.max_steps`` to ``gymnasium.make`` to
    match a run with another cap.

    ## Arguments
    ``None`` keeps the value of ``config`` (by default the paper's
    :class:`~training.learner.config.TrainConfig`).

    | argument | default | description |
    |----------|---------|-------------|
    | ``units`` | 9 | number of units N |
    | ``past`` | 8 | head actions p in the observation |
    | ``goal`` | (−3, 3) | goal centre (m) |
    | ``friction`` | "coulomb" | ``"coulomb"``, or PyBullet's ``"native"`` (continuous only) |
    | ``backend`` | "cached" | ``"cached"`` memo, or ``"continuous"`` (alias ``"full"``) physics |
    | ``max_episode_steps`` | ``None`` | the env's own step cap (<= 100,000), or TimeLimit's |
    | ``obs_mode`` | "paper" | ``"paper"`` or ``"continuous"`` |
    | ``render_mode`` | ``None`` | ``"rgb_array"`` (TinyRenderer, no GUI) or ``"human"`` (GUI) |
    | ``config`` | ``TrainConfig()`` | every other parameter (unit, physics, bins, rewards) |
    | ``cache_dir`` | user cache | where the primitive memo lives |
    | ``camera`` | "overview" | ``"overview"`` (start and goal) or ``"follow"`` (``rgb_array``) |
    | ``width``, ``height`` | 240, 180 | pixels, 8 to 4096 (``human``: the window, 800 × 600) |
    | ``info`` | "full" | or ``"minimal"``: ``is_success``, and terms and outcome at the end |
    | ``speed`` | 1.0 | ``human``: × real time (1.0: a step per 0.5 s); ``inf`` never waits |

    ## Rendering
    ``render_mode="human"`` opens PyBullet's GUI window (a second, never-stepped
    client: :class:`snake_bullet.render.viewer.GuiViewer`), draws the current body on
    every ``reset`` and ``step``, and keeps the camera on the head; ``render()`` draws
    too and returns ``None``.  Without a display the constructor raises a one-line
    ``ConfigError``, and the instance's ``metadata["render_modes"]`` is only
    ``["rgb_array"]`` (:func:`available_render_modes`): Gymnasium's ``check_env`` makes
    the env once per listed mode, so a headless server passes it with its defaults.
    Deferring the display check to the first frame would not help: ``check_env``
    resets the human env, and a human env draws at every reset.  ``close()`` closes
    the window; ``reset()`` after ``close()`` opens what ``close()`` released again.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 2}  # noqa: RUF012
    #: The task of :data:`training.learner.task.TASKS` this env steps (a subclass per task).
    task_name = "reach"

    @classmethod
    def default_config(cls) -> TrainConfig:
        """The run's parameters when no ``config`` is given: the paper's."""
        return TrainConfig()

    def __init__(
        self,
        units: int | None = None,
        past: int | None = None,
        goal: tuple[float, float] | None = None,
        friction: str | None = None,
        backend: str | None = None,
        max_episode_steps: int | None = None,
        obs_mode: str = "paper",
        render_mode: str | None = None,
        config: TrainConfig | None = None,
        cache_dir: str | None = None,
        camera: str = "overview",
        width: int | None = None,
        height: int | None = None,
        info: str = "full",
        speed: float = 1.0,
    ) -> None:
        if obs_mode not in OBS_MODES:
            raise ConfigError(expected("obs_mode", f"one of {OBS_MODES}", obs_mode))
        if info not in INFO_MODES:
            raise ConfigError(expected("info", f"one of {INFO_MODES}", info))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = tuple(self.metadata["render_modes"])
            raise ConfigError(expected("render_mode", f"None or one of {modes}", render_mode))
        if camera not in CAMERAS:
            raise ConfigError(expected("camera", f"one of {CAMERAS}", camera))
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, int)
            or max_episode_steps < 1
        ):
            raise ConfigError(
                expected("max_episode_steps", "None or an integer >= 1", max_episode_steps)
            )
        if max_episode_steps is not None and max_episode_steps > MAX_STEPS:
            raise ConfigError(
                expected("max_episode_steps", f"at most {MAX_STEPS:,}", max_episode_steps)
            )
        from snake_bullet.render.frames import check_frame_size

        size = WINDOW_SIZE if render_mode == "human" else FRAME_SIZE
        width = size[0] if width is None else width
        height = size[1] if height is None else height
        check_frame_size(width, height)  # now, not at the first render()
        overrides: dict[str, Any] = {}
        for key, value in (
            ("robot.units", units),
            ("encoding.past", past),
            ("task.goal", None if goal is None else tuple(float(g) for g in goal)),
            ("physics.friction", friction),
            ("backend", backend),
        ):
            if value is not None:
                overrides[key] = value
        base = config if config is not None else self.default_config()
        if base.task.name != self.task_name:
            raise ConfigError(expected("config.task.name", repr(self.task_name), base.task.name))
        #: The run's parameters.  ``task.max_steps`` is not used: truncation is the
        #: TimeLimit wrapper's or ``max_episode_steps``'s.
        self.config = base.replace(**overrides) if overrides else base
        self.obs_mode, self.render_mode, self.camera = obs_mode, render_mode, camera
        self.info_mode, self.speed = info, speed
        self.width, self.height = width, height
        self._max_steps = max_episode_steps
        self._period = step_period(self.config.physics.control_dt, speed)
        if render_mode == "human":  # before anything is built: one line, never a crash
            require_display()
        self.metadata = {
            **self.metadata,
            "render_modes": available_render_modes(render_mode),
            "render_fps": 1.0 / self.config.physics.control_dt,
        }

        cfg = self.config
        self.spec_unit = cfg.robot.spec
        self.graph = make_graph(cfg)
        self._cache_dir = cache_dir
        self._open_task()
        self._renderer: Any = None
        self._needs_reset = True

        n_actions = self._n_actions = len(cfg.task.actions_deg)
        self.action_space = spaces.Discrete(n_actions)
        enc = cfg.encoding
        if obs_mode == "paper":
            nvec = [enc.distance_regions, enc.direction_regions, enc.angle_regions]
            nvec += [n_actions + 1] * enc.past
            self.observation_space = spaces.MultiDiscrete(np.array(nvec, dtype=np.int64))
        else:
            limit = math.radians(cfg.task.joint_limit_deg)
            n = cfg.robot.units
            low = np.array([0.0, -1.0, -1.0] + [-limit] * n, dtype=np.float64)
            high = np.array([np.inf, 1.0, 1.0] + [limit] * n, dtype=np.float64)
            self.observation_space = spaces.Box(low, high, dtype=np.float64)

    def _open_task(self) -> None:
        """The task and its backend (again after :meth:`close`, which released them)."""
        parts = assemble(self.config.fixed_task(), graph=self.graph, cache_dir=self._cache_dir)
        self.encoder = parts.encoder
        try:
            # The task never times out by itself: truncation is the wrapper's, or ours.
            self.task = parts.episode(max_steps=_NO_CAP, rng=self.np_random)
        except BaseException:
            parts.close()
            raise

    # -- observations -------------------------------------------------------------------
    def history_slots(self) -> list[int]:
        """The last ``p`` actions, newest first, as ``1 + index`` (0 = not taken yet)."""
        recent = self.encoder.history.recent(*self.task.history)
        return [a + 1 for a in recent] + [0] * (self.config.encoding.past - len(recent))

    def _obs(self, distance: float, direction: float) -> np.ndarray:
        if self.obs_mode == "paper":
            enc = self.encoder
            bins = [
                bin_index(enc.distance_edges, distance),
                bin_index(enc.direction_edges, direction),
                bin_index(enc.angle_edges, self.task.angles[0]),
            ]
            return np.array(bins + self.history_slots(), dtype=np.int64)
        rad = math.radians(direction)
        angles = [math.radians(a) for a in self.task.angles]
        return np.array([distance, math.sin(rad), math.cos(rad), *angles], dtype=np.float64)

    def _info(
        self, terms: dict[str, float], outcome: int | None, distance: float, direction: float
    ) -> dict[str, Any]:
        """A new dict every step (vector envs add keys to it).  ``minimal``: only
        ``is_success``, plus the outcome and the reward terms on a step that ends the
        episode (on every other step the terms are all 0: each nonzero reward ends it)."""
        success = outcome == SUCCESS
        if self.info_mode == "minimal" and outcome is None and not any(terms.values()):
            return {"is_success": success}
        info: dict[str, Any] = {
            "reward_goal": terms["goal"],
            "reward_direction": terms["direction"],
            "reward_joint": terms["joint"],
            "outcome": None if outcome is None else OUTCOMES[outcome],
            "is_success": success,
        }
        if "forward" in terms:  # the forward task's progress reward
            info["reward_forward"] = terms["forward"]
        if self.info_mode == "full":
            info["state"] = self.task.state()
            info["distance"] = distance
            info["direction_deg"] = direction
            info["pose"] = self.task.pose
            info["angles"] = self.task.angles
            info["steps"] = self.task.steps
            reached = getattr(self.task.task, "reached", None)
            if reached is not None:  # the waypoints task
                info["waypoints_reached"] = reached
        return info

    # -- the Gymnasium API --------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if self.task is None:  # closed: open what close() released
            self._open_task()
        else:
            self.task.rng = self.np_random  # a task's random start (waypoints) is the seed's
            self.task.reset()
        self._needs_reset = False
        if self._renderer is not None:
            self._renderer.clear_trail()
        if self.render_mode == "human":
            self.render()
        zero = {"goal": 0.0, "direction": 0.0, "joint": 0.0}
        distance, direction = self.task.observation()
        return self._obs(distance, direction), self._info(zero, None, distance, direction)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise ResetNeeded("call reset() before step(), and again after an episode ends")
        try:  # the common case (a Python or numpy integer) without Discrete.contains
            index = operator.index(action)
        except TypeError:
            index = -1
        if not 0 <= index < self._n_actions and not self.action_space.contains(action):
            raise ConfigError(expected("action", f"an element of {self.action_space}", action))
        result = self.task.step(int(action))
        terminated = result.outcome is not None
        truncated = (
            not terminated and self._max_steps is not None and self.task.steps >= self._max_steps
        )
        outcome = TIMEOUT if truncated else result.outcome
        if terminated or truncated:
            self._needs_reset = True
        if self.render_mode == "human":
            self.render()
        distance, direction = self.task.observation()
        return (
            self._obs(distance, direction),
            float(result.reward),
            terminated,
            truncated,
            self._info(result.terms, outcome, distance, direction),
        )

    # -- rendering ----------------------------------------------------------------------
    def _scene(self) -> Any:
        if self._renderer is None:
            from snake_bullet.render.cameras import (
                area_around,
                goal_points,
                grid_spacing,
                overview_camera,
            )
            from snake_bullet.render.frames import SceneRenderer, body_segments

            cfg = self.config
            r = cfg.task.goal_radius
            start = body_segments(
                cfg.task.start_pose, cfg.task.shape(cfg.robot.units), self.spec_unit.link_length
            )
            goal, points = self._marks()
            self._frame_points = [p for seg in start for p in seg] + points
            self._frame_points += goal_points(goal, r)
            common: dict[str, Any] = {
                "goal": goal,
                "goal_radius": r,
                "width": self.width,
                "height": self.height,
                "area": area_around(self._frame_points, 3.0),
            }
            if self.render_mode == "human":
                from snake_bullet.render.viewer import GuiViewer

                self._renderer = GuiViewer(
                    self.spec_unit, cfg.robot.units, period=self._period, **common
                )
            else:
                view = overview_camera(self._frame_points, self.width / self.height, margin=0.6)
                pixel = view.pixel_size(self.height) if self.camera == "overview" else 0.02
                self._renderer = SceneRenderer(
                    self.spec_unit,
                    cfg.robot.units,
                    grid=grid_spacing(pixel),
                    pixel=pixel,
                    **common,
                )
        return self._renderer

    def _marks(self) -> tuple[tuple[float, float] | None, list[tuple[float, float]]]:
        """The goal disc to draw (or ``None``) and further points the overview frames."""
        return self.config.task.goal, []

    @property
    def viewer(self) -> Any:
        """The ``human`` mode's :class:`~snake_bullet.render.viewer.GuiViewer` (its
        window), or ``None`` before the first draw, after ``close()`` and in other modes."""
        return self._renderer if self.render_mode == "human" else None

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``(height, width, 3)`` uint8 frame of the current state.
        ``human``: draw it in the window (paced to ``speed`` × real time); ``None``."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "ReachEnv.render() called without a render_mode; "
                'pass render_mode="rgb_array" (or "human") to gymnasium.make'
            )
            return None
        if self.task is None:
            raise ResetNeeded("this env is closed: call reset() before render()")
        from snake_bullet.render.cameras import follow_camera, overview_camera

        scene = self._scene()
        measured = self.task.backend.measured_body()
        if measured is not None:  # the continuous backend: draw the live, measured body
            pose, angles = measured
        else:
            pose, angles = self.task.pose, list(self.task.angles)
        if self.render_mode == "human":
            scene.show(pose, angles)
            return None
        scene.set_pose(pose, angles)
        scene.add_trail_point((pose[0], pose[1]))
        segments = scene.segments(pose, angles)
        if self.camera == "overview":
            view = overview_camera(self._frame_points, scene.aspect, margin=0.6)
        else:
            body = self.spec_unit.link_length * (self.config.robot.units + 1)
            view = follow_camera(segments, scene.aspect, max(1.5, 1.4 * body))
        return scene.image(view)

    def close(self) -> None:
        """Close the window or the offscreen scene and the backend (saving the memo);
        idempotent.  A later ``reset()`` opens them again."""
        renderer, self._renderer = getattr(self, "_renderer", None), None
        task = getattr(self, "task", None)
        self.task = None  # type: ignore[assignment]
        self._needs_reset = True
        try:
            if renderer is not None:
                renderer.close()
        finally:
            if task is not None:
                task.backend.close()
        super().close()
