"""What every learner offers, and the table that names them.

A learner is trained on the config's task (:meth:`Learner.fit`), acts on its own
observation (:meth:`Learner.act`: the paper's and the whole-body learner a state index,
the designed gait the goal direction, PPO the env's observation array), rolls out its
greedy policy from the task's start (:meth:`Learner.greedy_rollout`), and saves itself
to a folder that :func:`load_learner` reads back.  ``train --learner NAME`` and
``baselines`` build learners only through :func:`make_learner`.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from snake_bullet.errors import ConfigError
from training.learner.config import TrainConfig
from training.learner.metrics import History
from training.learner.qtable import QTable


class Learner(Protocol):
    name: str
    #: One row per training trial (empty for a learner that does not learn).
    history: History

    @property
    def qtable(self) -> QTable | None:
        """The learned table (``None`` for a learner without one)."""
        ...

    @property
    def primitives_simulated(self) -> int:
        """Primitives simulated (not found in a cache) since the learner was made."""
        ...

    def fit(self, budget: int | None = None) -> Learner:
        """Train for ``budget`` (trials; PPO: agent steps); ``None``: the config's."""
        ...

    def act(self, observation: Any) -> int:
        """The greedy action for the learner's own observation."""
        ...

    def greedy_rollout(self) -> dict[str, Any]:
        """One greedy trial from the start: at least ``outcome`` and ``steps``."""
        ...

    def save(self, directory: Path) -> None:
        """Write what :func:`load_learner` needs into ``directory`` (atomically)."""
        ...

    def close(self) -> None: ...
    def __enter__(self) -> Learner: ...
    def __exit__(self, *exc: object) -> None: ...


@dataclass(frozen=True)
class LearnerRecord:
    name: str
    #: ``module:Class``; the class takes ``(config, cache_dir=...)`` and has ``load``.
    entry: str
    summary: str
    #: The import a learner needs beyond the package's dependencies, and its extra.
    requires: str | None = None
    extra: str | None = None

    def require(self) -> None:
        """One line naming the extra when the learner's library is missing."""
        if self.requires is not None and importlib.util.find_spec(self.requires) is None:
            raise ConfigError(
                f"learner {self.name!r} needs {self.requires}, which is not installed: "
                f"pip install 'snake-bullet[{self.extra}]' (after a CPU build of torch; README)"
            )

    def cls(self) -> Any:
        self.require()
        module, name = self.entry.split(":")
        return getattr(importlib.import_module(module), name)


#: The learners by the name ``train --learner`` takes; the paper's is the default.
LEARNERS: dict[str, LearnerRecord] = {
    record.name: record
    for record in (
        LearnerRecord(
            "paper",
            "training.learners.paper:PaperLearner",
            "Q-learning of the head joint with propagation of motion (the paper)",
        ),
        LearnerRecord(
            "random",
            "training.learners.random_policy:RandomLearner",
            "uniform random head actions with propagation (learns nothing)",
        ),
        LearnerRecord(
            "gait",
            "training.learners.gait:GaitLearner",
            "the designed steered triangle wave of the head (nothing to learn)",
        ),
        LearnerRecord(
            "whole-body",
            "training.learners.whole_body:WholeBodyLearner",
            "whole-body Q-learning, eqs. (8)-(9), every joint an action (N <= 4)",
        ),
        LearnerRecord(
            "ppo",
            "training.learners.ppo:PPOLearner",
            "Stable-Baselines3 PPO on SnakeBullet/Reach-v0 (the ppo extra)",
            requires="stable_baselines3",
            extra="ppo",
        ),
    )
}
DEFAULT_LEARNER = "paper"
#: Written beside a saved learner, so :func:`load_learner` knows which class reads it.
LEARNER_FILE = "learner.json"


def load_qtable(directory: Path, config: TrainConfig, name: str = "qtable.npz") -> QTable:
    """A tabular learner's saved table, within the config's memory budget."""
    return QTable.load(Path(directory) / name, config.learning.qtable_budget_mb)


def learner_record(name: str) -> LearnerRecord:
    record = LEARNERS.get(name)
    if record is None:
        raise ConfigError(f"learner: expected one of {', '.join(LEARNERS)}, got {name!r}")
    return record


def make_learner(name: str, config: TrainConfig, cache_dir: str | None = None) -> Learner:
    """A fresh learner ``name`` on ``config``'s task."""
    return learner_record(name).cls()(config, cache_dir=cache_dir)


def load_learner(
    name: str, directory: Path, config: TrainConfig, cache_dir: str | None = None
) -> Learner:
    """The learner ``name`` saved in ``directory`` by :meth:`Learner.save`."""
    return learner_record(name).cls().load(directory, config, cache_dir=cache_dir)
