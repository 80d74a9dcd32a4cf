"""Where one primitive's time goes, phase by phase, per chain length.

A primitive is a reload of the world, a 0.1 s settle, the 0.3 s cosine move, the 0.2 s
hold and the 0.1 s validity coast (:func:`snake_bullet.cache.primitive.simulate_primitive`).
For each N in ``--units`` this simulates ``--sample`` canonical pairs met along a random
walk (as ``benchmarks/validity.py`` does) and prints, per phase, the wall ms spent in
``stepSimulation`` and the solver iterations it used per substep (PyBullet's solver
analytics: during the move the solver never reaches its residual threshold, so it runs
every iteration the physics grants it; at rest it stops after a few).  The rest of a
primitive (the reload, the friction forces and the motor commands, in Python) is the
``other`` column.

A reference workload is timed in the same run (a 200-step ``--backend continuous`` rollout at
N = 9): compare ratios, not milliseconds.

Usage::

    python benchmarks/primitive_phases.py [--units 9 13 15] [--sample 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

import _cli  # benchmarks/_cli.py: the one argparse and error shell
from validity import reference_ms, sample_pairs

from snake_bullet.cache.primitive import DEFAULT_VALIDITY, simulate_primitive
from snake_bullet.sim.bullet_world import BulletWorld
from training.cli._types import positive_int, unit_count

PHASES = ("settle", "move", "hold", "coast")


def measure(units: int, sample: int) -> dict[str, Any]:
    pairs = sample_pairs(units, sample)
    world = BulletWorld(units)
    physics = world.physics
    substeps = {
        "settle": round(physics.settle_duration * physics.hz),
        "move": round(physics.move_duration * physics.hz),
        "hold": physics.substeps_per_control - round(physics.move_duration * physics.hz),
        "coast": round(DEFAULT_VALIDITY.coast_duration * physics.hz),
    }
    log: list[tuple[float, int]] = []
    load = world._load

    def timed_step() -> None:
        started = time.perf_counter()
        analytics = world.client.stepSimulation()
        log.append((time.perf_counter() - started, analytics[0]["numIterationsUsed"]))

    def instrumented_load() -> None:
        load()
        world.client.setPhysicsEngineParameter(reportSolverAnalytics=1)
        world._step = timed_step

    world._load = instrumented_load  # type: ignore[method-assign]
    seconds = dict.fromkeys(PHASES, 0.0)
    iterations = dict.fromkeys(PHASES, 0)
    total = 0.0
    try:
        for shape, target in pairs:
            log.clear()
            started = time.perf_counter()
            simulate_primitive(world, shape, target, DEFAULT_VALIDITY.coast_duration)
            total += time.perf_counter() - started
            start = 0
            for phase in PHASES:
                part = log[start : start + substeps[phase]]
                start += substeps[phase]
                seconds[phase] += sum(t for t, _ in part)
                iterations[phase] += sum(i for _, i in part)
            assert start == len(log), "the phases do not cover every substep"
    finally:
        world.close()
    n = len(pairs)
    return {
        "iterations": physics.iterations_for(units),
        "ms": {p: 1000 * seconds[p] / n for p in PHASES},
        "per_substep": {p: iterations[p] / n / substeps[p] for p in PHASES},
        "other_ms": 1000 * (total - sum(seconds.values())) / n,
        "total_ms": 1000 * total / n,
    }


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, nargs="+", default=[9, 13, 15])
    parser.add_argument("--sample", type=positive_int, default=20)
    return parser


def _body(args: argparse.Namespace) -> int | None:
    before = reference_ms()
    head = "| N | iterations granted | " + " | ".join(f"{p} ms (it/substep)" for p in PHASES)
    head += " | other ms | total ms | total / ref |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for units in args.units:
        row = measure(units, args.sample)
        cells = [str(units), str(row["iterations"])]
        cells += [f"{row['ms'][p]:.1f} ({row['per_substep'][p]:.0f})" for p in PHASES]
        cells += [f"{row['other_ms']:.1f}", f"{row['total_ms']:.1f}"]
        cells.append(f"{row['total_ms'] / before:.2f}")
        print("| " + " | ".join(cells) + " |", flush=True)
    after = reference_ms()
    print(f"\nreference (200-step full rollout at N = 9): {before:.2f} ms per control step "
          f"before, {after:.2f} after")  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
