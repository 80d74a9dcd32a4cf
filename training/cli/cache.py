"""``snake-bullet cache``: pre-fill or inspect the exact motion-primitive cache."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from training.cli._types import directory, positive_int, worker_count, writable_directory


def add_parser(sub: Any) -> None:
    p = sub.add_parser("cache", help="manage the motion-primitive cache")
    verbs = p.add_subparsers(dest="verb", required=True)
    fill = verbs.add_parser("fill", help="simulate every reachable (shape, action) primitive")
    info = verbs.add_parser("info", help="show the cache file for a configuration")
    for q, kind in ((fill, writable_directory), (info, directory)):  # fill writes there
        q.add_argument("--config", help="TOML config (default: the paper's values)")
        q.add_argument("--units", type=positive_int, help="number of units N")
        q.add_argument("--cache-dir", type=kind, help="cache directory")
    fill.add_argument(
        "--jobs",
        type=worker_count,
        default=os.cpu_count() or 1,
        help="worker processes (default: all cores)",
    )
    fill.set_defaults(func=_fill)
    info.set_defaults(func=_info)


def _cache(args: argparse.Namespace) -> Any:
    from snake_bullet.primitives import PrimitiveCache
    from training.config import load_config
    from training.task import make_graph

    config = load_config(args.config, **{"robot.units": args.units})
    cache = PrimitiveCache(config.robot.spec, config.robot.units, config.physics, args.cache_dir)
    return config, cache, make_graph(config)


def _fill(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from snake_bullet.backends import reachable_pairs
    from snake_bullet.primitives import fill

    _, cache, graph = _cache(args)
    pairs = reachable_pairs(graph)
    todo = cache.missing(pairs)
    start = time.perf_counter()
    with tqdm(
        total=len(todo), desc="primitives", unit="prim", file=sys.stderr, disable=None
    ) as bar:
        fill(cache, todo, jobs=args.jobs, progress=bar.update)
    cache.save()
    print(
        f"{len(pairs)} reachable primitives, {len(todo)} simulated in "
        f"{time.perf_counter() - start:.1f} s with {args.jobs} jobs; max residual speed "
        f"{cache.max_residual():.2e} m/s; cache: {cache.path}"
    )
    return 0


def _info(args: argparse.Namespace) -> int:
    from snake_bullet.backends import reachable_pairs
    from snake_bullet.primitives import canonical_pairs

    _, cache, graph = _cache(args)
    pairs = reachable_pairs(graph)
    couples = len(canonical_pairs(pairs))
    drift, turn = cache.worst_drift()
    print(
        f"cache file: {cache.path}\nentries: {len(cache)} of {couples} reachable mirror "
        f"couples ({len(pairs)} pairs)\nmax residual speed: {cache.max_residual():.2e} m/s; "
        f"worst coast drift {drift:.2e} m, turn {turn:.2e} rad"
    )
    return 0
