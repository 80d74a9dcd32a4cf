"""The measures of the task-family study (``benchmarks/task_family.py``).

* Forward: the head's displacement along ``task.direction`` per step, in body lengths
  ((N + 1) links), of a greedy Q-table, of the designed gait, and of training trials
  (whose returns telescope to 100 × the head's progress, less the joint penalty).
* Waypoints: waypoints reached per episode and steps per waypoint, of a Q-table's greedy
  policy on *any* waypoints config (:func:`waypoint_episodes`: a square-trained table on
  random sequences, or the other way round), and of training trials.

Every function reads the config's own task: a Q-table is indexed by the encoder's
states, which depend on N, p and the bins only, so a table trained on one waypoints
config indexes the same states on another.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from snake_bullet.errors import ConfigError, expected
from training.learner.assembly import Assembly, assemble
from training.learner.config import TrainConfig
from training.learner.family import ForwardTask, WaypointsTask, forward_unit
from training.learner.metrics import History, tail_length
from training.learner.task import OUTCOMES, SUCCESS, TIMEOUT
from training.learners.gait import DesignedGait, GaitParams

#: A greedy policy: the action for an encoder state index.
Policy = Callable[[int], int]


def body_length(config: TrainConfig) -> float:
    """(N + 1) links of the robot's link length (m)."""
    return (config.robot.units + 1) * config.robot.spec.link_length


def _require(config: TrainConfig, name: str) -> None:
    if config.task.name != name:
        raise ConfigError(expected("task.name", name, config.task.name))


def forward_trial(
    config: TrainConfig, parts: Assembly, act: Callable[[Any], int], *, gait: bool = False
) -> dict[str, Any]:
    """One deterministic Forward trial from the start: ``act(state)`` (or, with ``gait``,
    ``act(direction °)``) until an outcome.  Returns the outcome, the steps, the head's
    progress along the direction (m), the speed (progress / steps, in body lengths per
    step), and the poses and shapes for a figure."""
    _require(config, "forward")
    ux, uy = forward_unit(config)
    task = parts.episode()
    poses, shapes = [task.pose], [task.angles]
    outcome = TIMEOUT
    for _ in range(config.task.max_steps):
        observation = task.observation()[1] if gait else task.state()
        result = task.step(act(observation))
        poses.append(task.pose)
        shapes.append(task.angles)
        if result.outcome is not None:
            outcome = result.outcome
            break
    progress = (task.pose[0] - poses[0][0]) * ux + (task.pose[1] - poses[0][1]) * uy
    return {
        "outcome": OUTCOMES[outcome],
        "steps": task.steps,
        "progress_m": progress,
        "speed_bl_per_step": progress / task.steps / body_length(config),
        "poses": poses,
        "shapes": shapes,
    }


def gait_forward(config: TrainConfig, params: GaitParams, parts: Assembly) -> dict[str, Any]:
    """The designed gait's Forward trial (:func:`forward_trial`)."""
    gait = DesignedGait(config, params)
    return forward_trial(config, parts, gait.act, gait=True)


def gait_grid(
    config: TrainConfig,
    amplitudes: Sequence[int],
    gains: Sequence[float] = (0.0,),
    cache_dir: str | None = None,
) -> list[dict[str, Any]]:
    """The designed gait's Forward speed at every (amplitude, steer gain), best first.
    The triangle's period is 4 × amplitude / step (it follows from the amplitude)."""
    _require(config, "forward")
    rows = []
    with assemble(config, cache_dir=cache_dir, progress=False) as parts:
        for amplitude in amplitudes:
            for gain in gains:
                params = GaitParams(amplitude_deg=amplitude, steer_gain=gain)
                trial = gait_forward(config, params, parts)
                rows.append(
                    {
                        "amplitude_deg": amplitude,
                        "steer_gain": gain,
                        "period_steps": DesignedGait(config, params).period,
                        "outcome": trial["outcome"],
                        "steps": trial["steps"],
                        "speed_bl_per_step": trial["speed_bl_per_step"],
                    }
                )
    rows.sort(key=lambda r: -r["speed_bl_per_step"])
    return rows


def forward_tail(history: History, config: TrainConfig, fraction: float = 0.1) -> float:
    """Mean speed (body lengths per step) of the last ``fraction`` of trials: each trial's
    head progress (its return less a joint penalty, over ``forward_reward_per_m``) over
    its steps."""
    _require(config, "forward")
    task = ForwardTask(config)
    n = tail_length(len(history), fraction)
    speeds = []
    for outcome, steps, ret in zip(
        history.outcome[-n:], history.steps[-n:], history.returns[-n:], strict=True
    ):
        speeds.append(task.progress_in(outcome, ret) / steps)
    return float(np.mean(speeds)) / body_length(config)


def waypoint_episodes(
    config: TrainConfig,
    policy: Policy,
    episodes: int,
    seed: int,
    cache_dir: str | None = None,
    record: bool = False,
) -> list[dict[str, Any]]:
    """``episodes`` greedy episodes of ``policy`` on ``config``'s waypoints task (a fixed
    sequence is the same every episode; random ones are drawn from ``seed``'s stream).

    Each row: the waypoints in the sequence, those reached, the steps, the step at which
    the last one reached was reached (0 if none), and the outcome; with ``record``, also
    the sequence (``targets``) and the head poses and body shapes of every step."""
    _require(config, "waypoints")
    rng = np.random.default_rng(seed)
    rows = []
    with assemble(config, cache_dir=cache_dir, progress=False) as parts:
        task = parts.episode(rng=rng)
        for _ in range(episodes):
            state = task.reset()
            assert isinstance(task.task, WaypointsTask)
            last, outcome = 0, TIMEOUT
            poses, shapes = [task.pose], [task.angles]
            while True:
                result = task.step(policy(state))
                poses.append(task.pose)
                shapes.append(task.angles)
                if result.terms.get("goal", 0.0) > 0:
                    last = task.steps
                if result.outcome is not None:
                    outcome = result.outcome
                    break
                state = task.state()
            row: dict[str, Any] = {
                "waypoints": len(task.task.targets),
                "reached": task.task.reached,
                "steps": task.steps,
                "steps_to_last": last,
                "outcome": OUTCOMES[outcome],
            }
            if record:
                row.update(targets=list(task.task.targets), poses=poses, shapes=shapes)
            rows.append(row)
    return rows


def steps_per_waypoint(rows: Sequence[dict[str, Any]]) -> float:
    """Steps to the last waypoint reached over the waypoints reached, summed over the rows
    (NaN when none was reached)."""
    reached = sum(r["reached"] for r in rows)
    return sum(r["steps_to_last"] for r in rows) / reached if reached else math.nan


def waypoint_tail(history: History, config: TrainConfig) -> dict[str, float]:
    """The last 10% of training trials: mean waypoints reached (each trial's return less
    its penalty, over ``reward_goal``), the success rate, and the steps per waypoint of
    the successful trials (steps / the sequence's length; NaN without one)."""
    _require(config, "waypoints")
    task = config.task
    count = len(task.waypoints) if task.waypoints is not None else (task.waypoint_count or 0)
    rules = WaypointsTask(config)
    n = tail_length(len(history))
    reached, success_steps = [], []
    for outcome, steps, ret in zip(
        history.outcome[-n:], history.steps[-n:], history.returns[-n:], strict=True
    ):
        reached.append(rules.reached_in(outcome, ret))
        if outcome == SUCCESS:
            success_steps.append(steps)
    return {
        "reached": float(np.mean(reached)),
        "success_rate": len(success_steps) / n,
        "steps_per_waypoint": (
            float(np.mean(success_steps)) / count if success_steps else math.nan
        ),
    }
