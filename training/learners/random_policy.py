"""Uniform random head actions with propagation: the floor every learner must clear."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.sim.lifecycle import ClosesOnExit
from snake_bullet.storage import atomic_write_text
from training.learner.assembly import Assembly, assemble
from training.learner.config import TrainConfig
from training.learner.metrics import History
from training.learner.task import OUTCOMES, TIMEOUT


class RandomLearner(ClosesOnExit):
    """Every trial draws each action uniformly from ``numpy`` seeded by the config."""

    name = "random"
    qtable = None

    def __init__(self, config: TrainConfig, cache_dir: str | None = None) -> None:
        self.config = config
        self.parts: Assembly = assemble(config, cache_dir=cache_dir)
        self.rng = np.random.default_rng(config.learning.seed)
        self.history = History()
        self.n_actions = len(config.task.actions_deg)

    def fit(self, budget: int | None = None) -> RandomLearner:
        """Run ``budget`` random trials (nothing is learned; the history is the floor)."""
        trials = self.config.learning.trials if budget is None else budget
        task = self.parts.episode()
        for _ in range(trials):
            task.reset()
            # One draw of the whole trial's actions, as the baselines always drew them.
            actions = self.rng.integers(self.n_actions, size=task.max_steps).tolist()
            ret = 0.0
            for action in actions:
                result = task.step(action)
                ret += result.reward
                if result.outcome is not None:
                    self.history.add(result.outcome, task.steps, ret)
                    break
        return self

    def act(self, observation: Any) -> int:
        return int(self.rng.integers(self.n_actions))

    def greedy_rollout(self) -> dict[str, Any]:
        """A random policy has no greedy action: one random trial stands for it."""
        task = self.parts.episode()
        outcome = TIMEOUT
        while True:
            result = task.step(self.act(None))
            if result.outcome is not None:
                outcome = result.outcome
                break
        return {"outcome": OUTCOMES[outcome], "steps": task.steps}

    def save(self, directory: Path) -> None:
        state = {"rng": self.rng.bit_generator.state}
        atomic_write_text(Path(directory) / "random.json", json.dumps(state) + "\n")

    @classmethod
    def load(
        cls, directory: Path, config: TrainConfig, cache_dir: str | None = None
    ) -> RandomLearner:
        learner = cls(config, cache_dir=cache_dir)
        state = json.loads((Path(directory) / "random.json").read_text(encoding="utf-8"))
        learner.rng.bit_generator.state = state["rng"]
        return learner

    @property
    def primitives_simulated(self) -> int:
        return self.parts.backend.primitives_simulated

    def close(self) -> None:
        self.parts.close()
