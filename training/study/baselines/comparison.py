"""Baselines on the paper's task and physics, next to the proposed learner: the
rows of the comparison table and its markdown and CSV forms.

* ``proposed``: the paper's learner (head-only state, propagation of motion).
* ``random``: head actions drawn uniformly, propagated as usual.
* ``whole_body``: the "original" method of eqs. (8)–(9), in
  :mod:`training.learners.whole_body` (N ≤ 4).
* ``designed_gait``: a hand-written serpenoid-like gait, in :mod:`training.learners.gait`.

Each method is a learner of :data:`training.learners.base.LEARNERS` (its class, for the
columns only it has: a Q-table, simulation time); every one steps the same task (an
:class:`training.learner.assembly.Episode`, or, for the whole-body learner, which moves
every joint, the task's own :func:`training.learner.task.judge` and
:func:`training.learner.task.joint_blocked`).
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from training.learner.config import TrainConfig
from training.learner.metrics import History, history_metrics, outcome_counts, successes
from training.learner.qtable import QTable
from training.learner.task import OUTCOMES, SUCCESS
from training.learners.gait import GAIT_GRID, GaitLearner, GaitParams, gait_rollout
from training.learners.paper import PaperLearner
from training.learners.random_policy import RandomLearner
from training.learners.whole_body import MAX_WHOLE_BODY_UNITS, WholeBodyLearner
from training.study.markov.spaces import space_sizes
from training.study.sweep.driver import prefill_each

METHODS = ("proposed", "random", "whole_body", "designed_gait")
COLUMNS = (
    "method",
    "units",
    "trials",
    "success_rate",
    "success_rate_last10",
    "trial_to_90",
    "window",
    "steps_to_goal",
    "time_to_goal_s",
    "q_states",
    "q_actions",
    "q_table_bytes",
    "states_visited",
    "primitives_simulated",
    "wall_s",
    "note",
)


def _row(method: str, config: TrainConfig, **values: Any) -> dict[str, Any]:
    row = dict.fromkeys(COLUMNS)
    row.update(method=method, units=config.robot.units, **values)
    return row


def _learning_columns(log: History) -> dict[str, Any]:
    metrics = history_metrics(log.outcome, log.steps)
    return {
        "trials": len(log),
        "success_rate": float(successes(log.outcome).mean()),
        "success_rate_last10": metrics["success_rate_last10"],
        "trial_to_90": metrics["trial_to_90"],
        "window": metrics["window"],
    }


def _outcome_counts(log: History) -> str:
    return ", ".join(f"{name} {n}" for name, n in outcome_counts(log.outcome).items() if n)


def _table_columns(table: QTable, visited: int, misses: int, start: float) -> dict[str, Any]:
    """The Q-table size and cost columns shared by the two learning baselines."""
    return {
        "q_states": table.n_states,
        "q_actions": table.n_actions,
        "q_table_bytes": table.n_states * table.n_actions * 8,
        "states_visited": visited,
        "primitives_simulated": misses,
        "wall_s": round(time.perf_counter() - start, 2),
    }


def _tableless_columns(misses: int, start: float) -> dict[str, Any]:
    """The same columns for the methods without a Q-table (random, the designed gait)."""
    return {
        "q_states": 0,
        "q_actions": 0,
        "q_table_bytes": 0,
        "states_visited": 0,
        "primitives_simulated": misses,
        "wall_s": round(time.perf_counter() - start, 2),
    }


def _goal_columns(config: TrainConfig, outcome: str, steps: int) -> dict[str, Any]:
    if outcome != OUTCOMES[SUCCESS]:
        return {"steps_to_goal": f"fails ({outcome})", "time_to_goal_s": None}
    return {"steps_to_goal": steps, "time_to_goal_s": steps * config.physics.control_dt}


# -- proposed ---------------------------------------------------------------------
def run_proposed(config: TrainConfig, cache_dir: str | None = None) -> dict[str, Any]:
    """The paper's learner for ``config.learning.trials`` trials."""
    start = time.perf_counter()
    with PaperLearner(config, cache_dir) as learner:
        learner.fit()
        greedy = learner.greedy_rollout()
        log = learner.history
        table = learner.qtable
        visited = table.visited_states()
        misses = learner.primitives_simulated
    return _row(
        "proposed",
        config,
        **_learning_columns(log),
        **_goal_columns(config, greedy["outcome"], greedy["steps"]),
        **_table_columns(table, visited, misses, start),
        note=f"p={config.encoding.past}; outcomes: {_outcome_counts(log)}",
    )


# -- random -----------------------------------------------------------------------
def run_random(config: TrainConfig, cache_dir: str | None = None) -> dict[str, Any]:
    """Uniform random head actions with propagation, ``config.learning.trials`` trials."""
    start = time.perf_counter()
    with RandomLearner(config.replace(backend="cached"), cache_dir) as learner:
        log = learner.fit().history
        misses = learner.primitives_simulated
    win_steps = np.asarray(log.steps)[successes(log.outcome)]
    steps = float(win_steps.mean()) if win_steps.size else None
    return _row(
        "random",
        config,
        **{**_learning_columns(log), "trial_to_90": None},
        steps_to_goal=round(steps, 1) if steps is not None else "never reached",
        time_to_goal_s=steps * config.physics.control_dt if steps is not None else None,
        **_tableless_columns(misses, start),
        note=f"steps to goal: mean over successful trials; outcomes: {_outcome_counts(log)}",
    )


def run_designed_gait(
    config: TrainConfig,
    cache_dir: str | None = None,
    params: GaitParams | None = None,
    grid: Sequence[GaitParams] = GAIT_GRID,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The default gait's row, and one line per grid point (amplitude × steering gain)."""
    params = params or GaitParams()
    start = time.perf_counter()
    with GaitLearner(config.replace(backend="cached"), cache_dir, params) as learner:
        main = learner.greedy_rollout()
        grid_rows = [
            {**vars(p), **gait_rollout(config, p, learner.parts)} for p in grid if p != params
        ]
        misses = learner.parts.backend.primitives_simulated
    wins = [r for r in grid_rows if r["outcome"] == OUTCOMES[SUCCESS]]
    best = min(wins, key=lambda r: r["steps"]) if wins else None
    note = (
        f"A={params.amplitude_deg}°, gain={params.steer_gain}, c_max={params.max_offset_deg}°; "
        f"grid: {len(wins)}/{len(grid_rows)} reach the goal"
        + (
            f", best {best['steps']} steps (A={best['amplitude_deg']}°, gain={best['steer_gain']})"
            if best
            else ""
        )
    )
    row = _row(
        "designed_gait",
        config,
        trials=1,
        success_rate=float(main["outcome"] == OUTCOMES[SUCCESS]),
        success_rate_last10=None,
        trial_to_90=0,
        window=None,
        **_goal_columns(config, main["outcome"], main["steps"]),
        **_tableless_columns(misses, start),
        note=note,
    )
    return row, grid_rows


def run_whole_body(config: TrainConfig, cache_dir: str | None = None) -> dict[str, Any]:
    """The whole-body learner for ``config.learning.trials`` trials (N <= 4)."""
    start = time.perf_counter()
    with WholeBodyLearner(config, cache_dir) as learner:
        log = learner.fit().history
        greedy = learner.greedy_rollout()
        table = learner.qtable
        visited = table.visited_states()
        misses, sim_s = learner.primitives_simulated, learner.sim_s
    possible = (2 * config.task.joint_limit_deg // abs(config.task.actions_deg[0]) + 1) ** (
        config.robot.units
    ) * len(learner.deltas)
    return _row(
        "whole_body",
        config,
        **_learning_columns(log),
        **_goal_columns(config, greedy["outcome"], greedy["steps"]),
        **_table_columns(table, visited, misses, start),
        note=(
            f"{sim_s:.0f} s simulating new (shape, target) pairs of up to {possible:,} "
            f"possible; outcomes: {_outcome_counts(log)}"
        ),
    )


def whole_body_size_row(config: TrainConfig) -> dict[str, Any]:
    """What the whole-body table would need at ``config``'s N (not run)."""
    enc = config.encoding
    sizes = space_sizes(
        config.robot.units,
        enc.distance_regions * enc.direction_regions,
        enc.angle_regions,
        len(config.task.actions_deg),
    )
    return _row(
        "whole_body",
        config,
        q_states=sizes["S_os"],
        q_actions=sizes["S_oa"],
        q_table_bytes=sizes["original_q_bytes"],
        note=f"not run (N > {MAX_WHOLE_BODY_UNITS}): size from eqs. (8)-(9)",
    )


# -- the comparison ---------------------------------------------------------------
def run_baselines(
    config: TrainConfig,
    whole_body_units: Sequence[int] = (2, 3, 4),
    whole_body_trials: int = 300,
    cache_dir: str | None = None,
    jobs: int | None = None,
    progress: bool = False,
    notify: Callable[[str], None] = lambda message: None,
) -> dict[str, Any]:
    """Every method at ``config``'s N, plus whole-body vs proposed at each small N.

    The proposed learner at a small N uses ``p = N - 1``, the memory at which the
    paper's observation becomes Markov (with the exact head angle).
    """
    rows: list[dict[str, Any]] = []
    units = config.robot.units
    prefill_each(config, [units], cache_dir, jobs=jobs, progress=progress, notify=notify)
    notify(f"proposed N={units}, {config.learning.trials} trials")
    rows.append(run_proposed(config, cache_dir))
    notify(f"random N={units}, {config.learning.trials} trials")
    rows.append(run_random(config, cache_dir))
    notify(f"designed gait N={units}")
    gait_row, gait_grid = run_designed_gait(config, cache_dir)
    rows.append(gait_row)
    if units > MAX_WHOLE_BODY_UNITS:
        rows.append(whole_body_size_row(config))
    for n in sorted(set(whole_body_units) | ({units} if units <= MAX_WHOLE_BODY_UNITS else set())):
        small = config.replace(
            **{"robot.units": n, "learning.trials": whole_body_trials, "encoding.past": n - 1}
        )
        prefill_each(small, [n], cache_dir, jobs=jobs, progress=progress, notify=notify)
        notify(f"whole-body N={n}, {whole_body_trials} trials")
        rows.append(run_whole_body(small, cache_dir))
        notify(f"proposed N={n}, {whole_body_trials} trials")
        rows.append(run_proposed(small, cache_dir))
    return {"rows": rows, "gait_grid": gait_grid}


def _fmt(value: Any, column: str) -> str:
    if value is None:
        return "–"
    if column.startswith("success_rate"):
        return f"{value:.2%}" if 0 < value < 0.01 else f"{value:.1%}"
    if column == "q_table_bytes":
        from training.study.markov.spaces import format_bytes

        return format_bytes(int(value))
    if isinstance(value, int) and not isinstance(value, bool):
        return f"{value:,}"
    if isinstance(value, float):
        return f"{value:.3g}" if column != "wall_s" else f"{value:.1f}"
    return str(value)


MARKDOWN_COLUMNS = (
    ("method", "method"),
    ("units", "N"),
    ("trials", "trials"),
    ("success_rate", "success (all trials)"),
    ("success_rate_last10", "success (last 10%)"),
    ("trial_to_90", "trials to 90%"),
    ("steps_to_goal", "steps to goal"),
    ("time_to_goal_s", "time to goal (s)"),
    ("q_states", "Q states"),
    ("q_actions", "Q actions"),
    ("q_table_bytes", "Q table (dense)"),
    ("states_visited", "states visited"),
    ("primitives_simulated", "new primitives"),
    ("wall_s", "wall (s)"),
    ("note", "note"),
)


def baselines_markdown(rows: Sequence[dict[str, Any]]) -> str:
    header = "| " + " | ".join(label for _, label in MARKDOWN_COLUMNS) + " |"
    lines = [header, "|" + "---|" * len(MARKDOWN_COLUMNS)]
    for row in rows:
        lines.append("| " + " | ".join(_fmt(row.get(c), c) for c, _ in MARKDOWN_COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def gait_grid_markdown(grid: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| A (°) | gain | c_max (°) | outcome | steps | final distance (m) |",
        "|---|---|---|---|---|---|",
    ]
    for r in grid:
        lines.append(
            f"| {r['amplitude_deg']} | {r['steer_gain']} | {r['max_offset_deg']} | "
            f"{r['outcome']} | {r['steps']} | {r['final_distance']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def baselines_csv(rows: Sequence[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow(["" if row.get(c) is None else row[c] for c in COLUMNS])
    return buffer.getvalue()
