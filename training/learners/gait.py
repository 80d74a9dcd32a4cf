"""The designed steered gait: a hand-written head controller on the paper's task.

The head angle runs a triangle wave of amplitude A around a centre c in action
steps, propagated down the body as usual; the centre steers:
``c = clip(-gain · d̄, ±c_max)``, d̄ the goal direction (degrees, head frame)
averaged over the last period.  Positive joint angles turn the body clockwise
(yaw decreases) with the default unit, so a goal to the right (d̄ < 0) shifts c
up.  Trials are :class:`training.learner.assembly.Episode` trials of the config's task:
the learner's rules.  Nothing is learned: :meth:`GaitLearner.fit` does nothing.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from snake_bullet.errors import ConfigError, expected
from snake_bullet.sim.lifecycle import ClosesOnExit
from snake_bullet.storage import atomic_write_text
from training.learner.assembly import Assembly, assemble
from training.learner.config import TrainConfig
from training.learner.metrics import History
from training.learner.task import OUTCOMES, TIMEOUT


@dataclass(frozen=True)
class GaitParams:
    """Triangle head wave (amplitude, degrees) with a steering offset of its centre."""

    amplitude_deg: int = 20
    steer_gain: float = 0.2
    max_offset_deg: int = 10

    def __post_init__(self) -> None:
        if self.amplitude_deg <= 0 or self.max_offset_deg < 0:
            raise ConfigError(expected("gait amplitude / offset", "> 0 / >= 0", self))
        if not math.isfinite(self.steer_gain):
            raise ConfigError(expected("gait steer_gain", "a finite number", self.steer_gain))


class DesignedGait:
    """Head controller: next action index from the goal direction history."""

    def __init__(self, config: TrainConfig, params: GaitParams) -> None:
        actions = config.task.actions_deg
        if len(actions) != 2 or actions[0] != -actions[1]:
            raise ConfigError(
                expected("task.actions_deg for the designed gait", "(-d, +d)", actions)
            )
        self.step = abs(actions[0])
        self.up = actions.index(self.step)
        self.limit = config.task.joint_limit_deg
        self.params = params
        self.period = max(2, 4 * params.amplitude_deg // self.step)
        self.reset()

    def reset(self) -> None:
        self.theta, self.direction_up = 0, True
        self.seen: list[float] = []

    def centre(self) -> int:
        window = self.seen[-self.period :]
        mean = sum(window) / len(window) if window else 0.0
        raw = -self.params.steer_gain * mean
        cmax = self.params.max_offset_deg
        return int(self.step * round(max(-cmax, min(cmax, raw)) / self.step))

    def act(self, direction_deg: float) -> int:
        self.seen.append(direction_deg)
        c = self.centre()
        hi = min(self.limit, c + self.params.amplitude_deg)
        lo = max(-self.limit, c - self.params.amplitude_deg)
        if self.direction_up and self.theta + self.step > hi:
            self.direction_up = False
        elif not self.direction_up and self.theta - self.step < lo:
            self.direction_up = True
        self.theta += self.step if self.direction_up else -self.step
        return self.up if self.direction_up else 1 - self.up


def gait_rollout(config: TrainConfig, params: GaitParams, parts: Assembly) -> dict[str, Any]:
    """One deterministic trial of the designed gait on ``parts``' backend."""
    task = parts.episode()
    gait = DesignedGait(config, params)
    outcome = TIMEOUT
    for _ in range(config.task.max_steps):
        _, direction = task.observation()
        result = task.step(gait.act(direction))
        if result.outcome is not None:
            outcome = result.outcome
            break
    return {
        "outcome": OUTCOMES[outcome],
        "steps": task.steps,
        "final_distance": task.observation()[0],
    }


GAIT_GRID = tuple(GaitParams(a, g, 10) for a in (10, 15, 20, 25) for g in (0.0, 0.1, 0.2, 0.4, 0.8))


class GaitLearner(ClosesOnExit):
    """:class:`DesignedGait` behind the learner interface (``train --learner gait``)."""

    name = "gait"
    qtable = None

    def __init__(
        self, config: TrainConfig, cache_dir: str | None = None, params: GaitParams | None = None
    ) -> None:
        self.config, self.params = config, params or GaitParams()
        self.gait = DesignedGait(config, self.params)  # refuses other action sets first
        self.parts: Assembly = assemble(config, cache_dir=cache_dir)
        self.history = History()

    def fit(self, budget: int | None = None) -> GaitLearner:
        """A designed gait has nothing to learn."""
        return self

    def act(self, observation: float) -> int:
        """The next action for the goal direction ``observation`` (degrees, head frame)."""
        return self.gait.act(observation)

    def greedy_rollout(self) -> dict[str, Any]:
        return gait_rollout(self.config, self.params, self.parts)

    def save(self, directory: Path) -> None:
        atomic_write_text(Path(directory) / "gait.json", json.dumps(asdict(self.params)) + "\n")

    @classmethod
    def load(
        cls, directory: Path, config: TrainConfig, cache_dir: str | None = None
    ) -> GaitLearner:
        params = json.loads((Path(directory) / "gait.json").read_text(encoding="utf-8"))
        return cls(config, cache_dir=cache_dir, params=GaitParams(**params))

    @property
    def primitives_simulated(self) -> int:
        return self.parts.backend.primitives_simulated

    def close(self) -> None:
        self.parts.close()
