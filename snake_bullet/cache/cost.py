"""Can this fill finish?  The reachable pair count and its cost, before any graph is built.

Why: the reachable (shape, target) pairs grow about 3.7x per two units (4,108 at
N = 9, 213,588 at N = 15), and expanding the graph to count them is itself
exponential, so ``cache fill --units 100`` used to expand forever.  The count is
instead computed from the structure of propagation, in
milliseconds for any N, and a request over :data:`MAX_PAIRS` is refused in one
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

#: Largest fill we start: 1,000,000 pairs is N = 17 (797,124) with room; the entries
#: alone then take about 1 GB of memory.
MAX_PAIRS = 1_000_000
#: Rough CPU cost of one PyBullet primitive at 240 Hz: 36 ms up to N = 9, then x1.25 per
#: unit, which follows the measured cost table in docs/cache.md (36 ms at N = 9, 137 ms
#: at N = 15, solver iterations growing with N).  Only the order of magnitude matters
#: for a refusal.
MS_AT_9, GROWTH_PER_UNIT = 36.0, 1.25
#: The other engines cost about a fixed part plus a part per link at 240 Hz (ms), from the
#: speed table in docs/physics.md#speed-per-engine: no iterative solver, so linear in N.
LINEAR_MS = {"mujoco": (1.0, 0.2), "reduced": (0.05, 0.02)}


def primitive_ms(units: int, physics: PhysicsConfig | None = None) -> float:
    """Estimated CPU milliseconds to simulate one primitive of ``units`` units with
    ``physics`` (its engine and rate; default: PyBullet at 240 Hz)."""
    physics = physics if physics is not None else PhysicsConfig()
    scale = physics.hz / 240.0
    if physics.engine == "pybullet":
        return MS_AT_9 * GROWTH_PER_UNIT ** max(0, units - 9) * scale
    fixed, per_link = LINEAR_MS[physics.engine]
    return (fixed + per_link * (units + 1)) * scale


def estimated_seconds(
    pairs: int, units: int, jobs: int, physics: PhysicsConfig | None = None
) -> float:
    """Wall time to simulate ``pairs`` reachable pairs with ``jobs`` workers (CPU time for
    one job), from the model; mirror symmetry simulates half of them.  The one cost
    model of a fill: ``cache fill`` refusals, the train warning and the sweep's cost
    check all use it."""
    return pairs / 2 * primitive_ms(units, physics) / 1000.0 / max(1, jobs)


def faster_engine_hint(pairs: int, units: int, jobs: int, physics: PhysicsConfig) -> str:
    """``; with --engine reduced: about X`` for a PyBullet estimate, else ``""``."""
    if physics.engine != "pybullet" or physics.friction != "coulomb":
        return ""
    reduced = dataclasses.replace(physics, engine="reduced")
    eta = describe_seconds(estimated_seconds(pairs, units, jobs, reduced))
    return f"; with --engine reduced (the exact planar model, docs/physics.md#engines): about {eta}"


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
    max_pairs: int = MAX_PAIRS,
    physics: PhysicsConfig | None = None,
) -> int | None:
    """Refuse (:class:`ConfigError`, one line) a graph over ``max_pairs``; returns the count.

    ``None`` when the start is not straight (the count then needs the graph: its
    expansion is bounded by ``ShapeGraph.expand_all``'s state limit instead).
    """
    pairs = reachable_pair_count(initial, actions, limit_deg)
    if pairs is not None and pairs > max_pairs:
        units = len(initial)
        physics = physics if physics is not None else PhysicsConfig()
        eta = describe_seconds(estimated_seconds(pairs, units, jobs, physics))
        raise ConfigError(
            f"{what} cannot finish: N={units} has {pairs:,} reachable (shape, target) pairs "
            f"(limit {max_pairs:,}, the memory of one cache), about {eta} of "
            f"{physics.engine} physics with {jobs} job(s); use a smaller --units, train on "
            "demand (train fills only the pairs a run reaches), or --backend full"
        )
    return pairs
