"""A batched vector env for the pure tasks on the cached backend: B envs, one compiled call.

``gymnasium.make_vec("SnakeBullet/Reach-v0", num_envs=B,
vectorization_mode="vector_entry_point")`` builds :class:`ReachVectorEnv` (and likewise
Forward-v0, Waypoints-v0).  It builds one single env of the id (so every argument,
config and refusal is the single env's), expands the whole propagation graph and asks
the cached backend every in-limit (node, action) displacement once, into flat arrays:
``successors[node, action]`` (``-1`` past a joint limit) and ``disp[pair] = dx, dy,
dyaw``.  :func:`training.learner.batch.step_batch` then moves all B snakes in one
numba call with the single env's float operations in the single env's order (``poses.compose``,
``encoding.goal_observation`` with CPython 3.11's ``hypot``, ``bin_index``), so each
of its B rows equals a single env's step bit for bit (``tests/test_vector_env.py``).

Autoreset is Gymnasium 1.x's default, ``AutoresetMode.NEXT_STEP``: the step after an
episode ends resets that env (reward 0, not terminated, not truncated; its action is
ignored).  Truncation is the registration's ``max_episode_steps``, as the single env's
TimeLimit wrapper does it (``truncated`` once the step count reaches it, terminated
or not).  ``info`` is cheap: ``{}`` on every step (the outcome of an ended episode is
in ``self.outcome``, an int8 array of :data:`~training.learner.task.OUTCOMES` codes,
-1 while running).

Supported: the paper observation (``obs_mode="paper"``) of Reach, Forward and fixed
Waypoints on the cached backend, for graphs of at most
:data:`~training.learner.assembly.PREFILL_MAX_PAIRS` reachable pairs (N <= 11 from a
straight start).  Random waypoints, the continuous observation, rendering and larger
graphs are refused in one line.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from snake_bullet.errors import ConfigError
from snake_bullet.propagation import reachable_pair_count
from training.envs.family import ForwardEnv, WaypointsEnv
from training.envs.reach import ReachEnv
from training.learner.assembly import PREFILL_MAX_PAIRS
from training.learner.batch import FORWARD, GOALS, step_batch
from training.learner.encoding import bin_index
from training.learner.family import ForwardTask, WaypointsTask


class TaskVectorEnv(VectorEnv):
    """B snakes of one pure task on the cached backend, in one compiled call a step."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012
    env_class: type[ReachEnv] = ReachEnv

    def __init__(
        self, num_envs: int = 1, max_episode_steps: int | None = None, **kwargs: Any
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        for key, allowed in (("obs_mode", "paper"), ("render_mode", None)):
            if kwargs.get(key, allowed) != allowed:
                raise ConfigError(
                    f"{key}: the vector env supports only {allowed!r}, got {kwargs[key]!r}"
                )
        single = self.env_class(**kwargs)
        try:
            self._build(single, num_envs, max_episode_steps)
        finally:
            single.close()

    def _build(self, single: ReachEnv, num_envs: int, max_episode_steps: int | None) -> None:
        config, graph = single.config, single.graph
        task = single.task.task
        if config.backend != "cached":
            raise ConfigError(f"backend: the vector env needs 'cached', got {config.backend!r}")
        if isinstance(task, WaypointsTask) and config.task.waypoints is None:
            raise ConfigError(
                "task.waypoint_count: the vector env runs fixed waypoints only "
                "(random ones: SyncVectorEnv of the single env)"
            )
        root = graph.states[graph.root]
        pairs = reachable_pair_count(root.angles, graph.actions, graph.limit_deg)
        if pairs is None or pairs > PREFILL_MAX_PAIRS:
            raise ConfigError(
                f"robot.units: the vector env holds every reachable pair, at most "
                f"{PREFILL_MAX_PAIRS:,} (N <= 11 from a straight start); got {pairs}"
            )
        n_actions = len(config.task.actions_deg)
        graph.expand_all()
        nodes = len(graph)
        self.successors = np.full((nodes, n_actions), -1, dtype=np.int64)
        self.disp = np.zeros((nodes * n_actions, 3), dtype=np.float64)
        backend = single.task.backend
        for node, row in enumerate(graph.next):
            if row is not None:
                self.successors[node] = row
        for node, action, _ in graph.edges():
            self.disp[node * n_actions + action] = backend.transition(node, action)
        enc = single.encoder
        self.angle_bin = np.array(
            [bin_index(enc.angle_edges, s.angles[0]) for s in graph.states], dtype=np.int64
        )
        t = config.task
        x0, y0, yaw0 = t.start_pose
        self.kind = FORWARD if isinstance(task, ForwardTask) else GOALS
        unit, angle, scale = (0.0, 0.0), 0.0, 0.0
        if isinstance(task, ForwardTask):
            unit, angle, scale = task.unit, task.angle, task.scale
        goals = t.waypoints if isinstance(task, WaypointsTask) else (t.goal,)
        self.goals = np.array(goals if self.kind == GOALS else [(0.0, 0.0)], dtype=np.float64)
        task_params = (t.goal_radius, t.direction_limit_deg, t.reward_goal)
        penalties = (t.penalty_direction, t.penalty_joint)
        self.params = np.array(
            [x0, y0, yaw0, *task_params, *penalties, *unit, angle, scale], dtype=np.float64
        )
        cap = max_episode_steps if max_episode_steps is not None else np.iinfo(np.int64).max
        past = config.encoding.past
        self.sizes = np.array([n_actions, past, n_actions**past, graph.root, cap], np.int64)
        self.d_edges = np.array(enc.distance_edges, dtype=np.float64)
        self.r_edges = np.array(enc.direction_edges, dtype=np.float64)
        self.config = config
        self.num_envs = num_envs
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(single.observation_space, num_envs)
        self.action_space = batch_space(single.action_space, num_envs)
        self.pose = np.zeros((num_envs, 3), dtype=np.float64)
        self.ints = np.zeros((num_envs, 6), dtype=np.int64)
        self.obs = np.zeros((num_envs, 3 + past), dtype=np.int64)
        self.rewards = np.zeros(num_envs, dtype=np.float64)
        self.terminated = np.zeros(num_envs, dtype=np.bool_)
        self.truncated = np.zeros(num_envs, dtype=np.bool_)
        self.outcome = np.full(num_envs, -1, dtype=np.int8)
        self._ready = False

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Every env to its start (the tasks here have deterministic starts; ``seed``
        seeds ``np_random`` only)."""
        super().reset(seed=seed if isinstance(seed, int) or seed is None else seed[0])
        self.ints[:] = 0
        self.ints[:, 5] = 1  # the reset branch of _step, then no step is taken
        self._call(np.zeros(self.num_envs, dtype=np.int64))
        self._ready = True
        return self.obs.copy(), {}

    def _call(self, actions: np.ndarray) -> None:
        step_batch(
            self.kind,
            actions,
            self.pose,
            self.ints,
            self.params,
            self.sizes,
            self.successors,
            self.disp,
            self.angle_bin,
            self.goals,
            self.d_edges,
            self.r_edges,
            self.obs,
            self.rewards,
            self.terminated,
            self.truncated,
            self.outcome,
        )

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._ready:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,) or a.dtype.kind not in "iu":
            raise ConfigError(f"actions: expected {self.num_envs} integers, got shape {a.shape}")
        if a.size and (a.min() < 0 or a.max() >= self.sizes[0]):
            raise ConfigError(f"actions: expected integers in [0, {self.sizes[0]})")
        self._call(a.astype(np.int64, copy=False))
        return (
            self.obs.copy(),
            self.rewards.copy(),
            self.terminated.copy(),
            self.truncated.copy(),
            {},
        )


class ReachVectorEnv(TaskVectorEnv):
    env_class = ReachEnv


class ForwardVectorEnv(TaskVectorEnv):
    env_class = ForwardEnv


class WaypointsVectorEnv(TaskVectorEnv):
    env_class = WaypointsEnv


__all__ = ["ForwardVectorEnv", "ReachVectorEnv", "TaskVectorEnv", "WaypointsVectorEnv"]
