"""``training/learner/metrics.py`` is the one home of "the last 10%": a run's summary, a sweep
row and a baselines row report the same number for the same history."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fakes import learner_config, steering_trainer

from training.learner.metrics import (
    History,
    first_reaching,
    history_metrics,
    learning_window,
    rate_per,
    success_rate_last,
    tail_length,
)
from training.learner.task import PENALTY_DIRECTION, SUCCESS, TIMEOUT
from training.run import Run
from training.study.baselines.comparison import _learning_columns

FAIL = PENALTY_DIRECTION


@pytest.mark.parametrize(
    ("trials", "tail"), [(1, 1), (5, 1), (9, 1), (10, 1), (11, 2), (19, 2), (20, 2), (25, 3)]
)
def test_tail_length_is_the_ceiling_of_a_tenth(trials: int, tail: int) -> None:
    """Mutation tried: ``trials // 10`` (floor) fails at 11, 19 and 25 (and at 1..9: 0)."""
    assert tail_length(trials) == tail


def _tail_history(trials: int) -> list[int]:
    """Failures, then exactly ``floor(trials / 10)`` successes at the very end: a floor
    tail would see only successes, the ceiling tail sees one failure as well."""
    wins = trials // 10
    return [FAIL] * (trials - wins) + [SUCCESS] * wins


@pytest.mark.parametrize("trials", [11, 25, 39])
def test_run_sweep_and_baselines_agree_on_the_last_ten_percent(tmp_path: Path, trials: int):
    """The three reports of the same history give the same rate, ``wins / ceil(n / 10)``.

    Mutation tried: ``run.py`` computing its own tail as ``history[-(n // 10):]``
    (the bug this module replaced) makes the summary report 1.0 and fail here; a
    baselines row with its own tail likewise.
    """
    outcome = _tail_history(trials)
    expected = (trials // 10) / tail_length(trials)
    assert expected < 1.0
    assert success_rate_last(outcome) == expected
    assert history_metrics(outcome, [7] * trials)["success_rate_last10"] == expected

    log = History()
    for o in outcome:
        log.add(o, 7, 0.0)
    assert _learning_columns(log)["success_rate_last10"] == expected

    config = learner_config(**{"learning.trials": trials})
    trainer, _ = steering_trainer(config)
    with trainer:
        trainer.history.outcome[:] = outcome
        trainer.history.steps[:] = [7] * trials
        trainer.history.returns[:] = [0.0] * trials
        summary = Run(tmp_path / "run", config).write_evaluation(trainer)
    assert summary["success_rate_last_10pct"] == expected


def test_empty_history_has_rate_zero() -> None:
    assert success_rate_last([]) == 0.0
    assert rate_per([]) == []


def test_rate_per_blocks() -> None:
    outcome = [SUCCESS, TIMEOUT, SUCCESS, SUCCESS, TIMEOUT]
    assert rate_per(outcome, block=2) == [(2, 0.5), (4, 1.0), (5, 0.0)]


def test_first_reaching_and_metrics() -> None:
    wins = np.array([0, 0, 1, 1, 0, 1, 1, 1])
    assert first_reaching(wins, 2, 0.5) == 3  # trials 2..3 hold one success
    assert first_reaching(wins, 2, 0.9) == 4  # trials 3..4
    assert first_reaching(wins, 3, 0.9) == 8  # trials 6..8
    assert first_reaching(wins, 9, 0.5) is None  # fewer trials than the window
    assert first_reaching(np.zeros(10), 2, 0.5) is None
    assert learning_window(20000) == 1000 and learning_window(3000) == 600
    assert learning_window(3) == 1
    m = history_metrics([FAIL] * 90 + [SUCCESS] * 10, [5] * 90 + [7] * 10)
    assert m["success_rate_last10"] == 1.0 and m["mean_steps_success_last10"] == 7.0
    assert m["window"] == 20 and m["trial_to_50"] == 100 and m["trial_to_90"] is None
