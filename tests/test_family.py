"""(Each "Aimed at" names a mutation the test is meant to catch, not yet tried.)
The task family: the waypoints and forward tasks' rules, their configs'
refusals, and a learner trained on each (a kinematic fake backend: fast and exact)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from snake_bullet.errors import ConfigError
from tests.fakes import constant_backend, learner_config, steering_trainer
from training.learner.assembly import assemble
from training.learner.config import CONFIG_DIR, TrainConfig, load_config
from training.learner.family import ForwardTask, WaypointsTask, draw_waypoints
from training.learner.task import OUTCOMES, PENALTY_DIRECTION, SUCCESS, TIMEOUT

SQUARE = ((-1.0, 0.0), (-1.0, 1.0))


def _waypoints(**overrides: object) -> TrainConfig:
    return learner_config(**{"task.name": "waypoints", "task.waypoints": SQUARE, **overrides})


def _forward(**overrides: object) -> TrainConfig:
    return learner_config(**{"task.name": "forward", **overrides})


# -- configs ---------------------------------------------------------------------------
def test_the_task_configs_load_and_the_paper_config_is_unchanged():
    """Aimed at: a family key defaulting to a value (it would enter the paper's TOML
    and its digest)."""
    assert load_config(CONFIG_DIR / "waypoints.toml").task.waypoints[-1] == (0.0, 0.0)
    assert load_config(CONFIG_DIR / "waypoints_random.toml").task.waypoint_count == 3
    assert load_config(CONFIG_DIR / "forward.toml").task.direction == (-1.0, 0.0)
    assert TrainConfig().digest() == "f709b4e721933ccd"
    assert "waypoint" not in TrainConfig().to_toml()


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"task.waypoints": []}, "task.waypoints: expected 1 to 100"),
        ({"task.waypoints": [[math.nan, 1.0]]}, "task.waypoints[0]: expected a finite"),
        ({"task.waypoints": [[-1.0, 0.0], [30.0, 0.0]]}, "task.waypoints[1]: expected within"),
        ({"task.waypoints": [[-0.2, 0.0]]}, "task.waypoints[0]: expected farther"),
        ({"task.waypoints": [[1.0]]}, "task.waypoints[0]: expected (x, y)"),
        ({"task.waypoint_count": 2}, "set exactly one of"),
        ({"task.waypoints": None, "task.waypoint_count": 0}, "task.waypoint_count: expected"),
        (
            {"task.waypoints": None, "task.waypoint_count": 20, "task.waypoint_spacing_m": 2.0},
            "count × spacing within the arena",
        ),
        (
            {"task.waypoints": None, "task.waypoint_count": 2, "task.waypoint_turn_deg": 190},
            "task.waypoint_turn_deg: expected in [0, 180]",
        ),
        ({"task.name": "reach"}, "task.waypoints: expected unset unless task.name"),
    ],
)
def test_bad_waypoints_are_refused_in_one_line(overrides, message):
    """Aimed at: dropping any one of the checks of ``TaskConfig._check_waypoints``."""
    with pytest.raises(ConfigError) as err:
        _waypoints(**overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("direction", [[0.0, 0.0], [math.nan, 1.0], [1.0]])
def test_a_bad_forward_direction_is_refused(direction):
    """Aimed at: the zero-length check removed."""
    with pytest.raises(ConfigError, match=r"task\.direction"):
        _forward(**{"task.direction": direction})


# -- waypoints -------------------------------------------------------------------------
def test_waypoints_pay_each_goal_and_succeed_at_the_last():
    """The head moves 0.1 m along −x each step: (−1, 0) is reached, the next (−1, 1)
    appears, and the snake that cannot turn leaves its view.  Aimed at: the
    index not advanced (the first waypoint paid every step), or the last one not final."""
    config = _waypoints(**{"task.waypoints": ((-1.0, 0.0), (-1.8, 0.0))})
    with assemble(config, backend=constant_backend((0.1, 0.0, 0.0), pure=True)) as parts:
        episode = parts.episode()
        results = []
        while not results or results[-1].outcome is None:
            results.append(episode.step(len(results) % 2))
    rewards = [r.reward for r in results]
    first = rewards.index(100.0)
    assert first == 4  # 0.5 m from (−1, 0) after five steps of 0.1 m
    assert rewards.count(100.0) == 2 and results[first].outcome is None
    last = rewards.index(100.0, first + 1)
    assert results[last].outcome == SUCCESS and last == 12


def test_a_new_waypoint_out_of_view_is_the_direction_penalty():
    config = _waypoints(**{"task.waypoints": ((-1.0, 0.0), (2.0, 0.0))})
    with assemble(config, backend=constant_backend((0.1, 0.0, 0.0), pure=True)) as parts:
        episode = parts.episode()
        outcomes = [episode.step(k % 2).outcome for k in range(6)]
    assert outcomes == [None] * 5 + [PENALTY_DIRECTION]


def test_random_waypoints_are_drawn_from_the_episode_rng():
    """Same seed, same sequence; another seed, another.  Aimed at: drawing from
    the global RNG, or once per task instead of once per trial."""
    config = _waypoints(
        **{"task.waypoints": None, "task.waypoint_count": 3, "task.waypoint_spacing_m": 1.0}
    )
    task = WaypointsTask(config)
    first = (task.reset(np.random.default_rng(5)), task.targets)
    again = (task.reset(np.random.default_rng(5)), task.targets)
    other = task.targets if task.reset(np.random.default_rng(6)) else None
    assert first == again and other != first[1]
    for a, b in zip(((0.0, 0.0), *first[1]), first[1], strict=False):
        assert math.isclose(math.dist(a, b), 1.0)
    task.reset(None)
    with pytest.raises(ConfigError, match="rng"):
        task.observe((0.0, 0.0, 0.0))
    assert draw_waypoints((0.0, 0.0, math.pi), 1, 2.0, 0.0, np.random.default_rng(0)) == (
        (-2.0, 2.0 * math.sin(math.pi)),
    )


def test_a_learner_trains_on_waypoints_within_seconds():
    """The readable loop on a kinematic snake: the second waypoint is reached.  Smoke test
    (a few seconds)."""
    config = _waypoints(**{"learning.trials": 300})
    trainer, _ = steering_trainer(config)
    with trainer:
        trainer.learn()
        outcomes = trainer.history.outcome
        assert SUCCESS in outcomes
        assert trainer.greedy_rollout()["outcome"] in OUTCOMES


def test_random_waypoint_runs_repeat_and_resume_the_task_stream():
    """Aimed at: the task rng not in the checkpoint (a resumed run differs)."""
    config = _waypoints(
        **{"task.waypoints": None, "task.waypoint_count": 2, "task.waypoint_spacing_m": 1.0}
    )
    a, _ = steering_trainer(config)
    a.learn(60)
    b, _ = steering_trainer(config)
    b.learn(30)
    arrays, meta = b.state_arrays()
    c, _ = steering_trainer(config)
    c.load_state_arrays(arrays, meta)
    c.learn(60)
    assert a.history.returns == c.history.returns and a.history.steps == c.history.steps


# -- forward ---------------------------------------------------------------------------
def test_forward_pays_progress_along_the_direction_and_never_ends_early():
    """Aimed at: progress along the heading instead of the direction, or the last
    step's reward lost at the step cap."""
    config = _forward(**{"task.direction": (-1.0, 1.0), "task.max_steps": 10})
    with assemble(config, backend=constant_backend((0.1, 0.0, 0.0), pure=True)) as parts:
        episode = parts.episode()
        results = [episode.step(k % 2) for k in range(10)]
    expected = 100.0 * 0.1 / math.sqrt(2.0)
    assert all(math.isclose(r.reward, expected) for r in results)
    assert [r.outcome for r in results] == [None] * 9 + [TIMEOUT]
    assert episode.observation() == (0.0, pytest.approx(-45.0))


def test_forward_observes_the_direction_relative_to_the_heading():
    task = ForwardTask(_forward(**{"task.direction": (0.0, 1.0)}))
    assert task.observe((0.0, 0.0, math.pi))[1] == pytest.approx(-90.0)
    assert task.observe((0.0, 0.0, 0.0))[1] == pytest.approx(90.0)
    assert task.judge((0.0, 0.0, 0.0), (5.0, 0.5, 0.0)).reward == pytest.approx(50.0)


def test_a_learner_trains_on_forward_within_seconds():
    """Smoke test: the returns are the head's progress; the joint penalty ends trials."""
    config = _forward(**{"learning.trials": 200, "task.max_steps": 30})
    trainer, _ = steering_trainer(config)
    with trainer:
        trainer.learn()
    assert len(trainer.history) == 200 and max(trainer.history.returns) > 0
