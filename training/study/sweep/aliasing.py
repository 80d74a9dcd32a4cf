"""Measured aliasing: how many of the observations a learner visits are shared by states.

The learner's observation is its encoded state index (goal distance and direction
bins, head-angle region, action history).  An observation is *aliased* when more
than one propagation state (the body's angles plus pending changes: a graph node)
produced it.  docs/markov_tables.md counts this over every reachable history;
this module measures it on the observations a trained learner actually visits.

It is a separate pass, not a hook in the trial loop (which is compiled): the
final Q-table is rolled out for ``episodes`` Boltzmann trials at the learner's
temperature (its own behaviour policy at the end of training), seeded, and every
``(observation, node)`` pair seen is recorded.  The rate is ``aliased / visited``
over distinct observations.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from snake_bullet.backends import Backend
from snake_bullet.propagation import ShapeGraph
from training.learner.config import TrainConfig
from training.learner.policy import boltzmann_choice
from training.learner.qtable import QTable
from training.study.transfer.rollout import rollouts


def aliasing_counts(pairs: set[tuple[int, int]]) -> dict[str, Any]:
    """Distinct observations, those produced by more than one node, and their share."""
    nodes_per_obs: dict[int, int] = {}
    for obs, _ in pairs:
        nodes_per_obs[obs] = nodes_per_obs.get(obs, 0) + 1
    visited = len(nodes_per_obs)
    aliased = sum(1 for n in nodes_per_obs.values() if n > 1)
    return {
        "visited_observations": visited,
        "aliased_visited": aliased,
        "aliasing_rate": aliased / visited if visited else None,
    }


def visited_aliasing(
    config: TrainConfig,
    qtable: QTable,
    episodes: int,
    seed: int,
    backend: Backend | None = None,
    graph: ShapeGraph | None = None,
    cache_dir: str | None = None,
) -> dict[str, Any]:
    """:func:`aliasing_counts` over ``episodes`` Boltzmann trials of ``qtable``."""
    rng = np.random.default_rng(seed)
    temperature = config.learning.temperature
    pairs: set[tuple[int, int]] = set()
    rollouts(
        config,
        qtable,
        episodes,
        lambda row: boltzmann_choice(row, temperature, float(rng.random())),
        cache_dir,
        backend=backend,
        graph=graph,
        on_state=lambda state, node: pairs.add((state, node)),
    )
    return {"episodes": episodes, **aliasing_counts(pairs)}
