"""The "original" method of eqs. (8)–(9): whole-body Q-learning, for the baselines.

The state is every joint's angle region (the head's bins, one per joint) and the
head-position regions; an action is one Δ ∈ ``task.actions_deg`` for *every*
joint (``A^N`` actions), with no propagation.  Any ``(shape, target)`` pair can
occur, so primitives come straight from
:meth:`snake_bullet.cache.memo.PrimitiveCache.get`, simulated on a miss, in a
cache of their own (``<cache>/whole-body``).  Limited to N ≤ 4.  Its moves are not
propagation-graph steps, so it steps its own body rather than an
:class:`~training.learner.assembly.Episode`.  A move is judged
by the task's own rules (:func:`training.learner.task.judge`).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import compose
from snake_bullet.sim.lifecycle import ClosesOnExit
from training.learner.config import TrainConfig
from training.learner.encoding import bin_index, goal_observation
from training.learner.metrics import History
from training.learner.policy import boltzmann_choice
from training.learner.qtable import QTable
from training.learner.task import OUTCOMES, TIMEOUT, joint_blocked, judge, timed_out
from training.learners.base import load_qtable

#: The whole-body learner's primitives grow as 11^N · 2^N: beyond 4 it cannot be filled.
MAX_WHOLE_BODY_UNITS = 4
WHOLE_BODY_CACHE = "whole-body"
QTABLE_FILE = "qtable.npz"


class WholeBodyLearner(ClosesOnExit):
    """Eqs. (8)–(9): state = every joint's angle region + head position; A^N joint actions."""

    name = "whole-body"

    def __init__(self, config: TrainConfig, cache_dir: str | None = None) -> None:
        from snake_bullet.cache.memo import PrimitiveCache
        from snake_bullet.storage import default_cache_dir

        units = config.robot.units
        if units > MAX_WHOLE_BODY_UNITS:
            raise ConfigError(
                expected(
                    "whole-body units",
                    f"<= {MAX_WHOLE_BODY_UNITS} (the table and the "
                    f"primitives grow as 6^N·2^N and 11^N·2^N)",
                    units,
                )
            )
        self.config, self.task, self.units = config, config.task, units
        enc = config.encoding
        self.d_edges, self.r_edges = tuple(enc.distance_edges), tuple(enc.direction_edges)
        self.a_edges = tuple(enc.angle_edges)
        self.n_dir, self.n_ang = enc.direction_regions, enc.angle_regions
        self.deltas = list(itertools.product(config.task.actions_deg, repeat=units))
        self.n_states = enc.distance_regions * enc.direction_regions * enc.angle_regions**units
        self.qtable = QTable(self.n_states, len(self.deltas), config.learning.qtable_budget_mb)
        root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.cache = PrimitiveCache(config.body, root / WHOLE_BODY_CACHE)
        self.rng = np.random.Generator(np.random.PCG64(config.learning.seed))
        self.history = History()
        self.sim_s = 0.0

    @property
    def primitives_simulated(self) -> int:
        return self.cache.misses

    def close(self) -> None:
        self.cache.save()
        self.cache.close()

    def state(self, pose: tuple[float, float, float], shape: Sequence[int]) -> int:
        distance, direction = goal_observation(*pose, self.task.goal)
        s = bin_index(self.d_edges, distance) * self.n_dir + bin_index(self.r_edges, direction)
        for angle in shape:
            s = s * self.n_ang + bin_index(self.a_edges, angle)
        return s

    def step(
        self, pose: tuple[float, float, float], shape: tuple[int, ...], action: int, steps: int
    ) -> tuple[tuple[float, float, float], tuple[int, ...], float, int | None]:
        """One control step: ``(pose, shape, reward, outcome or None)``."""
        task = self.task
        target = tuple(a + d for a, d in zip(shape, self.deltas[action], strict=True))
        if any(abs(a) > task.joint_limit_deg for a in target):
            blocked = joint_blocked(task)
            return pose, shape, blocked.reward, blocked.outcome
        misses = self.cache.misses
        t0 = time.perf_counter()
        delta = self.cache.get(shape, target)
        if self.cache.misses != misses:
            self.sim_s += time.perf_counter() - t0
        pose = compose(pose, delta)
        result = judge(task, pose)
        if result.outcome is None and steps >= task.max_steps:
            result = timed_out()
        return pose, target, result.reward, result.outcome

    def run_trials(self, count: int) -> None:
        learning, q = self.config.learning, self.qtable
        n_actions = len(self.deltas)
        start_shape = self.task.shape(self.units)
        for _ in range(count):
            pose, shape, steps = self.task.start_pose, start_shape, 0
            s = self.state(pose, shape)
            outcome: int | None = None
            ret = 0.0
            while outcome is None:
                steps += 1
                a = boltzmann_choice(q.row(s), learning.temperature, float(self.rng.random()))
                pose, shape, r, outcome = self.step(pose, shape, a, steps)
                ret += r
                i = s * n_actions + a
                if outcome in (None, TIMEOUT):
                    s2 = self.state(pose, shape)
                    target = r + learning.gamma * max(q.row(s2))
                else:
                    s2, target = s, r
                q.values[i] += learning.alpha * (target - q.values[i])
                s = s2
            self.history.add(outcome, steps, ret)

    def fit(self, budget: int | None = None) -> WholeBodyLearner:
        self.run_trials(self.config.learning.trials if budget is None else budget)
        return self

    def act(self, observation: int) -> int:
        return self.qtable.greedy(observation)

    def save(self, directory: Path) -> None:
        self.qtable.save(Path(directory) / QTABLE_FILE)

    @classmethod
    def load(
        cls, directory: Path, config: TrainConfig, cache_dir: str | None = None
    ) -> WholeBodyLearner:
        learner = cls(config, cache_dir=cache_dir)
        learner.qtable = load_qtable(directory, config, QTABLE_FILE)
        return learner

    def greedy_rollout(self) -> dict[str, Any]:
        pose, shape = self.task.start_pose, self.task.shape(self.units)
        outcome: int | None = None
        steps = 0
        while outcome is None:
            steps += 1
            pose, shape, _, outcome = self.step(
                pose, shape, self.qtable.greedy(self.state(pose, shape)), steps
            )
        return {"outcome": OUTCOMES[outcome], "steps": steps}
