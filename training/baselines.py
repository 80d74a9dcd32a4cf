"""Baselines on the paper's task and physics, next to the proposed learner.

* ``proposed``: the paper's learner (head-only state, propagation of motion).
* ``random``: head actions drawn uniformly, propagated as usual.
* ``whole_body``: the "original" method of eqs. (8)–(9).  The state is every
  joint's angle region (the head's bins, one per joint) and the head-position
  regions; an action is one Δ ∈ ``task.actions_deg`` for *every* joint
  (``A^N`` actions), with no propagation.  Any ``(shape, target)`` pair can
  occur, so primitives come straight from
  :meth:`snake_bullet.primitives.PrimitiveCache.get`, simulated on a miss, in a
  cache of their own (``<cache>/whole-body``).  Limited to N ≤ 4.
* ``designed_gait``: a hand-written serpenoid-like gait.  The head angle runs a
  triangle wave of amplitude A around a centre c in action steps, propagated
  down the body as usual; the centre steers: ``c = clip(-gain · d̄, ±c_max)``,
  d̄ the goal direction (degrees, head frame) averaged over the last period.
  Positive joint angles turn the body clockwise (yaw decreases) with the
  default unit, so a goal to the right (d̄ < 0) shifts c up.

Every method uses the same :class:`training.config.TaskConfig` rules: goal
radius, the ±direction limit, the joint-limit penalty and the step cap.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.backends import Backend
from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import compose
from snake_bullet.propagation import ShapeGraph
from training.config import TrainConfig
from training.encoding import StateEncoder, bin_index, goal_observation
from training.policy import boltzmann_choice
from training.qtable import QTable
from training.spaces import space_sizes
from training.sweep import history_metrics, prefill
from training.task import (
    OUTCOMES,
    PENALTY_DIRECTION,
    PENALTY_JOINT,
    SUCCESS,
    TIMEOUT,
    ReachTask,
    make_graph,
)

METHODS = ("proposed", "random", "whole_body", "designed_gait")
#: The whole-body learner's primitives grow as 11^N · 2^N: beyond 4 it cannot be filled.
MAX_WHOLE_BODY_UNITS = 4
WHOLE_BODY_CACHE = "whole-body"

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


class TrialLog:
    """Outcome code and step count per trial."""

    def __init__(self) -> None:
        self.outcome: list[int] = []
        self.steps: list[int] = []

    def add(self, outcome: int, steps: int) -> None:
        self.outcome.append(outcome)
        self.steps.append(steps)


def _row(method: str, config: TrainConfig, **values: Any) -> dict[str, Any]:
    row = dict.fromkeys(COLUMNS)
    row.update(method=method, units=config.robot.units, **values)
    return row


def _learning_columns(log: TrialLog) -> dict[str, Any]:
    metrics = history_metrics(log.outcome, log.steps)
    wins = np.asarray(log.outcome) == SUCCESS
    return {
        "trials": len(log.outcome),
        "success_rate": float(wins.mean()),
        "success_rate_last10": metrics["success_rate_last10"],
        "trial_to_90": metrics["trial_to_90"],
        "window": metrics["window"],
    }


def _outcome_counts(log: TrialLog) -> str:
    counts = np.bincount(np.asarray(log.outcome, dtype=np.int64), minlength=len(OUTCOMES))
    return ", ".join(f"{name} {n}" for name, n in zip(OUTCOMES, counts.tolist(), strict=True) if n)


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


def _goal_columns(config: TrainConfig, outcome: str, steps: int) -> dict[str, Any]:
    if outcome != OUTCOMES[SUCCESS]:
        return {"steps_to_goal": f"fails ({outcome})", "time_to_goal_s": None}
    return {"steps_to_goal": steps, "time_to_goal_s": steps * config.physics.control_dt}


def _cache_backend(config: TrainConfig, cache_dir: str | None, graph: ShapeGraph) -> Backend:
    """The cached backend on ``graph`` (node ids are per graph: share it with the task)."""
    from snake_bullet.backends import make_backend

    return make_backend(
        "cached",
        config.robot.spec,
        config.robot.units,
        config.physics,
        graph,
        config.task.start_pose,
        cache_dir,
    )


# -- proposed ---------------------------------------------------------------------
def run_proposed(config: TrainConfig, cache_dir: str | None = None) -> dict[str, Any]:
    """The paper's learner for ``config.learning.trials`` trials."""
    from training.trainer import Trainer

    start = time.perf_counter()
    with Trainer(config, cache_dir=cache_dir) as trainer:
        trainer.learn()
        greedy = trainer.greedy_rollout()
        log = TrialLog()
        for o, s in zip(trainer.history.outcome, trainer.history.steps, strict=True):
            log.add(o, s)
        table = trainer.qtable
        visited = table.visited_states()
        misses = trainer.backend.primitives_simulated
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
    graph = make_graph(config)
    encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
    backend = _cache_backend(config, cache_dir, graph)
    rng = np.random.default_rng(config.learning.seed)
    log = TrialLog()
    try:
        task = ReachTask(config, backend, graph, encoder)
        n_actions = len(config.task.actions_deg)
        for _ in range(config.learning.trials):
            task.reset()
            actions = rng.integers(n_actions, size=config.task.max_steps).tolist()
            for action in actions:
                result = task.step(action)
                if result.outcome is not None:
                    log.add(result.outcome, task.steps)
                    break
        misses = backend.primitives_simulated
    finally:
        backend.close()
    wins = np.asarray(log.outcome) == SUCCESS
    win_steps = np.asarray(log.steps)[wins]
    steps = float(win_steps.mean()) if win_steps.size else None
    return _row(
        "random",
        config,
        **{**_learning_columns(log), "trial_to_90": None},
        steps_to_goal=round(steps, 1) if steps is not None else "never reached",
        time_to_goal_s=steps * config.physics.control_dt if steps is not None else None,
        q_states=0,
        q_actions=0,
        q_table_bytes=0,
        states_visited=0,
        primitives_simulated=misses,
        wall_s=round(time.perf_counter() - start, 2),
        note=f"steps to goal: mean over successful trials; outcomes: {_outcome_counts(log)}",
    )


# -- designed gait ----------------------------------------------------------------
@dataclass(frozen=True)
class GaitParams:
    """Triangle head wave (amplitude, degrees) with a steering offset of its centre."""

    amplitude_deg: int = 20
    steer_gain: float = 0.2
    max_offset_deg: int = 10

    def __post_init__(self) -> None:
        if self.amplitude_deg <= 0 or self.max_offset_deg < 0:
            raise ConfigError(expected("gait amplitude / offset", "> 0 / >= 0", self))
        if not math.isfinite(self.steer_gain):
            raise ConfigError(expected("gait steer_gain", "a finite number", self.steer_gain))


class DesignedGait:
    """Head controller: next action index from the goal direction history."""

    def __init__(self, config: TrainConfig, params: GaitParams) -> None:
        actions = config.task.actions_deg
        if len(actions) != 2 or actions[0] != -actions[1]:
            raise ConfigError(
                expected("task.actions_deg for the designed gait", "(-d, +d)", actions)
            )
        self.step = abs(actions[0])
        self.up = actions.index(self.step)
        self.limit = config.task.joint_limit_deg
        self.params = params
        self.period = max(2, 4 * params.amplitude_deg // self.step)
        self.reset()

    def reset(self) -> None:
        self.theta, self.direction_up = 0, True
        self.seen: list[float] = []

    def centre(self) -> int:
        window = self.seen[-self.period :]
        mean = sum(window) / len(window) if window else 0.0
        raw = -self.params.steer_gain * mean
        cmax = self.params.max_offset_deg
        return int(self.step * round(max(-cmax, min(cmax, raw)) / self.step))

    def act(self, direction_deg: float) -> int:
        self.seen.append(direction_deg)
        c = self.centre()
        hi = min(self.limit, c + self.params.amplitude_deg)
        lo = max(-self.limit, c - self.params.amplitude_deg)
        if self.direction_up and self.theta + self.step > hi:
            self.direction_up = False
        elif not self.direction_up and self.theta - self.step < lo:
            self.direction_up = True
        self.theta += self.step if self.direction_up else -self.step
        return self.up if self.direction_up else 1 - self.up


def gait_rollout(
    config: TrainConfig, params: GaitParams, backend: Backend, graph: ShapeGraph
) -> dict[str, Any]:
    """One deterministic trial of the designed gait on ``backend`` (built on ``graph``)."""
    task = ReachTask(config, backend, graph, StateEncoder(config.encoding, 2))
    gait = DesignedGait(config, params)
    outcome = TIMEOUT
    for _ in range(config.task.max_steps):
        _, direction = task.observation()
        result = task.step(gait.act(direction))
        if result.outcome is not None:
            outcome = result.outcome
            break
    return {
        "outcome": OUTCOMES[outcome],
        "steps": task.steps,
        "final_distance": task.observation()[0],
    }


GAIT_GRID = tuple(GaitParams(a, g, 10) for a in (10, 15, 20, 25) for g in (0.0, 0.1, 0.2, 0.4, 0.8))


def run_designed_gait(
    config: TrainConfig,
    cache_dir: str | None = None,
    params: GaitParams | None = None,
    grid: Sequence[GaitParams] = GAIT_GRID,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The default gait's row, and one line per grid point (amplitude × steering gain)."""
    params = params or GaitParams()
    start = time.perf_counter()
    graph = make_graph(config)
    backend = _cache_backend(config, cache_dir, graph)
    try:
        main = gait_rollout(config, params, backend, graph)
        grid_rows = [
            {**vars(p), **gait_rollout(config, p, backend, graph)} for p in grid if p != params
        ]
        misses = backend.primitives_simulated
    finally:
        backend.close()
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
        q_states=0,
        q_actions=0,
        q_table_bytes=0,
        states_visited=0,
        primitives_simulated=misses,
        wall_s=round(time.perf_counter() - start, 2),
        note=note,
    )
    return row, grid_rows


def periodic_gait_speeds(
    config: TrainConfig,
    max_period: int = 12,
    steps: int = 120,
    cache_dir: str | None = None,
    top: int = 3,
) -> list[dict[str, Any]]:
    """The fastest zero-mean periodic head-action patterns (period <= ``max_period``).

    Each pattern (a string of ``+``/``-`` with as many of each) is repeated from the
    straight start for ``steps`` steps, propagated as usual and ignoring the goal;
    the speed is the head displacement over the second half divided by its steps.
    It bounds what any head-only policy can do at this N: a body that cannot
    move fast enough under *every* such pattern cannot reach a distant goal.
    """
    graph = make_graph(config)
    backend = _cache_backend(config, cache_dir, graph)
    n_actions = len(config.task.actions_deg)
    if n_actions != 2:
        raise ConfigError(expected("task.actions_deg for +/- patterns", "two actions", n_actions))
    results: list[dict[str, Any]] = []
    try:
        for length in range(2, max_period + 1, 2):
            for pattern in itertools.product((0, 1), repeat=length):
                if 2 * sum(pattern) != length:
                    continue
                node, x, y, yaw, half = graph.root, 0.0, 0.0, 0.0, (0.0, 0.0)
                for k in range(steps):
                    a = pattern[k % length]
                    succ = graph.successors(node)[a]
                    if succ < 0:
                        break
                    x, y, yaw = compose((x, y, yaw), backend.transition(node, a))
                    node = succ
                    if k == steps // 2 - 1:
                        half = (x, y)
                else:
                    speed = math.hypot(x - half[0], y - half[1]) / (steps - steps // 2)
                    results.append(
                        {
                            "pattern": "".join("-+"[a] for a in pattern),
                            "speed_m_per_step": speed,
                            "turn_deg": math.degrees(yaw),
                        }
                    )
    finally:
        backend.close()
    results.sort(key=lambda r: -r["speed_m_per_step"])
    return results[:top]


# -- whole-body Q-learning --------------------------------------------------------
class WholeBodyLearner:
    """Eqs. (8)–(9): state = every joint's angle region + head position; A^N joint actions."""

    def __init__(self, config: TrainConfig, cache_dir: str | None = None) -> None:
        from snake_bullet.primitives import PrimitiveCache, default_cache_dir

        units = config.robot.units
        if units > MAX_WHOLE_BODY_UNITS:
            raise ConfigError(
                expected(
                    "whole-body units",
                    f"<= {MAX_WHOLE_BODY_UNITS} (the table and the "
                    f"primitives grow as 6^N·2^N and 11^N·2^N)",
                    units,
                )
            )
        self.config, self.task, self.units = config, config.task, units
        enc = config.encoding
        self.d_edges, self.r_edges = tuple(enc.distance_edges), tuple(enc.direction_edges)
        self.a_edges = tuple(enc.angle_edges)
        self.n_dir, self.n_ang = enc.direction_regions, enc.angle_regions
        self.deltas = list(itertools.product(config.task.actions_deg, repeat=units))
        self.n_states = enc.distance_regions * enc.direction_regions * enc.angle_regions**units
        self.qtable = QTable(self.n_states, len(self.deltas), config.learning.qtable_budget_mb)
        root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.cache = PrimitiveCache(
            config.robot.spec, units, config.physics, root / WHOLE_BODY_CACHE
        )
        self.rng = np.random.Generator(np.random.PCG64(config.learning.seed))
        self.log = TrialLog()
        self.sim_s = 0.0

    def close(self) -> None:
        self.cache.save()
        self.cache.close()

    def __enter__(self) -> WholeBodyLearner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def state(self, pose: tuple[float, float, float], shape: Sequence[int]) -> int:
        distance, direction = goal_observation(*pose, self.task.goal)
        s = bin_index(self.d_edges, distance) * self.n_dir + bin_index(self.r_edges, direction)
        for angle in shape:
            s = s * self.n_ang + bin_index(self.a_edges, angle)
        return s

    def step(
        self, pose: tuple[float, float, float], shape: tuple[int, ...], action: int, steps: int
    ) -> tuple[tuple[float, float, float], tuple[int, ...], float, int | None]:
        """One control step: ``(pose, shape, reward, outcome or None)``."""
        task = self.task
        target = tuple(a + d for a, d in zip(shape, self.deltas[action], strict=True))
        if any(abs(a) > task.joint_limit_deg for a in target):
            return pose, shape, task.penalty_joint, PENALTY_JOINT
        misses = self.cache.misses
        t0 = time.perf_counter()
        delta = self.cache.get(shape, target)
        if self.cache.misses != misses:
            self.sim_s += time.perf_counter() - t0
        pose = compose(pose, delta)
        distance, direction = goal_observation(*pose, task.goal)
        if distance <= task.goal_radius:
            return pose, target, task.reward_goal, SUCCESS
        if abs(direction) > task.direction_limit_deg:
            return pose, target, task.penalty_direction, PENALTY_DIRECTION
        if steps >= task.max_steps:
            return pose, target, 0.0, TIMEOUT
        return pose, target, 0.0, None

    def run_trials(self, count: int) -> None:
        learning, q = self.config.learning, self.qtable
        n_actions = len(self.deltas)
        start_shape = self.task.shape(self.units)
        for _ in range(count):
            pose, shape, steps = self.task.start_pose, start_shape, 0
            s = self.state(pose, shape)
            outcome: int | None = None
            while outcome is None:
                steps += 1
                a = boltzmann_choice(q.row(s), learning.temperature, float(self.rng.random()))
                pose, shape, r, outcome = self.step(pose, shape, a, steps)
                i = s * n_actions + a
                if outcome in (None, TIMEOUT):
                    s2 = self.state(pose, shape)
                    target = r + learning.gamma * max(q.row(s2))
                else:
                    s2, target = s, r
                q.values[i] += learning.alpha * (target - q.values[i])
                s = s2
            self.log.add(outcome, steps)

    def greedy_rollout(self) -> dict[str, Any]:
        pose, shape = self.task.start_pose, self.task.shape(self.units)
        outcome: int | None = None
        steps = 0
        while outcome is None:
            steps += 1
            pose, shape, _, outcome = self.step(
                pose, shape, self.qtable.greedy(self.state(pose, shape)), steps
            )
        return {"outcome": OUTCOMES[outcome], "steps": steps}


def run_whole_body(config: TrainConfig, cache_dir: str | None = None) -> dict[str, Any]:
    """The whole-body learner for ``config.learning.trials`` trials (N <= 4)."""
    start = time.perf_counter()
    with WholeBodyLearner(config, cache_dir) as learner:
        learner.run_trials(config.learning.trials)
        greedy = learner.greedy_rollout()
        table = learner.qtable
        visited = table.visited_states()
        misses, sim_s = learner.cache.misses, learner.sim_s
        log = learner.log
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
    prefill(config, [units], cache_dir, jobs=jobs, progress=progress, notify=notify)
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
        prefill(small, [n], cache_dir, jobs=jobs, progress=progress, notify=notify)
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
        from training.spaces import format_bytes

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
