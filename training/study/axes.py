"""The study's categorical axes, as config overrides: head-angle encoding and goal family.

``encoding``: ``paper`` (the paper's 10° head-angle bins, configs/paper.toml) or
``exact`` (one region per 5° grid angle, configs/exact_angle.toml); the bins are
read from those files, so each encoding has one home.  ``goal``: ``fixed`` (the
goal and step cap as given, at every N) or ``body`` (``task.goal_scaling =
"body"``: scaled with the body length).  An empty name keeps the base config's
own setting, so sweeps without these axes keep their cell names and results.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from snake_bullet.errors import ConfigError, expected
from training.learner.config import CONFIG_DIR, GOAL_SCALINGS, TrainConfig, load_config

#: Encoding name -> the config file whose head-angle bins it uses.
ENCODING_FILES = {"paper": "paper.toml", "exact": "exact_angle.toml"}
ENCODINGS = tuple(ENCODING_FILES)
GOALS = GOAL_SCALINGS


@cache
def _angle_bins(name: str) -> tuple[tuple[float, ...], int]:
    encoding = load_config(CONFIG_DIR / ENCODING_FILES[name]).encoding
    return encoding.angle_edges, encoding.angle_regions


def check_axis(axis: str, values: tuple[str, ...]) -> tuple[str, ...]:
    """The values of a categorical axis, validated ("" = the base config's own)."""
    allowed = {"encoding": ENCODINGS, "goal": GOALS}[axis]
    bad = [v for v in values if v and v not in allowed]
    if bad or not values:
        raise ConfigError(expected(f"sweep {axis}s", f"names from {allowed}", list(values)))
    return values


def apply_axes(config: TrainConfig, encoding: str = "", goal: str = "") -> TrainConfig:
    """``config`` with the named encoding's angle bins and goal family."""
    overrides: dict[str, Any] = {}
    if encoding:
        check_axis("encoding", (encoding,))
        edges, regions = _angle_bins(encoding)
        overrides |= {"encoding.angle_edges": edges, "encoding.angle_regions": regions}
    if goal and goal != config.task.goal_scaling:
        check_axis("goal", (goal,))
        task = config.task
        if goal == "body":
            overrides["task.goal_scaling"] = "body"
        else:  # body -> fixed: the reference goal and cap at every N
            overrides |= {
                "task.goal_scaling": "fixed",
                "task.goal": task.reference_goal,
                "task.reference_goal": (),
            }
    return config.replace(**overrides) if overrides else config
