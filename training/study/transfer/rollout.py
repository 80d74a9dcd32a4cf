"""Transfer across N: a head policy trained on one body, rolled out on another.

The leader-follower controller is N-agnostic in form: the learner only observes
the head (goal distance and direction, head-angle region, last ``p`` actions) and
only moves the head; propagation carries each action down whatever body follows.
The state encoding depends on the bins and ``p``, never on N, so a Q-table trained
at N indexes the same states at M.  :func:`transfer` checks exactly that (the run's
table must have the target encoder's size and action count) and rolls the policy
out greedily (argmax Q, ties to the first action) and, optionally, stochastically
(Boltzmann with the run's temperature, or another one) on a body of M units, with
the run's task at M (under ``task.goal_scaling = "body"`` the goal follows the body).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.backends import Backend
from snake_bullet.errors import ConfigError, RunDirError, expected
from snake_bullet.propagation import ShapeGraph
from training.learner.assembly import assemble
from training.learner.config import TrainConfig
from training.learner.encoding import StateEncoder
from training.learner.policy import boltzmann_choice
from training.learner.qtable import QTable
from training.learner.task import OUTCOMES, SUCCESS, TIMEOUT


def target_config(source: TrainConfig, units: int) -> TrainConfig:
    """The run's config on a body of ``units`` (straight start only: a given initial
    shape has the source body's length and no meaning on another)."""
    if source.task.initial_shape and units != source.robot.units:
        raise ConfigError(
            expected(
                "the run's task.initial_shape for transfer",
                "empty (the straight start)",
                source.task.initial_shape,
            )
        )
    return source.replace(**{"robot.units": units})


def check_applies(qtable: QTable, config: TrainConfig) -> StateEncoder:
    """The target's encoder, or a refusal if the table does not index its states."""
    encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
    if (qtable.n_states, qtable.n_actions) != (encoder.n_states, len(config.task.actions_deg)):
        raise ConfigError(
            expected(
                "the run's Q-table on the target body",
                f"{encoder.n_states:,} states x {len(config.task.actions_deg)} actions",
                f"{qtable.n_states:,} x {qtable.n_actions}",
            )
        )
    return encoder


def rollouts(
    config: TrainConfig,
    qtable: QTable,
    episodes: int,
    choose: Callable[[list[float]], int],
    cache_dir: str | None = None,
    backend: Backend | None = None,
    graph: ShapeGraph | None = None,
    on_state: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """``episodes`` trials of the policy ``choose(Q row) -> action`` on ``config``'s body.

    ``backend`` and its ``graph`` may be passed in (kept open); ``on_state(state,
    node)`` sees every observation the policy acts on, with the graph node behind it.
    """
    check_applies(qtable, config)
    owned = backend is None or graph is None
    parts = (
        assemble(config, cache_dir=cache_dir)
        if backend is None or graph is None
        else assemble(config, backend=backend, graph=graph)
    )
    outcomes: list[int] = []
    steps: list[int] = []
    try:
        task = parts.episode()
        for _ in range(episodes):
            state = task.reset()
            outcome = TIMEOUT
            while True:
                if on_state is not None:
                    on_state(state, task.node)
                result = task.step(choose(qtable.row(state)))
                if result.outcome is not None:
                    outcome = result.outcome
                    break
                state = task.state()
            outcomes.append(outcome)
            steps.append(task.steps)
        if owned:
            parts.backend.save()
    finally:
        if owned:
            parts.close()
    wins = [s for o, s in zip(outcomes, steps, strict=True) if o == SUCCESS]
    counts = np.bincount(np.asarray(outcomes, dtype=np.int64), minlength=len(OUTCOMES))
    return {
        "episodes": episodes,
        "success_rate": len(wins) / episodes,
        "steps_mean_success": float(np.mean(wins)) if wins else None,
        "steps_mean": float(np.mean(steps)),
        "outcomes": dict(zip(OUTCOMES, counts.tolist(), strict=True)),
    }


def transfer(
    run_dir: str | Path,
    units: int | None = None,
    episodes: int = 100,
    stochastic: bool = False,
    temperature: float | None = None,
    seed: int = 0,
    cache_dir: str | None = None,
    engine: str | None = None,
) -> dict[str, Any]:
    """Greedy (one deterministic trial) and, with ``stochastic``, ``episodes`` Boltzmann
    trials of a finished run's policy on a body of ``units`` (default: its own N),
    simulated by ``engine`` (default: the run's)."""
    from training.run import Run

    run = Run.open_existing(run_dir)
    table_path = run.dir / "qtable.npz"
    if not table_path.is_file():
        raise RunDirError(f"{str(run.dir)!r} has no qtable.npz (the run has not finished)")
    source = run.config
    target = target_config(source, source.robot.units if units is None else units)
    if engine is not None:
        target = target.replace(**{"physics.engine": engine})
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ConfigError(expected("episodes", "an integer >= 1", episodes))
    temp = source.learning.temperature if temperature is None else temperature
    if not temp > 0:
        raise ConfigError(expected("temperature", "> 0", temp))
    qtable = QTable.load(table_path, source.learning.qtable_budget_mb)
    check_applies(qtable, target)  # before any physics
    result: dict[str, Any] = {
        "run": str(run.dir),
        "trained_units": source.robot.units,
        "units": target.robot.units,
        "past": source.encoding.past,
        "goal": list(target.task.goal),
        "max_steps": target.task.max_steps,
    }
    greedy = rollouts(target, qtable, 1, lambda row: row.index(max(row)), cache_dir)
    result["greedy"] = {
        "outcome": next(k for k, v in greedy["outcomes"].items() if v),
        "steps": int(greedy["steps_mean"]),
    }
    if stochastic:
        rng = np.random.default_rng(seed)
        result["stochastic"] = {
            "temperature": temp,
            "seed": seed,
            **rollouts(
                target,
                qtable,
                episodes,
                lambda row: boltzmann_choice(row, temp, float(rng.random())),
                cache_dir,
            ),
        }
    return result
