"""The study's configs: the exact-angle encoding next to the paper's 10° bins."""

from __future__ import annotations

import pytest

from snake_bullet.errors import ConfigError
from training.learner.config import CONFIG_DIR, TrainConfig, diff_configs, load_config
from training.learner.encoding import StateEncoder, bin_index
from training.study.markov.check import enumerate_histories, markov_check

GRID = range(-25, 26, 5)


def test_exact_angle_differs_from_the_paper_only_in_the_angle_bins() -> None:
    exact = load_config(CONFIG_DIR / "exact_angle.toml")
    assert diff_configs(exact, TrainConfig()) == ["encoding.angle_edges", "encoding.angle_regions"]
    assert load_config(CONFIG_DIR / "paper.toml").encoding.angle_regions == 6


def test_exact_angle_encoder_gives_every_grid_angle_its_own_region() -> None:
    """11 regions inside ±25° plus "else"; mutation: edges at −25..25 every 5° would put
    20° and 25° in one closed top region (10 distinct bins) and fail here."""
    encoder = StateEncoder(load_config(CONFIG_DIR / "exact_angle.toml").encoding, 2)
    edges = encoder.angle_edges
    regions = [bin_index(edges, a) for a in GRID]
    assert regions == list(range(11))
    assert encoder.shape[2] == 12
    else_region = len(edges) - 1
    assert bin_index(edges, 30.0) == bin_index(edges, -30.0) == else_region == 11


@pytest.mark.parametrize(("units", "past"), [(2, 1), (3, 2), (4, 3), (4, 4), (5, 4), (6, 6)])
def test_exact_angle_is_markov_at_p_at_least_n_minus_1(units: int, past: int) -> None:
    """With the config's own edges every (head region, history) comes from one state, and
    markov-check's exact-angle count agrees (0 aliased); at p = N-2 it is aliased."""
    edges = load_config(CONFIG_DIR / "exact_angle.toml").encoding.angle_edges
    for p, markov in ((past, True), (units - 2, False)):
        if p < 0:
            continue
        groups: dict[tuple[int, tuple[int, ...]], set[object]] = {}
        for state, hist in enumerate_histories(units, p):
            groups.setdefault((bin_index(edges, state.angles[0]), hist), set()).add(state)
        aliased = sum(1 for g in groups.values() if len(g) > 1)
        assert (aliased == 0) == markov
        assert markov_check(units, p, angle_bin_deg=5)["aliased_observations"] == aliased


# -- the body-scaled goal -------------------------------------------------------------
def _body(units: int) -> TrainConfig:
    return load_config(CONFIG_DIR / "body_goal.toml", **{"robot.units": units})


def test_body_goal_is_the_paper_task_at_nine_units() -> None:
    body, paper = _body(9), TrainConfig()
    assert (body.task.goal, body.task.max_steps) == (paper.task.goal, paper.task.max_steps)
    assert diff_configs(body, paper) == [
        "task.goal_scaling",
        "task.reference_goal",
    ]


@pytest.mark.parametrize(
    ("units", "goal"),
    [
        *[(7, (-2.4, 2.4)), (9, (-3.0, 3.0)), (11, (-3.6, 3.6))],
        *[(13, (-4.2, 4.2)), (15, (-4.8, 4.8)), (4, (-1.5, 1.5))],
    ],
)
def test_body_goal_keeps_bearing_and_body_lengths(units: int, goal: tuple) -> None:
    """(N + 1)/10 times the paper's offset; the radius (0.5 m) and cap (400) stay."""
    config = _body(units)
    assert config.task.goal == goal
    assert (config.task.max_steps, config.task.goal_radius) == (400, 0.5)


def test_body_goal_rescales_from_the_reference_not_from_the_last_body(tmp_path) -> None:
    """Mutation: scaling the current goal on a units change would give (-3.36, 3.36) here."""
    at13 = _body(13)
    path = tmp_path / "run.toml"
    path.write_text(at13.to_toml(), encoding="utf-8")
    again = load_config(path)
    assert again == at13
    assert again.replace(**{"robot.units": 7}) == _body(7)
    assert again.replace(**{"robot.units": 7}).task.goal == (-2.4, 2.4)


def test_body_goal_refuses_direct_goal_overrides_and_freezes_on_request() -> None:
    config = _body(11)
    with pytest.raises(ConfigError, match=r"derived under task\.goal_scaling"):
        config.replace(**{"task.goal": (1.0, 1.0)})
    frozen = config.fixed_task()
    assert frozen.task.goal_scaling == "fixed"
    assert frozen.task.goal == (-3.6, 3.6)
    assert frozen.replace(**{"task.goal": (1.0, 1.0)}).task.goal == (1.0, 1.0)
    assert frozen.replace(**{"robot.units": 7}).task.goal == (-3.6, 3.6)  # fixed from now on
    moved = config.replace(**{"task.reference_goal": (-1.5, 1.5)})
    assert moved.task.goal == (-1.8, 1.8)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"task.goal_scaling": "meters"}, "task.goal_scaling"),
        ({"task.reference_goal": (1.0, 2.0)}, "unset unless"),
        ({"task.goal_scaling": "body", "task.reference_goal": (1.0,)}, "reference_goal"),
        ({"task.goal_scaling": "body", "task.reference_units": 0}, "reference_units"),
    ],
)
def test_goal_scaling_validation(overrides: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_config(None, **overrides)
