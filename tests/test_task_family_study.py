"""The task-family study: its measures (training/study/tasks/family.py) and a smoke run
of benchmarks/task_family.py on a tiny grid."""

from __future__ import annotations

import csv
import importlib.util
import math
import sys
from pathlib import Path

import pytest

from snake_bullet.errors import ConfigError
from training.learner.config import load_config
from training.learner.metrics import History
from training.learner.task import PENALTY_DIRECTION, PENALTY_JOINT, SUCCESS, TIMEOUT
from training.study.tasks.family import (
    body_length,
    forward_tail,
    steps_per_waypoint,
    waypoint_episodes,
    waypoint_tail,
)

ROOT = Path(__file__).resolve().parents[1]


def _config(name: str, **overrides: object):
    path = ROOT / "training" / "configs" / f"{name}.toml"
    return load_config(str(path), **{"physics.engine": "reduced", **overrides})


def test_body_length_is_n_plus_one_links() -> None:
    assert body_length(_config("forward", **{"robot.units": 5})) == pytest.approx(1.2, abs=1e-12)


def test_forward_tail_undoes_the_joint_penalty() -> None:
    config = _config("forward")  # body 2.0 m, 100 per m
    # 10 trials; the last (10%) gained 1.0 m in 50 steps and then hit a joint limit.
    history = History()
    for _ in range(9):
        history.add(TIMEOUT, 100, 0.0)
    history.add(PENALTY_JOINT, 50, 100.0 - 50.0)
    assert forward_tail(history, config) == pytest.approx(1.0 / 50 / 2.0, abs=1e-12)
    assert forward_tail(history, config, 1.0) == pytest.approx(1.0 / 50 / 2.0 / 10, abs=1e-12)


def test_waypoint_tail_counts_reached_from_returns() -> None:
    config = _config("waypoints")  # 4 waypoints, +100 each, −50 penalties
    history = History()
    history.add(SUCCESS, 200, 400.0)
    history.add(PENALTY_DIRECTION, 30, 100.0 - 50.0)
    history.add(PENALTY_JOINT, 5, -50.0)
    history.add(TIMEOUT, 400, 200.0)
    tail = waypoint_tail(history, config)
    # tail_length(4) = 1 trial: the timeout with 2 reached, no success.
    assert (tail["reached"], tail["success_rate"]) == (2.0, 0.0)
    assert math.isnan(tail["steps_per_waypoint"])
    history.add(SUCCESS, 200, 400.0)
    assert waypoint_tail(history, config) == {
        "reached": 4.0,
        "success_rate": 1.0,
        "steps_per_waypoint": 50.0,
    }


def test_steps_per_waypoint_sums_over_episodes() -> None:
    rows = [{"reached": 2, "steps_to_last": 60}, {"reached": 1, "steps_to_last": 30}]
    assert steps_per_waypoint(rows) == 30.0
    assert math.isnan(steps_per_waypoint([{"reached": 0, "steps_to_last": 0}]))


def test_waypoint_episodes_on_either_config(tmp_path: Path) -> None:
    cache = str(tmp_path)
    # One head action forever: the joint limit (25° in 5° steps) ends it at step 6.
    blocked = {"reached": 0, "steps": 6, "steps_to_last": 0, "outcome": "penalty_joint"}
    square = waypoint_episodes(_config("waypoints"), lambda state: 0, 2, 7, cache_dir=cache)
    assert square == [{"waypoints": 4, **blocked}] * 2
    # Random sequences from seed 7: each episode draws its own, so the same policy
    # leaves the field of view at different steps; the other action still hits the limit.
    random = _config("waypoints_random")
    rows = waypoint_episodes(random, lambda state: 0, 2, 7, cache_dir=cache)
    assert [(r["waypoints"], r["steps"], r["outcome"]) for r in rows] == [
        (3, 5, "penalty_direction"),
        (3, 4, "penalty_direction"),
    ]
    assert (
        waypoint_episodes(random, lambda state: 1, 2, 7, cache_dir=cache)
        == [{"waypoints": 3, **blocked}] * 2
    )


def test_waypoint_episodes_refuse_another_task(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"task\.name"):
        waypoint_episodes(_config("forward"), lambda state: 0, 1, 0, cache_dir=str(tmp_path))


def test_the_study_script_on_a_tiny_grid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = importlib.util.spec_from_file_location(
        "bench_task_family_smoke", ROOT / "benchmarks" / "task_family.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    out = tmp_path / "out"
    argv = [
        "--out",
        str(out),
        "--units",
        "5",
        "--seeds",
        "2",
        "--forward-trials",
        "10",
        "--random-trials",
        "2",
        "--amplitudes",
        "10",
        "--gains",
        "0",
        "--pattern-period",
        "2",
        "--waypoint-seeds",
        "1",
        "--waypoint-trials",
        "10",
        "--eval-episodes",
        "2",
        "--figures",
        str(tmp_path / "fig"),
        "--cache-dir",
        str(tmp_path / "cache"),
    ]
    assert module.main(argv) == 0
    with (out / "forward.csv").open(encoding="utf-8") as f:
        forward = list(csv.DictReader(f))
    assert [(r["N"], r["policy"], r["seed"]) for r in forward] == [
        ("5", "paper", "0"),
        ("5", "random", "0"),
        ("5", "paper", "1"),
        ("5", "random", "1"),
    ]
    with (out / "waypoints.csv").open(encoding="utf-8") as f:
        waypoints = list(csv.DictReader(f))
    assert [(r["trained_on"], r["evaluated_on"], r["episodes"]) for r in waypoints] == [
        ("square", "square", "1"),
        ("square", "random", "2"),
        ("random", "square", "1"),
        ("random", "random", "2"),
    ]
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        "forward-N5-gait-grid.json",
        "forward-N5-paper-s0.json",
        "forward-N5-paper-s1.json",
        "forward-N5-patterns.json",
        "forward-N5-random-s0.json",
        "forward-N5-random-s1.json",
        "waypoints-random-s0.json",
        "waypoints-square-s0.json",
    ]
    printed = capsys.readouterr().out
    assert "| 5 | 1.2 |" in printed and "| square | random (3 waypoints" in printed
    # Resumable: a second run reads every result file and rewrites the same CSV.
    before = (out / "forward.csv").read_text(encoding="utf-8")
    assert module.main(argv) == 0
    assert (out / "forward.csv").read_text(encoding="utf-8") == before
