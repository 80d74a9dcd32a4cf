"""Substeps per second of the snake simulation, side by side in one run.

Modes, all on the same N-unit snake and the same ground:

- ``bare``: ``client.stepSimulation()`` in a loop (no servo command, no friction model);
- ``bare+servo``: ``BulletWorld.step`` through the same gait with the friction model
  switched off: the per-substep servo command plus ``stepSimulation`` (the fair
  floor for any friction model on a tracked trajectory);
- ``native``: ``BulletWorld.step`` with PyBullet's anisotropic contact friction;
- ``coulomb``: ``BulletWorld.step`` with the explicit per-link Coulomb forces.

Each mode is timed ``--repeats`` times, the modes taking turns, and the best run is
kept.  Rates are per CPU second of this process (see :func:`_time`).  Usage::

    python benchmarks/sim_speed.py [--units 9] [--hz 240] [--iterations 10] [--steps 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from snake_bullet.rollout import bouncing_gait, plan_targets
from snake_bullet.sim.bullet_world import BulletWorld
from snake_bullet.sim.config import PhysicsConfig
from training.cli._types import positive_float, positive_int, unit_count

Mode = tuple[Callable[[], None], Callable[[], int]]  # (untimed setup, timed run)


def _time(mode: Mode) -> float:
    """Substeps per CPU second of one timed run (which returns its substep count).

    CPU time of this process, not wall time: PyBullet DIRECT runs in this thread, and
    other processes on the same cores then do not skew the comparison.  The setup
    (``BulletWorld.reset``: a fresh simulation plus the settle) is not timed.
    """
    setup, run = mode
    setup()
    started = time.process_time()
    substeps = run()
    return substeps / (time.process_time() - started)


class _NoFriction:
    """Stands in for the friction model: the servo runs, no friction force is applied."""

    def apply(self) -> None:
        return None


def bare(world: BulletWorld, substeps: int) -> Mode:
    """From the straight shape at rest: ``stepSimulation`` only."""

    def run() -> int:
        step = world.client.stepSimulation
        for _ in range(substeps):
            step()
        return substeps

    return world.reset, run


def stepped(world: BulletWorld, plan: list[tuple[int, ...]], *, friction: bool = True) -> Mode:
    """``BulletWorld.step`` through the plan; without the friction model for ``bare+servo``."""

    def setup() -> None:
        world.reset()  # builds a fresh friction model
        if not friction:
            world._friction = _NoFriction()  # type: ignore[assignment]

    def run() -> int:
        for targets in plan:
            world.step(targets)
        return len(plan) * world.physics.substeps_per_control

    return setup, run


def measure(units: int, physics: PhysicsConfig, steps: int, repeats: int) -> dict[str, float]:
    """Best substeps/s per mode; the modes take turns so that load from other processes
    hits them alike."""
    plan = plan_targets(units, bouncing_gait(steps))
    substeps = steps * physics.substeps_per_control
    coulomb = BulletWorld(units, physics=replace(physics, friction="coulomb"))
    native = BulletWorld(units, physics=replace(physics, friction="native"))
    try:
        modes = {
            "bare": bare(coulomb, substeps),
            "bare+servo": stepped(coulomb, plan, friction=False),
            "native": stepped(native, plan),
            "coulomb": stepped(coulomb, plan),
        }
        best = dict.fromkeys(modes, 0.0)
        for _ in range(repeats):
            for name, mode in modes.items():
                best[name] = max(best[name], _time(mode))
        return best
    finally:
        coulomb.close()
        native.close()


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, default=9)
    parser.add_argument("--hz", type=positive_float, default=PhysicsConfig.hz)
    parser.add_argument(
        "--iterations",
        type=positive_int,
        nargs="+",
        default=[PhysicsConfig.solver_iterations],
        help="solver iteration counts to compare (one table row block each)",
    )
    parser.add_argument(
        "--steps", type=positive_int, default=20, help="control steps per timed run"
    )
    parser.add_argument("--repeats", type=positive_int, default=5)
    return parser


def _body(args: argparse.Namespace) -> int | None:
    print(
        f"N = {args.units}, {args.hz:g} Hz, {args.steps} control steps per run, "
        f"best of {args.repeats}"
    )
    print("| iterations | mode | substeps/CPU-s | vs bare | vs bare+servo |")
    print("|---|---|---|---|---|")
    for iterations in args.iterations:
        physics = PhysicsConfig(hz=args.hz, solver_iterations=iterations)
        rates = measure(args.units, physics, args.steps, args.repeats)
        for mode in ("bare", "bare+servo", "native", "coulomb"):
            print(
                f"| {iterations} | {mode} | {rates[mode]:.0f} | "
                f"{rates[mode] / rates['bare']:.2f} | {rates[mode] / rates['bare+servo']:.2f} |"
            )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
