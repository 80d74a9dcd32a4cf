"""Baselines: each runs for a few trials on the real task; invariants of the whole-body
learner and the designed gait; the CLI writes its table."""

from __future__ import annotations

import csv
import math
from itertools import permutations
from pathlib import Path

import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.rollout import cached_rollout
from training.cli import main
from training.learner.config import load_config
from training.learners.gait import DesignedGait, GaitParams
from training.learners.whole_body import WholeBodyLearner
from training.study.baselines.comparison import (
    COLUMNS,
    baselines_markdown,
    run_designed_gait,
    run_proposed,
    run_random,
    run_whole_body,
    whole_body_size_row,
)
from training.study.baselines.gait import periodic_gait_speeds
from training.study.markov.spaces import space_sizes
from training.study.sweep.driver import prefill_each


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> str:
    directory = tmp_path_factory.mktemp("primitives")
    prefill_each(load_config(**{"robot.units": 2}), [2], str(directory), jobs=1, progress=False)
    return str(directory)


def _config(units: int = 2, trials: int = 5, **extra: object):
    return load_config(
        **{"robot.units": units, "encoding.past": units - 1, "learning.trials": trials, **extra}
    )


def _check_row(row: dict, method: str, trials: int, successes: int | None = None) -> None:
    """The row's success rate is its success count over its trials, the count taken
    from the row's own outcome tally unless given. Mutation tried:
    ``success_rate = 1 - wins.mean()`` in ``_learning_columns``."""
    assert set(row) == set(COLUMNS)
    assert row["method"] == method and row["units"] == 2 and row["trials"] == trials
    if successes is None:
        tally = row["note"].split("outcomes: ")[1]
        counts = {name: int(n) for name, n in (item.split(" ") for item in tally.split(", "))}
        assert sum(counts.values()) == trials
        successes = counts.get("success", 0)
    assert row["success_rate"] == successes / trials
    assert row["wall_s"] >= 0


def test_proposed_and_random_run_a_few_trials(cache: str) -> None:
    _check_row(run_proposed(_config(), cache), "proposed", 5)
    row = run_random(_config(), cache)
    _check_row(row, "random", 5)
    assert row["q_states"] == 0 and row["primitives_simulated"] == 0  # all pre-filled


def test_designed_gait_runs(cache: str) -> None:
    row, grid = run_designed_gait(_config(), cache, grid=[GaitParams(10, 0.0, 0)])
    _check_row(row, "designed_gait", 1, successes=int(grid[0]["outcome"] == "success"))
    assert len(grid) == 1 and grid[0]["amplitude_deg"] == 10 and grid[0]["steps"] >= 1


def test_whole_body_runs_and_is_deterministic(cache: str) -> None:
    first = run_whole_body(_config(trials=4), cache)
    _check_row(first, "whole_body", 4)
    assert first["q_actions"] == 4 and first["q_states"] == 6 * 10 * 6**2
    with WholeBodyLearner(_config(trials=4), cache) as a, WholeBodyLearner(_config(), cache) as b:
        a.run_trials(4)
        b.run_trials(4)
        assert a.history.outcome == b.history.outcome and a.history.steps == b.history.steps
        assert a.qtable.equals(b.qtable)


def test_whole_body_state_and_limits(cache: str) -> None:
    config = _config()
    learner = WholeBodyLearner(config, cache)
    try:
        pose = config.task.start_pose
        states = {learner.state(pose, (a, b)) for a in range(-25, 30, 5) for b in (-25, 25)}
        assert len(states) == 5 * 2  # the 11 grid angles fill 5 of the 6 regions (6th: else)
        assert max(states) < learner.n_states
        # Every joint moves by ±5 each step: from (25, 0) the +5 action on joint 1 breaks the limit.
        plus_first = learner.deltas.index((5, -5))
        _, shape, reward, outcome = learner.step(pose, (25, 0), plus_first, 1)
        assert shape == (25, 0) and reward == config.task.penalty_joint and outcome is not None
    finally:
        learner.cache.close()
    with pytest.raises(ConfigError, match="whole-body units"):
        WholeBodyLearner(_config(units=5), cache)


def test_whole_body_size_matches_spaces() -> None:
    row = whole_body_size_row(load_config())
    sizes = space_sizes(9, 60, 6, 2)
    assert (row["q_states"], row["q_actions"]) == (sizes["S_os"], sizes["S_oa"])
    assert row["q_table_bytes"] == sizes["original_q_bytes"]
    assert "not run" in baselines_markdown([row])


def test_designed_gait_is_a_steered_triangle() -> None:
    config = load_config()
    gait = DesignedGait(config, GaitParams(amplitude_deg=15, steer_gain=0.0, max_offset_deg=10))
    angles = []
    for _ in range(24):
        gait.act(0.0)
        angles.append(gait.theta)
    assert max(angles) == 15 and min(angles) == -15 and gait.period == 12
    assert angles[:4] == [5, 10, 15, 10]
    steer = DesignedGait(config, GaitParams(amplitude_deg=10, steer_gain=1.0, max_offset_deg=10))
    peaks = []
    for _ in range(40):
        steer.act(-45.0)  # goal to the right: the centre moves to +10°
        peaks.append(steer.theta)
    assert steer.centre() == 10 and max(peaks[-8:]) == 20 and min(peaks[-8:]) == 0
    assert all(abs(a) <= config.task.joint_limit_deg for a in peaks)


def test_cli_baselines_writes_tables(tmp_path: Path, cache: str, capsys) -> None:
    out = tmp_path / "bl"
    args = ["baselines", "--units", "2", "--trials", "4", "--whole-body-units", "2"]
    args += ["--whole-body-trials", "3", "--out", str(out), "--cache-dir", cache, "--jobs", "1"]
    assert main(args) == 0
    assert "| whole_body | 2 |" in capsys.readouterr().out
    with (out / "baselines.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["method"] for r in rows] == [
        "proposed",
        "random",
        "designed_gait",
        "whole_body",
        "proposed",
    ]
    assert (out / "baselines.md").read_text().startswith("| method |")
    assert main(["baselines", "--whole-body-units", "5", "--out", str(out)]) == 2
    assert "N <= 4" in capsys.readouterr().err


def test_periodic_gait_speeds_are_sorted_balanced_patterns(cache: str) -> None:
    best = periodic_gait_speeds(_config(), max_period=4, steps=8, cache_dir=cache, top=10)
    balanced = {"-+", "+-"} | {"".join(p) for p in permutations("--++")}
    assert len(best) == 8 and {b["pattern"] for b in best} == balanced
    speeds = [b["speed_m_per_step"] for b in best]
    assert speeds == sorted(speeds, reverse=True)
    # Each speed is the head's displacement over the second half of the 8 steps, divided
    # by 4: recomputed here from an independent cached rollout of the repeated pattern.
    # Mutation tried: measuring from the start instead of the half (``half = (0, 0)``).
    for entry in best:
        head = cached_rollout(2, (entry["pattern"] * 8)[:8], cache_dir=cache)["head"]
        assert entry["speed_m_per_step"] == math.dist(head[8][:2], head[4][:2]) / 4
