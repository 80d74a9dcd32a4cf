"""``TrainConfig``: the paper's defaults, TOML round trips, and refusals at the boundary."""

from __future__ import annotations

import math

import pytest

from snake_bullet.errors import ConfigError
from training.learner.config import CONFIG_DIR, TrainConfig, diff_configs, load_config


def _write(tmp_path, text: str, name: str = "c.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- defaults ---------------------------------------------------------------------------
def test_defaults_are_the_paper_values():
    c = TrainConfig()
    assert load_config() == c
    assert c.robot.units == 9
    assert (c.learning.alpha, c.learning.gamma, c.learning.temperature) == (0.5, 0.9, 1.0)
    assert c.encoding.past == 8
    assert c.encoding.distance_edges == (0.0, 0.5, 1.0, 1.5, 2.0, 2.5)
    assert c.encoding.direction_edges == tuple(float(v) for v in range(-90, 91, 20))
    assert c.encoding.angle_edges == (-25.0, -15.0, -5.0, 5.0, 15.0, 25.0)
    assert (c.encoding.distance_regions, c.encoding.direction_regions) == (6, 10)
    assert c.encoding.angle_regions == 6
    assert c.task.goal == (-3.0, 3.0)
    assert c.task.start == (0.0, 0.0, 180.0)
    assert c.task.start_pose == (0.0, 0.0, math.pi)
    assert c.task.goal_radius == 0.5
    assert c.task.actions_deg == (-5, 5)
    assert c.task.joint_limit_deg == 25
    assert c.task.direction_limit_deg == 90.0
    assert (c.task.reward_goal, c.task.penalty_direction, c.task.penalty_joint) == (
        100.0,
        -50.0,
        -50.0,
    )
    assert c.task.shape(9) == (0,) * 9
    assert c.backend == "cached"


def test_paper_toml_matches_the_defaults():
    path = CONFIG_DIR / "paper.toml"
    if not path.exists():
        pytest.skip(f"{path} not written yet")
    assert load_config(path) == TrainConfig()


# -- TOML round trips ---------------------------------------------------------------------
ROUND_TRIP_OVERRIDES = [
    {},
    {"robot.units": 5, "encoding.past": 3, "learning.seed": 12, "backend": "full"},
    {"robot.link_length": 0.15, "robot.mass": 0.4, "task.initial_shape": (5, 0, -5)}
    | {"robot.units": 3, "task.goal": (1.25, -2.5), "physics.mu_lateral": 10.0},
    {"encoding.distance_edges": (0.0, 0.75, 3.0), "encoding.distance_regions": 3}
    | {"task.actions_deg": (-10, -5, 5, 10), "learning.qtable_budget_mb": 0.001},
]


@pytest.mark.parametrize("overrides", ROUND_TRIP_OVERRIDES)
def test_toml_round_trip(tmp_path, overrides):
    config = load_config(**overrides)
    path = _write(tmp_path, config.to_toml())
    again = load_config(path)
    assert again == config
    assert again.digest() == config.digest()
    assert again.to_toml() == config.to_toml()
    assert diff_configs(again, config) == []


def test_overrides_apply_on_top_of_a_file(tmp_path):
    path = _write(tmp_path, "[learning]\nalpha = 0.25\nseed = 3\n")
    config = load_config(path, **{"learning.seed": 4, "robot.units": None})
    assert (config.learning.alpha, config.learning.seed) == (0.25, 4)
    assert config.robot.units == 9  # None keeps


def test_ints_are_accepted_for_floats(tmp_path):
    config = load_config(_write(tmp_path, "[learning]\nalpha = 1\ntemperature = 2\n"))
    assert config.learning.alpha == 1.0 and isinstance(config.learning.alpha, float)
    assert config.learning.temperature == 2.0


def test_equal_configs_have_equal_digests(tmp_path):
    config = load_config(_write(tmp_path, "[task]\ngoal = [-3, 3]\n"))
    assert config == TrainConfig()
    assert config.digest() == TrainConfig().digest()


# -- unknown keys -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "suggestion"),
    [
        ("[learning]\nalpah = 0.3\n", "alpha"),
        ("[task]\ngaol = [1.0, 2.0]\n", "goal"),
        ("[robots]\nunits = 3\n", "robot"),
        ("[encoding]\npasts = 3\n", "past"),
        ('backnd = "full"\n', "backend"),
    ],
)
def test_unknown_key_suggests_the_closest(tmp_path, text, suggestion):
    with pytest.raises(ConfigError, match=f"did you mean '{suggestion}'"):
        load_config(_write(tmp_path, text))


def test_unknown_key_far_from_any_lists_the_known_keys(tmp_path):
    with pytest.raises(ConfigError, match=r"known keys: .*alpha.*gamma"):
        load_config(_write(tmp_path, "[learning]\nzzz = 1\n"))


def test_unknown_override_suggests_the_closest():
    with pytest.raises(ConfigError, match="did you mean 'temperature'") as info:
        load_config(**{"learning.temprature": 0.5})
    assert "learning.temprature" in str(info.value)


# -- bad values ----------------------------------------------------------------------------
BAD = [
    ("robot.units", 0),
    ("robot.units", -3),
    ("robot.units", "abc"),
    ("robot.units", 2.5),
    ("robot.units", True),
    ("encoding.past", -1),
    ("encoding.past", 1.5),
    ("learning.trials", 0),
    ("learning.seed", -1),
    ("learning.alpha", 0.0),
    ("learning.alpha", 1.5),
    ("learning.gamma", 1.0),
    ("learning.temperature", 0.0),
    ("learning.temperature", math.nan),
    ("learning.qtable_budget_mb", -1.0),
    ("task.goal", (math.nan, 3.0)),
    ("task.goal", (-3.0, math.inf)),
    ("task.goal", (-3.0,)),
    ("task.goal", (0.3, 0.2)),  # within goal_radius of the start
    ("task.goal", (0.5, 0.0)),  # exactly on the radius: still "within"
    ("task.goal", (-300.0, 300.0)),  # beyond max_steps link lengths
    ("task.start", (0.0, 0.0)),
    ("task.start", (0.0, math.nan, 0.0)),
    ("task.goal_radius", 0.0),
    ("task.max_steps", 0),
    ("task.actions_deg", (5,)),
    ("task.actions_deg", (5, 5)),
    ("task.actions_deg", (0, 5)),
    ("task.actions_deg", (-5.0, 5.0)),
    ("task.initial_shape", (30,) + (0,) * 8),
    ("task.initial_shape", (0, 0)),  # wrong length for N = 9
    ("task.direction_limit_deg", 0.0),
    ("task.direction_limit_deg", 181.0),
    ("encoding.distance_edges", (0.0, 1.0, 1.0, 2.0, 2.5, 3.0)),
    ("encoding.distance_edges", (2.5, 2.0, 1.5, 1.0, 0.5, 0.0)),
    ("encoding.direction_edges", (0.0,) * 10),
    ("encoding.angle_edges", (-25.0, math.nan, -5.0, 5.0, 15.0, 25.0)),
    ("encoding.distance_regions", 5),
    ("encoding.direction_regions", 11),
    ("encoding.angle_regions", 1),
    ("backend", "gpu"),
    ("physics.friction", "ice"),
    ("physics.hz", 0.0),
    ("physics.mu_lateral", 0.1),  # must exceed mu_tangential
]


@pytest.mark.parametrize(("key", "value"), BAD, ids=[f"{k}={v!r}" for k, v in BAD])
def test_bad_values_raise_config_error(key, value):
    with pytest.raises(ConfigError):
        load_config(**{key: value})


def test_messages_name_the_key_and_the_value():
    with pytest.raises(ConfigError, match=r"learning\.trials.*>= 1.*0"):
        load_config(**{"learning.trials": 0})
    with pytest.raises(ConfigError, match=r"task\.goal.*max_steps"):
        load_config(**{"task.goal": (-300.0, 300.0)})
    with pytest.raises(ConfigError, match=r"encoding\.distance_regions"):
        load_config(**{"encoding.distance_regions": 5})


def test_goal_reach_depends_on_max_steps():
    # 3 m at 0.2 m per step needs (3 - 0.5) / 0.2 = 12.5 steps
    load_config(**{"task.goal": (-3.0, 0.0), "task.max_steps": 13})
    with pytest.raises(ConfigError):
        load_config(**{"task.goal": (-3.0, 0.0), "task.max_steps": 12})


def test_bad_values_in_a_file(tmp_path):
    with pytest.raises(ConfigError):
        load_config(_write(tmp_path, "[task]\ngoal = [nan, 3.0]\n"))
    with pytest.raises(ConfigError):
        load_config(_write(tmp_path, "[robot]\nunits = 2.5\n"))
    with pytest.raises(ConfigError):
        load_config(_write(tmp_path, "[task]\nstart = 5\n"))
    with pytest.raises(ConfigError):
        load_config(_write(tmp_path, "learning = 3\n"))


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path)  # a directory is not a config file


@pytest.mark.parametrize(
    "content", [b"this is = = not toml\n", b"[learning\nalpha = 0.5\n", b"\xff\xfe\x00bin"]
)
def test_non_toml_file(tmp_path, content):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(path)


# -- diff ---------------------------------------------------------------------------------------
def test_diff_configs_lists_dotted_keys():
    a = TrainConfig()
    assert diff_configs(a, a) == []
    b = a.replace(
        **{"learning.alpha": 0.3, "robot.units": 5, "backend": "full", "robot.radius": 0.02}
    )
    expected = ["backend", "learning.alpha", "robot.radius", "robot.units"]
    assert diff_configs(a, b) == expected
    assert diff_configs(b, a) == expected


def test_replace_is_a_validated_copy():
    a = TrainConfig()
    b = a.replace(**{"encoding.past": 2})
    assert a.encoding.past == 8 and b.encoding.past == 2
    with pytest.raises(ConfigError):
        a.replace(**{"encoding.past": -2})


def test_digest_ignores_trials_only_when_asked():
    a = TrainConfig()
    b = a.replace(**{"learning.trials": 10})
    assert a.digest() != b.digest()
    assert a.digest(exclude_trials=True) == b.digest(exclude_trials=True)
    assert a.digest(exclude_trials=True) != a.replace(**{"learning.seed": 1}).digest(
        exclude_trials=True
    )
