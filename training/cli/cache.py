"""``snake-bullet cache``: pre-fill or inspect the exact motion-primitive cache."""

from __future__ import annotations

import argparse
import os
from typing import Any

from training.cli._types import (
    add_engine_argument,
    config_file,
    directory,
    shard_size,
    unit_count,
    with_engine,
    worker_count,
    writable_directory,
)


def add_parser(sub: Any) -> None:
    p = sub.add_parser("cache", help="manage the motion-primitive cache")
    verbs = p.add_subparsers(dest="verb", required=True)
    fill = verbs.add_parser("fill", help="simulate every reachable (shape, action) primitive")
    info = verbs.add_parser("info", help="show the cache file for a configuration")
    for q, kind in ((fill, writable_directory), (info, directory)):  # fill writes there
        q.add_argument(
            "--config", type=config_file, help="TOML config (default: the paper's values)"
        )
        q.add_argument("--units", type=unit_count, help="number of units N")
        q.add_argument("--cache-dir", type=kind, help="cache directory")
        add_engine_argument(q)
    fill.add_argument(
        "--jobs",
        type=worker_count,
        default=os.cpu_count() or 1,
        help="worker processes (default: all cores; with ray: local Ray CPUs)",
    )
    fill.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="local worker processes, or shards over a Ray cluster (docs/cluster_fill.md)",
    )
    fill.add_argument("--address", help="Ray cluster address (default: start a local Ray)")
    fill.add_argument(
        "--shard-size", type=shard_size, default=256, help="pairs per Ray task (default 256)"
    )
    fill.set_defaults(func=_fill)
    info.set_defaults(func=_info)


def _setup(args: argparse.Namespace, jobs: int) -> tuple[Any, Any]:
    """The config and its cache, after the feasibility check (which builds no graph)."""
    from snake_bullet.cache.cost import check_feasible
    from snake_bullet.cache.memo import PrimitiveCache
    from training.learner.config import load_config

    config = with_engine(load_config(args.config, **{"robot.units": args.units}), args.engine)
    task = config.task
    check_feasible(
        task.shape(config.robot.units),
        task.actions_deg,
        task.joint_limit_deg,
        jobs,
        "cache fill",
        physics=config.physics,
    )
    cache = PrimitiveCache(config.robot.spec, config.robot.units, config.physics, args.cache_dir)
    return config, cache


def _fill(args: argparse.Namespace) -> int:
    import time

    from snake_bullet.cache import fill
    from snake_bullet.propagation import reachable_pairs
    from training.learner.task import make_graph

    if args.executor == "ray":
        from snake_bullet.cache.fill_ray import check_ray_address, import_ray

        check_ray_address(args.address)  # a cluster that is not there, before any work
        import_ray()  # the install hint before any work
    config, cache = _setup(args, args.jobs)
    try:
        graph = make_graph(config)
        start = time.perf_counter()
        pairs = reachable_pairs(graph)
        if args.executor == "ray":
            from snake_bullet.cache.fill_ray import ray_fill

            simulated = ray_fill(
                cache, pairs, address=args.address, cpus=args.jobs, shard_size=args.shard_size
            )
            where = f"Ray ({args.address or f'local, {args.jobs} CPUs'})"
        else:
            simulated = fill.prefill(cache, graph, args.jobs)
            where = f"{args.jobs} jobs"
        cache.save()
    finally:
        cache.close()
    drift, turn = cache.worst_drift()
    print(
        f"{len(pairs)} reachable pairs, {simulated} simulated (mirror couples count once) in "
        f"{time.perf_counter() - start:.1f} s with {where}; worst coast drift {drift:.2e} m, "
        f"turn {turn:.2e} rad; cache: {cache.path}"
    )
    return 0


def _info(args: argparse.Namespace) -> int:
    from snake_bullet.cache.fill import reachable_pairs
    from snake_bullet.cache.primitive import canonical_pairs
    from training.learner.task import make_graph

    config, cache = _setup(args, 1)
    pairs = reachable_pairs(make_graph(config))
    couples = len(canonical_pairs(pairs))
    drift, turn = cache.worst_drift()
    print(
        f"cache file: {cache.path}\nentries: {len(cache)} of {couples} reachable mirror "
        f"couples ({len(pairs)} pairs)\nmax residual speed: {cache.max_residual():.2e} m/s; "
        f"worst coast drift {drift:.2e} m, turn {turn:.2e} rad"
    )
    return 0
