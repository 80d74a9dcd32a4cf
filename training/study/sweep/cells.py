"""One cell of a sweep: an ``(N, p, seed, trials[, encoding, goal])`` training run, its
config and its record.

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
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from snake_bullet.configio import from_mapping
from snake_bullet.errors import ConfigError, expected
from snake_bullet.robot.generator import MAX_UNITS
from snake_bullet.sim.provenance import provenance
from snake_bullet.storage import atomic_write_bytes
from training.learner.config import TrainConfig
from training.learner.metrics import history_metrics, outcome_counts, success_curve
from training.learner.task import OUTCOMES, SUCCESS
from training.study.axes import apply_axes, check_axis
from training.study.sweep.budget import BudgetRule, settle_columns
from training.study.sweep.cost import check_cell_count

#: Per-cell keys; everything else in the config is shared by the whole sweep.
CELL_KEYS = ("robot.units", "encoding.past", "learning.seed", "learning.trials")
#: Boltzmann episodes of the final table that measure the visited aliasing, per cell.
ALIASING_EPISODES = 20


@dataclass(frozen=True, order=True)
class Cell:
    """One training run of the sweep."""

    units: int
    past: int
    seed: int
    trials: int
    #: Head-angle encoding and goal family (:mod:`training.study.axes`); "" = the base's own.
    encoding: str = ""
    goal: str = ""

    @property
    def name(self) -> str:
        axes = "".join(f"-{v}" for v in (self.encoding, self.goal) if v)
        return f"N{self.units}-p{self.past}-s{self.seed}-t{self.trials}{axes}"

    def overrides(self) -> dict[str, int]:
        return dict(zip(CELL_KEYS, (self.units, self.past, self.seed, self.trials), strict=True))

    def config(self, base: TrainConfig) -> TrainConfig:
        return apply_axes(base, self.encoding, self.goal).replace(**self.overrides())


def study_pasts(units: int) -> list[int]:
    """The study's p grid (``--past study``): 0..N+1 for N <= 11; above, 0, N//2 and
    N-4..N+1, dense around the predicted threshold p = N-1 where each p doubles the table."""
    if units <= 11:
        return list(range(units + 2))
    return sorted({0, units // 2, *range(units - 4, units + 2)})


def matched_pasts(units: int) -> list[int]:
    """The budget-matched study's p grid (``--past matched``): every p from N//2 to N+1,
    which holds the threshold p = N-1 with two p on either side of it."""
    return list(range(units // 2, units + 2))


#: ``--past`` grid names: p as a function of N.
PAST_GRIDS = {"study": study_pasts, "matched": matched_pasts}


def plan_cells(
    units: Iterable[int],
    pasts: Iterable[int] | Callable[[int], Iterable[int]],
    seeds: Iterable[int],
    trials: int,
    encodings: Sequence[str] = ("",),
    goals: Sequence[str] = ("",),
) -> list[Cell]:
    """Every (N, p, seed, encoding, goal) combination, deduplicated and sorted; validates
    the axes.  ``pasts`` is a list, or a function of N (e.g. :func:`study_pasts`).  The grid
    size is checked before anything is built (``--seeds 10**9`` is refused at once)."""
    units, seeds = list(units), seeds if isinstance(seeds, range) else list(seeds)
    if callable(pasts):
        per_n = pasts
        width = max((len(list(per_n(n))) for n in units if isinstance(n, int)), default=0)
    else:
        fixed = list(pasts)
        per_n, width = (lambda n: fixed), len(fixed)
    check_cell_count(len(units), width, len(seeds), len(encodings), len(goals))
    encodings = check_axis("encoding", tuple(dict.fromkeys(encodings)))
    goals = check_axis("goal", tuple(dict.fromkeys(goals)))
    units, seeds = sorted(set(units)), sorted(set(seeds))
    p_sets = {n: sorted(set(per_n(n))) for n in units}
    for name, values, minimum in (
        ("units", units, 1),
        ("past", [p for ps in p_sets.values() for p in ps] if units else [], 0),
        ("seeds", seeds, 0),
    ):
        if not values:
            raise ConfigError(expected(f"sweep {name}", "at least one value", values))
        if any(isinstance(v, bool) or not isinstance(v, int) or v < minimum for v in values):
            raise ConfigError(expected(f"sweep {name}", f"integers >= {minimum}", values))
    if max(units) > MAX_UNITS:
        raise ConfigError(expected("sweep units", f"at most {MAX_UNITS}", max(units)))
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ConfigError(expected("sweep trials", "an integer >= 1", trials))
    return sorted(
        Cell(n, p, s, trials, e, g)
        for n in units
        for p in p_sets[n]
        for s in seeds
        for e in encodings
        for g in goals
    )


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
    from snake_bullet.cache.memo import PrimitiveCache

    cache = PrimitiveCache(
        config.body,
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
    aliasing_episodes: int = ALIASING_EPISODES,
    budget: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Train one cell and return its record (``row`` for results.csv plus details).

    ``base`` is :func:`base_mapping` of the sweep config (a plain mapping, so the
    call pickles cheaply to worker processes and Ray tasks).  ``budget`` is the sweep's
    :class:`~training.study.sweep.budget.BudgetRule` as a mapping (default: fixed); under
    ``plateau`` the cell's trial count is its cap.  After training, the final
    table's visited aliasing is measured over ``aliasing_episodes`` Boltzmann trials
    (:mod:`training.study.sweep.aliasing`).
    """
    from training.learner.trainer import Trainer
    from training.study.sweep.aliasing import visited_aliasing

    start = time.perf_counter()
    config = cell.config(base_config(base))
    rule = BudgetRule.from_dict(budget)
    if primitives is not None and config.backend == "cached":
        _ensure_primitives(config, cache_dir, primitives)
    with Trainer(config, cache_dir=cache_dir, progress=False) as trainer:
        if rule.kind == "plateau":
            watch = rule.watch()
            trainer.learn(chunk=rule.check_every, until=lambda h: watch.settled(h.outcome))
        else:
            trainer.learn()
        greedy = trainer.greedy_rollout()
        history = trainer.history
        states_visited = trainer.qtable.visited_states()
        n_states = trainer.qtable.n_states
        aliasing = visited_aliasing(
            config,
            trainer.qtable,
            aliasing_episodes,
            seed=cell.seed,
            backend=trainer.backend,
            graph=trainer.graph,
        )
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
        "encoding": cell.encoding,
        "goal": cell.goal,
        "greedy_success": int(greedy["outcome"] == OUTCOMES[SUCCESS]),
        "visited_observations": aliasing["visited_observations"],
        "aliased_visited": aliasing["aliased_visited"],
        "aliasing_rate": aliasing["aliasing_rate"],
        **settle_columns(rule, history.outcome),
    }
    return {
        "cell": asdict(cell),
        **provenance(config.physics),  # what made the numbers, from the process that ran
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
    task: tuple[dict[str, Any], Cell, str | None, int, dict[str, Any] | None],
) -> tuple[Cell, dict[str, Any] | None, Exception | None]:
    """:func:`run_cell` for a pool worker: an error comes back instead of ending the sweep."""
    base, cell, cache_dir, episodes, budget = task
    try:
        record = run_cell(base, cell, cache_dir, aliasing_episodes=episodes, budget=budget)
        return cell, record, None
    except Exception as exc:
        return cell, None, exc
