"""What a sweep grid will cost, estimated from the grid alone, and refusal of what cannot run.

Checked before any cell, pre-fill or file (cheap checks before expensive work):

* **cells**: at most :data:`MAX_CELLS` (a grid is planned in memory);
* **N**: the primitives a cold cache may have to simulate for each N, without expanding
  the graph: every reachable pair where the sweep prefills (N <= 11), else at worst a new
  pair per agent step of its cells, never more than the reachable pairs (counted in
  closed form; mirror symmetry simulates half).  Refused when that takes more than
  :data:`MAX_FILL_HOURS` in the engine's cost model, naming the reduced engine's
  estimate where it would fit;
* **p**: the state index must fit int64 (``TrainConfig`` refuses it, for every cell
  config built here), and the Q-table of one cell -- dense when it
  fits ``learning.qtable_budget_mb``, else sparse and bounded by one entry per agent
  step -- times the parallel jobs must fit this machine's memory;
* **steps**: the worst case (every trial runs to its cap) is reported, and refused above
  :data:`MAX_AGENT_STEPS`;
* **learning time**: the expected agent steps (each cell's predicted trials under the
  sweep's budget rule, :meth:`~training.study.sweep.budget.BudgetRule.predicted_trials`, at
  :data:`STEPS_PER_TRIAL`) at :data:`KERNEL_STEPS_PER_S` per job, refused above
  :data:`MAX_LEARN_HOURS`; the worst case (every cell to its cap) is reported beside it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, Protocol

from snake_bullet.cache.cost import describe_seconds, estimated_seconds, faster_engine_hint
from snake_bullet.errors import ConfigError
from snake_bullet.propagation import reachable_pair_count
from training.learner.assembly import should_prefill
from training.learner.config import TrainConfig
from training.learner.encoding import StateEncoder
from training.study.sweep.budget import BudgetRule

MAX_CELLS = 100_000
#: A grid whose worst-case physics takes longer than this (wall hours over its jobs) is
#: refused, as a training run's is (``training.run.MAX_ON_DEMAND_HOURS``).
MAX_FILL_HOURS = 10.0
MAX_AGENT_STEPS = 10**12
#: Expected learning longer than this (wall hours over the jobs) is refused.
MAX_LEARN_HOURS = 10.0
#: Mean agent steps per trial of the paper run (4,778,298 steps in 20,000 trials).
STEPS_PER_TRIAL = 239
#: The compiled loop's agent steps per second on one quiet core, rounded down
#: (2.6-4.0 M measured, docs/speed.md): the estimate should not promise too much.
KERNEL_STEPS_PER_S = 2.0e6
#: Bytes per sparse Q entry (dict slot, int key, float value), as ``QTable.memory_bytes``.
SPARSE_ENTRY_BYTES = 100


class _Cell(Protocol):
    def config(self, base: TrainConfig) -> TrainConfig: ...


def check_cell_count(*axis_sizes: int) -> int:
    """The number of cells of a grid, refused above :data:`MAX_CELLS` before planning it."""
    count = math.prod(axis_sizes)
    if count > MAX_CELLS:
        raise ConfigError(
            f"sweep grid: {' x '.join(map(str, axis_sizes))} = {count:,} cells, more than the "
            f"{MAX_CELLS:,} a sweep plans; split it"
        )
    return count


def qtable_bytes(config: TrainConfig) -> int:
    """Most bytes one cell's Q-table can hold (dense if it fits the budget, else sparse)."""
    encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
    dense = encoder.n_states * len(config.task.actions_deg) * 8
    if dense <= config.learning.qtable_budget_mb * 2**20:
        return dense
    steps = config.learning.trials * config.task.max_steps
    return min(dense, steps * SPARSE_ENTRY_BYTES)


def _encoding_name(config: TrainConfig) -> str:
    """``paper`` for the paper's head-angle bins (6 regions), else ``exact``: the law of
    :meth:`BudgetRule.predicted_trials` shifts by one p between them."""
    return "paper" if config.encoding.angle_regions <= 6 else "exact"


def _memory_bytes() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return None


def check_grid(
    base: TrainConfig, cells: Sequence[_Cell], jobs: int, budget: BudgetRule | None = None
) -> dict[str, Any]:
    """Estimate the grid's cost; raise a one-line :class:`ConfigError` if it cannot run."""
    check_cell_count(len(cells))
    budget = budget if budget is not None else BudgetRule()
    configs = [cell.config(base) for cell in cells]
    primitives: dict[int, int | None] = {}
    for units in sorted({c.robot.units for c in configs if c.backend == "cached"}):
        at_n = [c for c in configs if c.robot.units == units]
        config, task = at_n[0], at_n[0].task
        reachable = reachable_pair_count(task.shape(units), task.actions_deg, task.joint_limit_deg)
        if should_prefill(config):
            needed = reachable
        else:  # on demand the cells (sharing one cache) reach at worst a new pair per step
            needed = 2 * sum(c.learning.trials * c.task.max_steps for c in at_n)
            needed = needed if reachable is None else min(needed, reachable)
        primitives[units] = needed
        if needed is None:
            continue
        seconds = estimated_seconds(needed, units, jobs, config.physics)
        if seconds > MAX_FILL_HOURS * 3600:
            hint = faster_engine_hint(needed, units, jobs, config.physics)
            raise ConfigError(
                f"sweep N={units}: its cells may need up to {needed // 2:,} simulated steps "
                f"({needed:,} of {reachable if reachable is not None else 'uncounted':,} "
                f"reachable (shape, target) pairs; mirror halves them), about "
                f"{describe_seconds(seconds)} of {config.physics.engine} physics with "
                f"{jobs} job(s), over the {MAX_FILL_HOURS:g} h limit{hint}; or use smaller "
                "N or fewer trials"
            )
    memory = _memory_bytes()
    worst_table = 0
    for config in configs:
        table = qtable_bytes(config)  # the int64 index itself is TrainConfig's check
        worst_table = max(worst_table, table)
        if memory is not None and table * min(jobs, len(cells)) > memory:
            raise ConfigError(
                f"sweep N={config.robot.units} p={config.encoding.past}: its Q-table can reach "
                f"{table / 2**30:.3g} GiB per cell, x {min(jobs, len(cells))} jobs > this "
                f"machine's {memory / 2**30:.3g} GiB; use smaller p, fewer trials or --jobs"
            )
    steps = sum(c.learning.trials * c.task.max_steps for c in configs)
    if steps > MAX_AGENT_STEPS:
        raise ConfigError(
            f"sweep grid: up to {steps:.2g} agent steps (trials x step cap over "
            f"{len(cells):,} cells), more than {MAX_AGENT_STEPS:.0e}; use fewer cells or trials"
        )
    expected_steps = sum(
        budget.predicted_trials(c.encoding.past, _encoding_name(c), c.learning.trials)
        * min(STEPS_PER_TRIAL, c.task.max_steps)
        for c in configs
    )
    learn_s = expected_steps / KERNEL_STEPS_PER_S / min(jobs, len(cells))
    if learn_s > MAX_LEARN_HOURS * 3600:
        raise ConfigError(
            f"sweep grid: about {expected_steps:.3g} agent steps expected under the "
            f"{budget.kind} budget rule, {describe_seconds(learn_s)} of learning with "
            f"{min(jobs, len(cells))} job(s), over the {MAX_LEARN_HOURS:g} h limit; use fewer "
            "cells, a lower cap (--trials) or more jobs (--executor ray)"
        )
    fill = sum(
        estimated_seconds(p, n, 1, base.physics) for n, p in primitives.items() if p is not None
    )
    return {
        "expected_agent_steps": expected_steps,
        "expected_learning_s": learn_s,
        "cells": len(cells),
        "max_agent_steps": steps,
        "primitives_per_n": primitives,
        "cold_fill_cpu_hours": fill / 3600,
        "max_qtable_bytes": worst_table,
    }
