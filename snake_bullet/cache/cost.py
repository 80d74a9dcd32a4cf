"""Can this fill finish?  The reachable pair count and its cost, before any graph is built.

Why: the reachable (shape, target) pairs grow about 3.7x per two units (4,108 at
N = 9, 213,588 at N = 15), and expanding the graph to count them is itself
exponential, so ``cache fill --units 100`` used to expand forever.  The count is
instead computed from the structure of propagation, in
milliseconds for any N, and a request over :data:`MAX_FILL_PAIRS` is refused in one
line with the count and an estimated time.

The count is :func:`snake_bullet.propagation.reachable_pair_count` (closed form for a
straight start; :func:`~snake_bullet.propagation.count_reachable` gives the derivation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from snake_bullet.errors import ConfigError
from snake_bullet.propagation import reachable_pair_count
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import ENGINES, engine_record

#: Largest fill we start: 1,000,000 pairs is N = 17 (797,124) with room; the entries
#: alone then take about 1 GB of memory.
MAX_FILL_PAIRS = 1_000_000


def primitive_ms(units: int, physics: PhysicsConfig | None = None) -> float:
    """Estimated CPU milliseconds to simulate one primitive of ``units`` units with
    ``physics`` (its engine and rate; default: PyBullet at 240 Hz): the engine record's
    cost model (:attr:`snake_bullet.sim.engines.EngineRecord.cost_ms`)."""
    physics = physics if physics is not None else PhysicsConfig()
    return engine_record(physics.engine).cost_ms(units, physics.hz)


def estimated_seconds(
    pairs: int, units: int, jobs: int, physics: PhysicsConfig | None = None
) -> float:
    """Wall time to simulate ``pairs`` reachable pairs with ``jobs`` workers (CPU time for
    one job), from the model; mirror symmetry simulates half of them.  The one cost
    model of a fill: ``cache fill`` refusals, the train warning and the sweep's cost
    check all use it."""
    return pairs / 2 * primitive_ms(units, physics) / 1000.0 / max(1, jobs)


#: An engine is worth naming in a refusal when it is at least this many times cheaper.
FASTER_BY = 10.0


def faster_engine_hint(pairs: int, units: int, jobs: int, physics: PhysicsConfig) -> str:
    """``; with --engine X: about T`` naming the cheapest registered engine that models
    ``physics.friction`` and is at least :data:`FASTER_BY` times cheaper, else ``""``."""
    own = primitive_ms(units, physics)
    best: tuple[float, str] | None = None
    for name, record in ENGINES.items():
        if name == physics.engine or physics.friction not in record.capabilities.friction_laws:
            continue
        ms = record.cost_ms(units, physics.hz)
        if ms * FASTER_BY <= own and (best is None or ms < best[0]):
            best = (ms, name)
    if best is None:
        return ""
    other = dataclasses.replace(physics, engine=best[1])
    eta = describe_seconds(estimated_seconds(pairs, units, jobs, other))
    return f"; with --engine {best[1]} ({ENGINES[best[1]].summary}): about {eta}"


def describe_seconds(seconds: float) -> str:
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.0f} s"


def check_feasible(
    initial: Sequence[int],
    actions: Sequence[int],
    limit_deg: int,
    jobs: int,
    what: str = "the fill",
    max_pairs: int = MAX_FILL_PAIRS,
    physics: PhysicsConfig | None = None,
    pairs: int | None = None,
) -> int | None:
    """Refuse (:class:`ConfigError`, one line) a graph over ``max_pairs``; returns the count
    (``pairs``, where the caller has counted them already).

    ``None`` when the start is not straight (the count then needs the graph: its
    expansion is bounded by ``ShapeGraph.expand_all``'s state limit instead).
    """
    if pairs is None:  # not counted by the caller yet
        pairs = reachable_pair_count(initial, actions, limit_deg)
    if pairs is not None and pairs > max_pairs:
        units = len(initial)
        physics = physics if physics is not None else PhysicsConfig()
        eta = describe_seconds(estimated_seconds(pairs, units, jobs, physics))
        raise ConfigError(
            f"{what} cannot finish: N={units} has {pairs:,} reachable (shape, target) pairs "
            f"(limit {max_pairs:,}, the memory of one cache), about {eta} of "
            f"{physics.engine} physics with {jobs} job(s); use a smaller --units, train on "
            "demand (train fills only the pairs a run reaches), or --backend continuous"
        )
    return pairs
