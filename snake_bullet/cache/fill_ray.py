"""``cache fill --executor ray``: the missing pairs in shards over a Ray cluster.

Why shards: one Ray task per primitive would cost more in scheduling than the
30-50 ms of physics it runs; a shard of a few hundred builds one world and
amortises it.  The driver adds each finished shard to the cache, which journals
it at once (:mod:`snake_bullet.cache.store`), so a driver killed midway keeps
every finished shard and the rerun simulates only the pairs still missing.  The
final compaction writes the same sorted arrays as a local fill, so the file is
byte-identical to one (``tests/test_fill.py``): a primitive is a pure function
of its pair on any node with the same PyBullet and code (the cache key covers
them).  Ray is optional; the cluster procedure is in ``docs/cluster_fill.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from snake_bullet.cache.fill import Result, chunked, progress_bar, simulate_in
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.cache.primitive import Key, canonical_pairs
from snake_bullet.errors import ConfigError
from snake_bullet.interrupts import sigterm_as_interrupt
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig


def import_ray() -> Any:
    """``ray``, or a one-line :class:`ConfigError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "--executor ray needs the optional dependency ray (pip install 'snake-bullet[ray]' "
            "or pip install 'ray>=2.9')"
        ) from None
    return ray


def simulate_shard(
    spec: UnitSpec, units: int, physics: PhysicsConfig, coast: float, shard: Sequence[Key]
) -> list[Result]:
    """One Ray task: a fresh world, the shard's primitives in order."""
    from snake_bullet.sim.engines import make_world

    world = make_world(units, spec, physics)
    try:
        return simulate_in(world, coast, shard)
    finally:
        world.close()


def ray_fill(
    cache: PrimitiveCache,
    pairs: Sequence[Key],
    *,
    address: str | None = None,
    cpus: int | None = None,
    shard_size: int = 256,
    progress: bool = True,
) -> int:
    """Simulate the pairs ``cache`` lacks as Ray tasks; returns how many were simulated.

    Connects to ``address`` (``auto`` or ``HOST:PORT``), or starts a local Ray with
    ``cpus`` CPUs; an already initialised Ray is used as it is.
    """
    ray = import_ray()
    todo = cache.missing(pairs)
    if not todo:
        return 0
    couples = len(canonical_pairs(pairs))  # one simulation per mirror couple
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
        started = True
    done = 0
    try:
        task = ray.remote(num_cpus=1)(simulate_shard)
        with (
            sigterm_as_interrupt(),
            progress_bar(
                couples,
                f"Ray fill N={cache.units}",
                progress,
                initial=couples - len(todo),
            ) as bar,
        ):
            args = (cache.spec, cache.units, cache.physics, cache.validity.coast_duration)
            waiting = [task.remote(*args, s) for s in chunked(todo, shard_size)]
            while waiting:
                ready, waiting = ray.wait(waiting, num_returns=1)
                results = ray.get(ready[0])
                cache.add(results)  # journaled now: a finished shard survives a kill
                done += len(results)
                bar.update(len(results))
    finally:
        if started:
            ray.shutdown()
    return done
