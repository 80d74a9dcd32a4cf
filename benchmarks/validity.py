"""The primitive validity criterion per chain length, and the cost of a primitive.

For every N in ``--units`` (default 2..15) it simulates canonical ``(shape, target)``
pairs with the default physics exactly as the cache does (reset, settle, step, coast)
and prints one Markdown row: the solver iterations used, the reachable pairs, the pairs
checked (all canonical pairs up to ``--all-up-to``, else ``--sample`` pairs from a random
walk that restarts from straight with probability 0.02 per step, as training trials
do), the worst coast drift and turn against the bounds of
:class:`snake_bullet.cache.primitive.Validity`, the worst residual link speed, and the CPU ms
per primitive (coast included).  With ``--fixed-iterations`` it reruns the same pairs
with the old fixed count (``solver_iterations_per_unit = 0``) for comparison; with
``--iterations-per-unit K`` the whole table uses K extra iterations per unit instead of
the default (is a cheaper rule still valid?).

A reference workload is timed in the same run (a 200-step ``--backend continuous`` rollout at
N = 9), because this machine's speed drifts 2-3x: compare ratios, not milliseconds.

Usage::

    python benchmarks/validity.py [--units 2 3 ... 15] [--sample 120] [--fixed-iterations]
        [--iterations-per-unit K]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections.abc import Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import numpy as np

from snake_bullet.cache.primitive import DEFAULT_VALIDITY, Key, canonical_pair, simulate_primitive
from snake_bullet.propagation import ShapeGraph, count_reachable, reachable_pairs
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.rollout import bouncing_gait, plan_targets
from snake_bullet.sim.bullet_world import BulletWorld
from snake_bullet.sim.config import PhysicsConfig
from training.cli._types import nonnegative_int, positive_int, unit_count

ACTIONS, LIMIT = (-5, 5), 25


def sample_pairs(units: int, count: int, seed: int = 0) -> list[Key]:
    """Distinct canonical pairs met along a random walk with restarts."""
    graph = ShapeGraph((0,) * units, ACTIONS, LIMIT)
    rng = np.random.default_rng(seed)
    found: dict[Key, None] = {}
    node = graph.root
    while len(found) < count:
        options = [s for s in graph.successors(node) if s >= 0]
        if not options or rng.random() < 0.02:
            node = graph.root
            continue
        succ = options[int(rng.integers(len(options)))]
        key = canonical_pair((graph.states[node].angles, graph.states[succ].angles))[0]
        found[key] = None
        node = succ
    return list(found)


def measure(units: int, pairs: list[Key], physics: PhysicsConfig) -> dict[str, float]:
    spec = UnitSpec.from_urdf()
    worst = [0.0, 0.0, 0.0]
    with BulletWorld(units, spec, physics) as world:
        started = time.process_time()
        for shape, target in pairs:
            value = simulate_primitive(world, shape, target, DEFAULT_VALIDITY.coast_duration)
            worst = [max(w, v) for w, v in zip(worst, (value[4], value[5], value[3]), strict=True)]
        cpu = time.process_time() - started
    return {
        "drift": worst[0],
        "turn": worst[1],
        "residual": worst[2],
        "ms": 1000 * cpu / len(pairs),
    }


def reference_ms() -> float:
    """CPU ms per control step of a 200-step full rollout at N = 9."""
    plan = plan_targets(9, bouncing_gait(200))
    with BulletWorld(9) as world:
        started = time.process_time()
        for targets in plan:
            world.step(targets)
        return 1000 * (time.process_time() - started) / len(plan)


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, nargs="+", default=list(range(2, 16)))
    parser.add_argument("--sample", type=positive_int, default=120)
    parser.add_argument("--all-up-to", type=nonnegative_int, default=5)
    parser.add_argument("--fixed-iterations", action="store_true")
    parser.add_argument(
        "--iterations-per-unit",
        type=nonnegative_int,
        help="solver_iterations_per_unit to check instead of the default (a cheaper rule?)",
    )
    return parser


def _body(args: argparse.Namespace) -> int | None:
    physics = PhysicsConfig()
    if args.iterations_per_unit is not None:
        physics = dataclasses.replace(physics, solver_iterations_per_unit=args.iterations_per_unit)
    fixed = dataclasses.replace(physics, solver_iterations_per_unit=0)
    bound = DEFAULT_VALIDITY
    ref_before = reference_ms()
    print(
        f"bounds: coast {bound.coast_duration:g} s, drift <= {bound.max_drift:g} m, "
        f"turn <= {bound.max_turn:g} rad ({math.degrees(bound.max_turn):.2g}°)\n"
    )
    head = "| N | iterations | reachable pairs | checked | worst drift m | worst turn ° | "
    head += "worst residual m/s | ms/primitive | vs reference |"
    if args.fixed_iterations:
        head += " fixed 20 it: drift m | turn ° |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for units in args.units:
        if units <= args.all_up_to:
            graph = ShapeGraph((0,) * units, ACTIONS, LIMIT)
            pairs = sorted({canonical_pair(k)[0] for k in reachable_pairs(graph)})
        else:
            pairs = sample_pairs(units, args.sample)
        row = measure(units, pairs, physics)
        ok = row["drift"] <= bound.max_drift and row["turn"] <= bound.max_turn
        cells = [
            str(units),
            str(physics.iterations_for(units)),
            f"{count_reachable(units, ACTIONS, LIMIT)[1]:,}",
            str(len(pairs)),
            f"{row['drift']:.2e}" + ("" if ok else " (over)"),
            f"{math.degrees(row['turn']):.2e}",
            f"{row['residual']:.2e}",
            f"{row['ms']:.1f}",
            f"{row['ms'] / ref_before:.2f}",
        ]
        if args.fixed_iterations:
            old = measure(units, pairs, fixed)
            cells += [f"{old['drift']:.2e}", f"{math.degrees(old['turn']):.2e}"]
        print("| " + " | ".join(cells) + " |", flush=True)
    ref_after = reference_ms()
    print(
        f"\nreference (200-step full rollout at N = 9, 20 iterations): {ref_before:.2f} ms per "
        f"control step before, {ref_after:.2f} after"
    )


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
