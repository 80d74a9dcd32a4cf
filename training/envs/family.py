"""``SnakeBullet/Forward-v0``, ``SnakeBullet/Waypoints-v0`` and ``SnakeBullet/Pegs-v0``:
the task family as Gymnasium envs.

One env over any task: :class:`~training.envs.reach.ReachEnv` steps whatever task its
config names through :class:`~training.learner.assembly.Episode`, so each env here is
that class with its task's name, default config (``training/configs/<task>.toml``),
docstring and drawing.  Spaces, arguments, rendering and ``info`` modes are Reach-v0's
(its docstring); what differs is below and in docs/tasks.md.
"""

from __future__ import annotations

from typing import Any

from training.envs.reach import ReachEnv
from training.learner.config import CONFIG_DIR, TrainConfig, load_config
from training.learner.family import forward_unit


class ForwardEnv(ReachEnv):
    """The snake travels as far as it can along a fixed direction.

    ## Observation Space
    Reach-v0's: ``MultiDiscrete([6, 10, 6] + [3] * p)``.  Index 0 (the distance region)
    is always 0: the task has no target distance; index 1 bins the *direction* to travel
    relative to the heading (20° bins over ±90°, 9 = beyond), index 2 the head angle,
    then the past ``p`` actions.  ``obs_mode="continuous"``: distance 0, sin and cos of
    the relative direction, the ``N`` joint angles.

    ## Rewards
    ``forward_reward_per_m`` (100) × the head's progress (m) along ``task.direction``
    on every step (negative when it goes back); −50 for an action past a joint limit
    (terminates).  No goal, no direction penalty.  ``info["reward_forward"]``.

    ## Episode End
    Truncated at the registration's 100 steps (``task.max_steps`` of
    ``training/configs/forward.toml``); terminated only by the joint penalty.
    """

    task_name = "forward"

    @classmethod
    def default_config(cls) -> TrainConfig:
        return load_config(CONFIG_DIR / "forward.toml")

    def _marks(self) -> tuple[tuple[float, float] | None, list[tuple[float, float]]]:
        x, y, _ = self.config.task.start_pose
        ux, uy = forward_unit(self.config)
        return None, [(x + 3.0 * ux, y + 3.0 * uy)]


class WaypointsEnv(ReachEnv):
    """The head visits a sequence of goal discs, one shown at a time.

    ## Observation Space
    Reach-v0's, with the *current* waypoint as the goal: its distance and direction
    bins, the head angle, the past ``p`` actions.

    ## Rewards
    +100 (``reward_goal``) per waypoint reached within ``goal_radius``; −50 when the
    current waypoint leaves the ±90° field of view, −50 for an action past a joint
    limit (both terminate).  ``info["waypoints_reached"]`` (``info="full"``).

    ## Starting State
    ``task.waypoints`` (default: the square of ``training/configs/waypoints.toml``), or,
    with ``task.waypoint_count``, random waypoints drawn at every ``reset`` from
    ``self.np_random``: ``reset(seed=s)`` fixes the sequence.

    ## Episode End
    Terminated with ``"success"`` at the last waypoint, or by a penalty; truncated at
    the registration's 400 steps.
    """

    task_name = "waypoints"

    @classmethod
    def default_config(cls) -> TrainConfig:
        return load_config(CONFIG_DIR / "waypoints.toml")

    def _marks(self) -> tuple[tuple[float, float] | None, list[tuple[float, float]]]:
        task = self.config.task
        if task.waypoints is not None:
            return task.waypoints[0], list(task.waypoints)
        x, y, _ = task.start_pose
        reach = task.spacing_m * (task.waypoint_count or 0)
        return None, [(x - reach, y - reach), (x + reach, y + reach)]


class PegsEnv(ReachEnv):
    """The paper's goal reaching among static pegs, simulated continuously.

    ## Observation Space, Rewards, Episode End
    Reach-v0's: the goal (-3, 3), its disc, rewards and penalties; truncated at 400 steps.

    ## Physics
    ``backend="continuous"`` (``training/configs/pegs.toml``), on PyBullet by default
    (``config`` with ``physics.engine = "mujoco"`` for MuJoCo); ``backend="cached"`` is
    refused in one line: a step among pegs depends on where the body is.  The pegs are
    frictionless static cylinders (docs/tasks.md#pegs); a step costs a simulated control
    step (tens of ms on PyBullet).  ``rgb_array`` and ``human`` draw the pegs.
    """

    task_name = "pegs"

    @classmethod
    def default_config(cls) -> TrainConfig:
        return load_config(CONFIG_DIR / "pegs.toml")

    def _scene(self) -> Any:
        fresh = self._renderer is None
        renderer = super()._scene()
        if fresh:
            renderer.add_pegs(self.config.task.pegs or ())
        return renderer

    def _marks(self) -> tuple[tuple[float, float] | None, list[tuple[float, float]]]:
        pegs = self.config.task.pegs or ()
        return self.config.task.goal, [(x, y) for x, y, _ in pegs]


__all__ = ["ForwardEnv", "PegsEnv", "WaypointsEnv"]
