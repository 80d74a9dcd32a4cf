"""Learning metrics of a trial history: the one home of "the last 10%" and trial-to-X%.

A run's ``summary.json``, a sweep's ``results.csv`` rows and the baselines table
all report the success rate over the last 10% of trials; :func:`tail_length`
says how many trials that is and :func:`success_rate_last` computes it, so the
three cannot disagree (they once did: floor against ceil for trial counts not
divisible by 10).  The metrics take plain sequences of outcome codes
(:data:`training.learner.task.OUTCOMES`) and step counts, such as a :class:`History`'s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, expected
from training.learner.task import OUTCOMES, SUCCESS

#: "The last 10%": the fraction of trials every tail metric covers.
TAIL_FRACTION = 0.1
#: Rolling window (trials) for ``trial_to_50`` / ``trial_to_90``, capped at ``trials // 5``.
MAX_WINDOW = 1000
#: Learning-curve points stored per sweep cell (success fraction per block of trials).
CURVE_POINTS = 100


@dataclass
class History:
    """One row per trial: outcome code, steps taken, return."""

    outcome: list[int] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.outcome)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "outcome": np.array(self.outcome, dtype=np.int8),
            "steps": np.array(self.steps, dtype=np.int32),
            "returns": np.array(self.returns, dtype=np.float64),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> History:
        return cls(
            arrays["outcome"].astype(int).tolist(),
            arrays["steps"].astype(int).tolist(),
            arrays["returns"].astype(float).tolist(),
        )

    def add(self, outcome: int, steps: int, ret: float) -> None:
        self.outcome.append(outcome)
        self.steps.append(steps)
        self.returns.append(ret)

    def successes(self) -> np.ndarray:
        return successes(self.outcome)


def tail_length(trials: int, fraction: float = TAIL_FRACTION) -> int:
    """How many trials "the last 10%" means: ``ceil(trials * fraction)``, at least 1."""
    return max(1, math.ceil(trials * fraction))


def successes(outcome: Sequence[int] | np.ndarray) -> np.ndarray:
    """Boolean array: which trials reached the goal."""
    return np.asarray(outcome) == SUCCESS


def outcome_counts(outcome: Sequence[int] | np.ndarray) -> dict[str, int]:
    """How many trials ended in each outcome, every outcome named (zeros included)."""
    counts = np.bincount(np.asarray(outcome, dtype=np.int64), minlength=len(OUTCOMES))
    return dict(zip(OUTCOMES, counts.tolist(), strict=True))


def success_rate_last(outcome: Sequence[int] | np.ndarray) -> float:
    """Success rate over the last :func:`tail_length` trials (0.0 for no trials)."""
    wins = successes(outcome)
    if not len(wins):
        return 0.0
    return float(wins[-tail_length(len(wins)) :].mean())


def rate_per(outcome: Sequence[int] | np.ndarray, block: int = 1000) -> list[tuple[int, float]]:
    """Success rate per consecutive block of trials: ``[(last trial, rate), ...]``."""
    ok = successes(outcome)
    return [
        (min(i + block, len(ok)), float(ok[i : i + block].mean())) for i in range(0, len(ok), block)
    ]


def learning_window(trials: int) -> int:
    """The rolling window of the trial-to-X% columns: ``min(1000, trials // 5)``, at least 1."""
    return max(1, min(MAX_WINDOW, trials // 5))


def first_reaching(successes: Sequence[bool] | np.ndarray, window: int, level: float) -> int | None:
    """First trial count ``t`` (1-based) at which the success rate of trials ``t-window+1..t``
    reaches ``level``; ``None`` if it never does (or there are fewer than ``window`` trials)."""
    wins = np.asarray(successes, dtype=np.int64)
    if window < 1 or len(wins) < window:
        return None
    cumulative = np.concatenate([[0], np.cumsum(wins)])
    counts = cumulative[window:] - cumulative[:-window]
    hits = np.nonzero(counts >= math.ceil(level * window - 1e-9))[0]
    return int(hits[0]) + window if hits.size else None


def history_metrics(outcome: Sequence[int], steps: Sequence[int]) -> dict[str, Any]:
    """The learning columns of a sweep or baselines row from a trial history."""
    trials = len(outcome)
    if trials == 0:
        raise ConfigError(expected("history", "at least one trial", trials))
    wins = successes(outcome)
    tail = tail_length(trials)
    tail_steps = np.asarray(steps)[-tail:][wins[-tail:]]
    window = learning_window(trials)
    return {
        "window": window,
        "success_rate_last10": success_rate_last(outcome),
        "trial_to_50": first_reaching(wins, window, 0.5),
        "trial_to_90": first_reaching(wins, window, 0.9),
        "mean_steps_success_last10": float(tail_steps.mean()) if tail_steps.size else None,
    }


def success_curve(outcome: Sequence[int], points: int = CURVE_POINTS) -> dict[str, Any]:
    """Success fraction per block of ``ceil(trials / points)`` trials (for learning curves)."""
    wins = successes(outcome)
    block = max(1, math.ceil(len(wins) / points))
    rates = [float(wins[i : i + block].mean()) for i in range(0, len(wins), block)]
    return {"block": block, "success": [round(r, 4) for r in rates]}
