"""``snake-bullet cache``: pre-fill, inspect, list and prune the motion-primitive cache."""

from __future__ import annotations

import argparse
import os
from typing import Any

from training.cli._types import (
    add_engine_argument,
    config_file,
    directory,
    engine_installed,
    shard_size,
    unit_count,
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
    _add_manage_parsers(verbs)


def _add_manage_parsers(verbs: Any) -> None:
    from snake_bullet.sim.engines import engine_names

    listing = verbs.add_parser(
        "list", help="every cache file: N, engine, physics, size, entries, current or stale"
    )
    prune = verbs.add_parser(
        "prune",
        help="remove the stale cache files (or --all, or those of --units N / --engine E)",
    )
    for q in (listing, prune):
        q.add_argument("--cache-dir", type=directory, help="cache directory")
        q.add_argument(
            "--config",
            help="TOML config whose unit decides current or stale (default: the paper's unit)",
        )
    prune.add_argument("--all", action="store_true", help="remove every cache file")
    prune.add_argument("--units", type=unit_count, help="remove the files of N units")
    prune.add_argument("--engine", choices=engine_names(), help="remove the files of this engine")
    prune.add_argument("--dry-run", action="store_true", help="say what would go; remove nothing")
    listing.set_defaults(func=_list)
    prune.set_defaults(func=_prune)


def _scan(args: argparse.Namespace) -> tuple[Any, list[Any], list[Any]]:
    from pathlib import Path

    from snake_bullet.cache.manage import scan
    from snake_bullet.storage import default_cache_dir
    from training.learner.config import load_config

    folder = Path(args.cache_dir) if args.cache_dir is not None else default_cache_dir()
    found, others = scan(folder, load_config(args.config).robot.spec)
    return folder, found, others


def _list(args: argparse.Namespace) -> int:
    from snake_bullet.cache.manage import human_size

    folder, found, others = _scan(args)
    if not found:
        print(f"no primitive cache files in {folder}")
        return 0
    rows = [("N", "engine", "physics", "size", "entries", "status", "file")]
    for k in found:
        status = k.status if not k.reason else f"{k.status} ({k.reason})"
        rows.append((str(k.units), k.engine or "?", k.physics, human_size(k.size),
                     f"{k.entries:,}", status, k.stem))  # fmt: skip
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=False)) + "  " + row[-1])
    stale = [k for k in found if k.status == "stale"]
    total = human_size(sum(k.size for k in found))
    print(
        f"{len(found)} cache key(s), {total} in {folder}; {len(stale)} stale "
        f"({human_size(sum(k.size for k in stale))}): cache prune removes them"
        + (f"; not a primitive cache, never pruned: {', '.join(_names(others))}" if others else "")
    )
    return 0


def _names(paths: list[Any]) -> list[str]:
    return [p.name + ("/" if p.is_dir() else "") for p in paths]


def _prune(args: argparse.Namespace) -> int:
    from snake_bullet.cache.manage import human_size, prune, select

    if args.all and (args.units is not None or args.engine is not None):
        from snake_bullet.errors import ConfigError

        raise ConfigError("--all removes everything: give it alone, or --units / --engine")
    folder, found, _ = _scan(args)
    chosen = select(found, everything=args.all, units=args.units, engine=args.engine)
    if not chosen:
        print(f"nothing to remove in {folder} ({len(found)} cache key(s) kept)")
        return 0
    size = prune(chosen, dry_run=args.dry_run)
    verb = "would remove" if args.dry_run else "removed"
    for k in chosen:
        print(f"{verb} {k.stem} (N={k.units}, {k.engine or '?'}, {k.status}, "
              f"{human_size(k.size)}, {len(k.files)} file(s))")  # fmt: skip
    print(f"{verb} {len(chosen)} cache key(s), {human_size(size)}; kept {len(found) - len(chosen)}")
    return 0


def _setup(args: argparse.Namespace, jobs: int) -> tuple[Any, Any]:
    """The config and its cache, after the feasibility check (which builds no graph)."""
    from snake_bullet.cache.cost import check_feasible
    from snake_bullet.cache.memo import PrimitiveCache
    from training.learner.config import load_config

    overrides = {"robot.units": args.units, "physics.engine": args.engine}
    config = engine_installed(load_config(args.config, **overrides))
    task = config.task
    check_feasible(
        task.shape(config.robot.units),
        task.actions_deg,
        task.joint_limit_deg,
        jobs,
        "cache fill",
        physics=config.physics,
    )
    cache = PrimitiveCache(config.body, args.cache_dir)
    return config, cache


def _fill(args: argparse.Namespace) -> int:
    import time

    from snake_bullet.cache import fill
    from snake_bullet.propagation import reachable_pairs
    from training.learner.assembly import make_graph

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
    from training.learner.assembly import make_graph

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
