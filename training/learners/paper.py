"""The paper's learner behind the learner interface: Q-learning of the head joint.

A thin face over :class:`training.learner.trainer.Trainer`, which stays the one
implementation (compiled on a pure backend, readable otherwise, bit for bit the same).
``train`` runs it through the run directory's checkpoints (:mod:`training.run`); this
class is what ``baselines`` and library users call.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from snake_bullet.sim.lifecycle import ClosesOnExit
from training.learner.config import TrainConfig
from training.learner.metrics import History
from training.learner.qtable import QTable
from training.learner.trainer import Trainer
from training.learners.base import load_qtable

QTABLE_FILE = "qtable.npz"


class PaperLearner(ClosesOnExit):
    name = "paper"

    def __init__(
        self, config: TrainConfig, cache_dir: str | None = None, trainer: Trainer | None = None
    ) -> None:
        self.config = config
        self.trainer = trainer if trainer is not None else Trainer(config, cache_dir=cache_dir)

    @property
    def history(self) -> History:
        return self.trainer.history

    @property
    def qtable(self) -> QTable:
        return self.trainer.qtable

    def fit(self, budget: int | None = None) -> PaperLearner:
        self.trainer.learn(budget)
        return self

    def act(self, observation: int) -> int:
        return self.trainer.qtable.greedy(observation)

    def greedy_rollout(self) -> dict[str, Any]:
        return self.trainer.greedy_rollout()

    def save(self, directory: Path) -> None:
        self.trainer.qtable.save(Path(directory) / QTABLE_FILE)

    @classmethod
    def load(
        cls, directory: Path, config: TrainConfig, cache_dir: str | None = None
    ) -> PaperLearner:
        learner = cls(config, cache_dir=cache_dir)
        learner.trainer.qtable = load_qtable(directory, config, QTABLE_FILE)
        return learner

    @property
    def primitives_simulated(self) -> int:
        return self.trainer.backend.primitives_simulated

    def close(self) -> None:
        self.trainer.close()
