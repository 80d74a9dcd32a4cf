"""The cached backend against ``--backend continuous`` at long chain lengths.

For every N in ``--units`` (default 11, 13, 15): 100 random in-limit head actions
(seed N, as in ``tests/test_fidelity.py``), run continuously on the continuous backend and
composed from primitives of a fresh cache.  Prints the worst head-position and yaw error
over the run, against the 1 cm / 1° target, the distance travelled, and the wall time
of each part.  N = 11 is also a test (``tests/test_fidelity.py``).

``--fixed-iterations`` reruns it with the old fixed solver iteration count
(``solver_iterations_per_unit = 0``) and the validity bounds switched off (1e9), to show
what the cache would serve there.

Usage::

    python benchmarks/fidelity.py [--units 11 13 15] [--steps 100] [--fixed-iterations]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import numpy as np

from snake_bullet.backends import CachedBackend
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.cache.primitive import DEFAULT_VALIDITY, Validity
from snake_bullet.fidelity import composition_error, continuous_head_poses, random_in_limit_actions
from snake_bullet.propagation import ShapeGraph
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from training.cli._types import positive_int, unit_count

START = (0.0, 0.0, math.pi)


def compare(
    units: int, steps: int, cache_dir: str, physics: PhysicsConfig, validity: Validity
) -> dict[str, float]:
    spec = UnitSpec.from_urdf()
    graph = ShapeGraph((0,) * units, (-5, 5), 25)
    actions = random_in_limit_actions(graph, steps, np.random.default_rng(units))
    started = time.perf_counter()
    reference = continuous_head_poses(Body(spec, units, physics), graph, actions, START)
    full_s = time.perf_counter() - started
    started = time.perf_counter()
    cache = PrimitiveCache(Body(spec, units, physics), cache_dir, validity)
    cached = CachedBackend(cache, graph)
    try:
        worst_pos, worst_yaw = composition_error(cached, graph, actions, reference)
        simulated = cached.cache.misses
    finally:
        cached.close()
    return {
        "pos": worst_pos,
        "yaw": worst_yaw,
        "travelled": math.dist(reference[0][:2], reference[-1][:2]),
        "full_s": full_s,
        "cached_s": time.perf_counter() - started,
        "primitives": simulated,
    }


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, nargs="+", default=[11, 13, 15])
    parser.add_argument("--steps", type=positive_int, default=100)
    parser.add_argument("--fixed-iterations", action="store_true")
    return parser


def _body(args: argparse.Namespace) -> int | None:
    physics, validity = PhysicsConfig(), DEFAULT_VALIDITY
    if args.fixed_iterations:
        physics = PhysicsConfig(solver_iterations_per_unit=0)
        validity = Validity(max_drift=1e9, max_turn=1e9)
    print(
        "| N | solver iterations | worst position m | worst yaw ° | within 1 cm, 1° | "
        "net travel m | full s | cached s (primitives simulated) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for units in args.units:
        with tempfile.TemporaryDirectory(prefix="snake_bullet_fidelity_") as cache_dir:
            row = compare(units, args.steps, cache_dir, physics, validity)
        ok = "yes" if row["pos"] <= 0.01 and row["yaw"] <= 1.0 else "**no**"
        print(
            f"| {units} | {physics.iterations_for(units)} | {row['pos']:.2e} | "
            f"{row['yaw']:.2e} | {ok} | {row['travelled']:.3f} | {row['full_s']:.1f} | "
            f"{row['cached_s']:.1f} ({row['primitives']}) |",
            flush=True,
        )


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
