"""Can a snake move on flat ground with isotropic friction, and do pegs help?  The
bouncing gait (``snake_bullet.rollout.bouncing_gait``) at N = 9 on flat ground and in a
peg field, with the default anisotropic friction and with isotropic friction.

``PhysicsConfig`` requires ``mu_lateral > mu_tangential`` (the anisotropy is the
propulsion of the paper's model), so "isotropic" here is ``mu_lateral = mu_tangential ×
(1 + 1e-6)``: the lateral cap exceeds the tangential one by one part in a million, far
below anything the displacements can resolve.  The peg field: two staggered rows of
5 cm pegs along the start body, 0.15 m either side of its axis, 0.4 m apart (clear of the
straight body; the swaying body meets them).  Reported per case: the displacement of
the head and of the body's centre (the mean of the link centres) after ``--steps``
control steps, and the CPU seconds.

    PYTHONPATH=$PWD python benchmarks/pegs_friction.py --engines pybullet,mujoco
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from snake_bullet.robot.unit import UnitSpec
from snake_bullet.rollout import bouncing_gait, plan_targets
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import make_world
from snake_bullet.sim.scene import FLAT, Peg, Scene
from training.cli._types import positive_float, positive_int, unit_count

#: One part in a million: the least anisotropy PhysicsConfig accepts, for "isotropic".
ISOTROPIC_RATIO = 1.0 + 1e-6


def peg_field(offset: float = 0.15, spacing: float = 0.4, radius: float = 0.05) -> Scene:
    """Two staggered rows along the x axis (the start body lies on y = 0, x ≤ 0)."""
    pegs = []
    for k in range(-8, 9):
        x = k * spacing
        pegs.append(Peg(x, offset if k % 2 else -offset, radius))
        pegs.append(Peg(x + spacing / 2, -offset if k % 2 else offset, radius))
    return Scene(tuple(pegs))


def run(engine: str, mu: tuple[float, float], scene: Scene, units: int, steps: int) -> dict:
    physics = PhysicsConfig(engine=engine, mu_tangential=mu[0], mu_lateral=mu[1])
    spec = UnitSpec.from_urdf()
    started = time.process_time()
    with make_world(Body(spec, units, physics), scene) as world:

        def centre() -> tuple[float, float]:
            links = world.link_poses()
            return (
                sum(p[0] for p in links) / len(links),
                sum(p[1] for p in links) / len(links),
            )

        head0, centre0 = world.head_pose(), centre()
        for targets in plan_targets(units, bouncing_gait(steps)):
            world.step(targets)
        head, end = world.head_pose(), centre()
    return {
        "head_m": math.hypot(head[0] - head0[0], head[1] - head0[1]),
        "centre_m": math.hypot(end[0] - centre0[0], end[1] - centre0[1]),
        "centre_dx_m": end[0] - centre0[0],
        "cpu_s": time.process_time() - started,
    }


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--engines", type=_cli.engine_list, default=["pybullet"])
    parser.add_argument("--units", type=unit_count, default=9)
    parser.add_argument("--steps", type=positive_int, default=200)
    parser.add_argument("--mu", type=positive_float, default=0.2, help="isotropic coefficient")
    return parser


def _body(args: argparse.Namespace) -> int | None:
    frictions = {
        "anisotropic 0.2/20": (0.2, 20.0),
        f"isotropic {args.mu:g}": (args.mu, args.mu * ISOTROPIC_RATIO),
    }
    print(f"N = {args.units}, {args.steps} steps of the bouncing gait")
    print(
        "| engine | friction | ground | head displacement | centre displacement (along x) | CPU s |"
    )
    print("|---|---|---|---:|---:|---:|")
    for engine in args.engines:
        for fname, mu in frictions.items():
            for gname, scene in (("flat", FLAT), ("pegs", peg_field())):
                r = run(engine, mu, scene, args.units, args.steps)
                print(
                    f"| {engine} | {fname} | {gname} | {r['head_m']:.3f} m | "
                    f"{r['centre_m']:.3f} m ({r['centre_dx_m']:+.3f}) | {r['cpu_s']:.1f} |",
                    flush=True,
                )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
