"""One cell of a sweep: an ``(N, p, seed, trials)`` training run, its config and its record.

A cell's config is the sweep's base config (every key but the four
:data:`CELL_KEYS`) with the cell's values; :func:`run_cell` trains it and returns
the record the sweep writes to ``cells/<cell>.json``.  Everything here pickles
cheaply (plain mappings and a frozen dataclass), so worker processes and Ray tasks
call :func:`run_cell` directly.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from snake_bullet.configio import from_mapping
from snake_bullet.errors import ConfigError, expected
from snake_bullet.io import atomic_write_bytes
from training.config import TrainConfig
from training.metrics import history_metrics, outcome_counts, success_curve
from training.task import OUTCOMES, SUCCESS

#: Per-cell keys; everything else in the config is shared by the whole sweep.
CELL_KEYS = ("robot.units", "encoding.past", "learning.seed", "learning.trials")


@dataclass(frozen=True, order=True)
class Cell:
    """One training run of the sweep."""

    units: int
    past: int
    seed: int
    trials: int

    @property
    def name(self) -> str:
        return f"N{self.units}-p{self.past}-s{self.seed}-t{self.trials}"

    def overrides(self) -> dict[str, int]:
        return dict(zip(CELL_KEYS, (self.units, self.past, self.seed, self.trials), strict=True))

    def config(self, base: TrainConfig) -> TrainConfig:
        return base.replace(**self.overrides())


def plan_cells(
    units: Iterable[int], pasts: Iterable[int], seeds: Iterable[int], trials: int
) -> list[Cell]:
    """Every (N, p, seed) combination, deduplicated and sorted; validates the axes."""
    units, pasts, seeds = sorted(set(units)), sorted(set(pasts)), sorted(set(seeds))
    for name, values, minimum in (("units", units, 1), ("past", pasts, 0), ("seeds", seeds, 0)):
        if not values:
            raise ConfigError(expected(f"sweep {name}", "at least one value", values))
        if any(isinstance(v, bool) or not isinstance(v, int) or v < minimum for v in values):
            raise ConfigError(expected(f"sweep {name}", f"integers >= {minimum}", values))
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ConfigError(expected("sweep trials", "an integer >= 1", trials))
    return [Cell(n, p, s, trials) for n in units for p in pasts for s in seeds]


def base_mapping(config: TrainConfig) -> dict[str, Any]:
    """The config as a mapping without the per-cell keys (what the cells share)."""
    data = config.to_dict()
    for key in CELL_KEYS:
        section, name = key.split(".")
        data[section].pop(name, None)
    return data


def base_config(data: dict[str, Any]) -> TrainConfig:
    return from_mapping(TrainConfig, data)


def base_digest(config: TrainConfig) -> str:
    payload = json.dumps(base_mapping(config), sort_keys=True).encode()
    return hashlib.sha256(payload).hexdigest()[:16]


def _ensure_primitives(config: TrainConfig, cache_dir: str | None, payload: bytes) -> None:
    """Write a shipped cache file where this machine's cache would be, if it has none."""
    from snake_bullet.primitives import PrimitiveCache

    cache = PrimitiveCache(
        config.robot.spec,
        config.robot.units,
        config.physics,
        cache_dir,
        notify=lambda m: None,
    )
    if not cache.path.exists():
        atomic_write_bytes(cache.path, payload)


def run_cell(
    base: dict[str, Any],
    cell: Cell,
    cache_dir: str | None = None,
    primitives: bytes | None = None,
) -> dict[str, Any]:
    """Train one cell and return its record (``row`` for results.csv plus details).

    ``base`` is :func:`base_mapping` of the sweep config (a plain mapping, so the
    call pickles cheaply to worker processes and Ray tasks).
    """
    from training.trainer import Trainer

    start = time.perf_counter()
    config = cell.config(base_config(base))
    if primitives is not None and config.backend == "cached":
        _ensure_primitives(config, cache_dir, primitives)
    with Trainer(config, cache_dir=cache_dir, progress=False) as trainer:
        trainer.learn()
        greedy = trainer.greedy_rollout()
        history = trainer.history
        states_visited = trainer.qtable.visited_states()
        n_states = trainer.qtable.n_states
        misses = trainer.backend.primitives_simulated
    wall = time.perf_counter() - start
    row: dict[str, Any] = {
        "units": cell.units,
        "past": cell.past,
        "seed": cell.seed,
        "trials": cell.trials,
        **history_metrics(history.outcome, history.steps),
        "greedy_steps": greedy["steps"] if greedy["outcome"] == OUTCOMES[SUCCESS] else "fails",
        "greedy_outcome": greedy["outcome"],
        "states_visited": states_visited,
        "n_states": n_states,
        "cache_misses": misses,
        "wall_s": round(wall, 3),
    }
    return {
        "cell": asdict(cell),
        "row": row,
        "outcome_counts": outcome_counts(history.outcome),
        "curve": success_curve(history.outcome),
        "greedy": {
            "outcome": greedy["outcome"],
            "steps": greedy["steps"],
            "final_distance": greedy["final_distance"],
            "actions": (
                "".join("-+"[a] for a in greedy["actions"])
                if len(config.task.actions_deg) == 2
                else greedy["actions"]
            ),
        },
    }


def quiet_worker() -> None:
    """Pool workers leave Ctrl-C to the parent, which terminates them (no worker tracebacks)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_cell_caught(
    task: tuple[dict[str, Any], Cell, str | None],
) -> tuple[Cell, dict[str, Any] | None, Exception | None]:
    """:func:`run_cell` for a pool worker: an error comes back instead of ending the sweep."""
    base, cell, cache_dir = task
    try:
        return cell, run_cell(base, cell, cache_dir), None
    except Exception as exc:
        return cell, None, exc
