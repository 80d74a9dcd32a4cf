"""Mirror symmetry on every reachable pair: derived vs simulated primitives.

The body and the friction law are symmetric under y → −y, so the cache simulates one
member of each mirror couple and derives the other as ``(dx, −dy, −dyaw)``
(:func:`snake_bullet.cache.primitive.mirror_value`).  This script simulates *both* members of
every couple reachable at N = ``--units`` (default 9: 4,108 pairs) and prints the worst
difference between the derived and the simulated value, per column, and the worst coast
drift and turn over all pairs (the validity criterion on the whole reachable set).

Usage::

    python benchmarks/mirror.py [--units 9] [--jobs 2]
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from collections.abc import Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from snake_bullet.cache.primitive import (
    COLUMNS,
    DEFAULT_VALIDITY,
    Key,
    canonical_pairs,
    mirror_pair,
    mirror_value,
    simulate_primitive,
)
from snake_bullet.propagation import ShapeGraph, reachable_pairs
from training.cli._types import unit_count, worker_count

_WORLD: dict[str, object] = {}


def _init(units: int) -> None:
    from snake_bullet.sim.bullet_world import BulletWorld

    _WORLD["world"] = BulletWorld(units)


def _difference(key: Key) -> list[float]:
    world = _WORLD["world"]
    coast = DEFAULT_VALIDITY.coast_duration
    derived = mirror_value(simulate_primitive(world, key[0], key[1], coast))
    simulated = simulate_primitive(world, *mirror_pair(key), coast)
    differences = [abs(a - b) for a, b in zip(derived, simulated, strict=True)]
    drift, turn = max(derived[4], simulated[4]), max(derived[5], simulated[5])
    return [*differences, abs(simulated[1]), drift, turn]


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, default=9)
    parser.add_argument("--jobs", type=worker_count, default=2)
    return parser


def _body(args: argparse.Namespace) -> int | None:
    pairs = reachable_pairs(ShapeGraph((0,) * args.units, (-5, 5), 25))
    couples = canonical_pairs(pairs)
    started = time.perf_counter()
    context = multiprocessing.get_context("spawn")
    with context.Pool(args.jobs, initializer=_init, initargs=(args.units,)) as pool:
        rows = pool.map(_difference, couples, chunksize=32)
    worst = [max(r[i] for r in rows) for i in range(len(COLUMNS) + 3)]
    print(
        f"N = {args.units}: {len(pairs):,} reachable pairs, {len(couples):,} mirror couples, "
        f"both members simulated in {time.perf_counter() - started:.0f} s ({args.jobs} jobs)"
    )
    print("| column | worst derived − simulated |\n|---|---|")
    for name, value in zip(COLUMNS, worst, strict=False):
        print(f"| {name} | {value:.2e} |")
    print(f"\nlargest |dy| among the mirror images: {worst[-3]:.3g} m (the sign flip is tested)")
    print(
        f"validity over all {len(pairs):,} pairs: worst drift {worst[-2]:.2e} m, worst turn "
        f"{worst[-1]:.2e} rad (bounds {DEFAULT_VALIDITY.max_drift:g} m, "
        f"{DEFAULT_VALIDITY.max_turn:g} rad)"
    )


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
