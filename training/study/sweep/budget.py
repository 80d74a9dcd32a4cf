"""How many trials a sweep cell gets: a fixed number, or until its learning has settled.

A fixed budget decides the cells whose learner is still climbing when it runs out
(20,000 trials cannot show p = N − 1 for N >= 11, docs/results.md).  Under the
``plateau`` rule a cell runs until a stated criterion says its success has
settled, or until the cell's trial count (the cap), and the row says which:

* **settled at 90%**: the rolling success rate (window :data:`WINDOW` trials, as
  ``trial_to_90``) reached 90% at trial ``t90``, and the cell has run
  ``settle × t90`` trials, so the last 10% of its trials lie on the plateau;
* **settled flat**: the success rate of the last quarter of its trials is at least
  ``floor`` and within ``tolerance`` of the quarter before;
* **capped**: neither happened by the cap.  The cap decided that cell.

Every cell runs at least ``min_trials``.  Stopping early only truncates a run: a
cell that settles at trial t has exactly the first t trials of the longer run.

:class:`PlateauWatch` checks the criterion every ``check_every`` trials in O(1),
from a running count of successes, so a million-trial cell pays nothing for it.
The rule is part of a sweep's manifest; a sweep directory refuses a different one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, expected
from training.learner.metrics import MAX_WINDOW
from training.learner.task import SUCCESS

KINDS = ("fixed", "plateau")
#: The rolling window of the 90% criterion: ``trial_to_90``'s once a cell has 5,000 trials.
WINDOW = MAX_WINDOW
LEVEL = 0.9

#: Trials to 90% of one cell, by p, measured at N = 9 with the exact angle and 100,000
#: trials (docs/results.md#longer-runs-move-the-collapse): 8,364 at p = 8, x1.7-1.8 per p.
LAW_T90_AT_8 = 8_364
LAW_GROWTH = 1.75


@dataclass(frozen=True)
class BudgetRule:
    """A sweep's budget rule; the cell's trial count is its cap under ``plateau``."""

    kind: str = "fixed"
    min_trials: int = 20_000
    settle: float = 1.5
    tolerance: float = 0.02
    floor: float = 0.5
    check_every: int = 500

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(expected("budget rule", f"one of {KINDS}", self.kind))
        for name, value, low in (
            ("min_trials", self.min_trials, 5 * WINDOW),
            ("check_every", self.check_every, 1),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ConfigError(expected(f"budget {name}", f"an integer >= {low}", value))
        bounds: tuple[tuple[str, float, float, float], ...] = (
            ("settle", self.settle, 1.0, 100.0),
            ("tolerance", self.tolerance, 0.0, 1.0),
            ("floor", self.floor, 0.0, 1.0),
        )
        for name, number, lo, hi in bounds:
            if isinstance(number, bool) or not isinstance(number, int | float):
                raise ConfigError(expected(f"budget {name}", "a number", number))
            if not lo <= number <= hi:
                raise ConfigError(expected(f"budget {name}", f"in [{lo:g}, {hi:g}]", number))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> BudgetRule:
        """A manifest's rule; a manifest from before the rules ran every cell to its count."""
        if not data:
            return cls()
        try:
            return cls(**data)
        except TypeError as exc:
            raise ConfigError(f"budget rule: {exc}") from None

    def describe(self) -> str:
        if self.kind == "fixed":
            return "fixed (every cell runs its trial count)"
        return (
            f"plateau (at least {self.min_trials:,} trials; stop {self.settle:g} x the trial at "
            f"which {LEVEL:.0%} success over {WINDOW:,} trials was reached, or when the last "
            f"quarter's success is >= {self.floor:.0%} and within {100 * self.tolerance:g} "
            "points of the quarter before; else the cell's trial count caps it)"
        )

    def watch(self) -> PlateauWatch:
        return PlateauWatch(self)

    def predicted_trials(self, past: int, encoding: str, cap: int) -> int:
        """What a cell is expected to run (the cost estimate): the law's trials to 90% for
        this p (the paper's bins, which have half the head-angle regions, one p later),
        times ``settle``, within [min_trials, cap]."""
        if self.kind == "fixed":
            return cap
        q = past - 1 if encoding == "paper" else past
        t90 = LAW_T90_AT_8 * LAW_GROWTH ** (q - 8)
        return int(min(cap, max(self.min_trials, math.ceil(self.settle * t90))))


class PlateauWatch:
    """The plateau criterion over a growing history, checked in O(1) per call."""

    def __init__(self, rule: BudgetRule) -> None:
        self.rule = rule
        self._wins = np.zeros(1 << 16, dtype=np.int64)  # _wins[t] = successes in trials 1..t
        self._seen = 0
        self.t90: int | None = None
        self.reason = ""

    def _extend(self, outcome: Sequence[int]) -> None:
        new = np.asarray(outcome[self._seen :], dtype=np.int64) == SUCCESS
        seen, end = self._seen, self._seen + new.size
        if not new.size:
            return
        if end + 1 > self._wins.size:  # doubling keeps the appends O(1) amortised
            grown = np.zeros(max(end + 1, 2 * self._wins.size), dtype=np.int64)
            grown[: seen + 1] = self._wins[: seen + 1]
            self._wins = grown
        wins = self._wins
        wins[seen + 1 : end + 1] = wins[seen] + np.cumsum(new)
        if self.t90 is None and end >= WINDOW:
            ts = np.arange(max(seen + 1, WINDOW), end + 1)
            hits = np.nonzero(wins[ts] - wins[ts - WINDOW] >= math.ceil(LEVEL * WINDOW - 1e-9))[0]
            if hits.size:
                self.t90 = int(ts[hits[0]])
        self._seen = end

    def _rate(self, lo: int, hi: int) -> float:
        return float(self._wins[hi] - self._wins[lo]) / max(1, hi - lo)

    def settled(self, outcome: Sequence[int]) -> bool:
        """Has the history (outcome codes, one per trial) settled?  Sets :attr:`reason`."""
        self._extend(outcome)
        t, rule = self._seen, self.rule
        if rule.kind == "fixed" or t < rule.min_trials:
            return False
        if self.t90 is not None and t >= rule.settle * self.t90:
            self.reason = "90%"
            return True
        q = t // 4
        last, before = self._rate(t - q, t), self._rate(t - 2 * q, t - q)
        if last >= rule.floor and abs(last - before) <= rule.tolerance:
            self.reason = "flat"
            return True
        return False


def settle_columns(rule: BudgetRule, outcome: Sequence[int]) -> dict[str, Any]:
    """The row's budget columns: trials run, which criterion settled it, whether the cap
    decided it.  Under ``fixed`` the criterion is applied to the finished history, so a
    fixed-budget row too says whether its budget decided it."""
    watch = None
    if len(outcome) >= 5 * WINDOW:
        low = min(rule.min_trials, len(outcome))
        judge = rule if rule.kind == "plateau" else BudgetRule("plateau", low)
        watch = judge.watch()
    settled = watch.settled(outcome) if watch is not None else False
    return {
        "budget": rule.kind,
        "trials_run": len(outcome),
        "settled": watch.reason if settled and watch is not None else "",
        "capped": int(not settled),
    }


__all__ = ["KINDS", "BudgetRule", "PlateauWatch", "settle_columns"]
