"""``snake-bullet rollout``: run a ``+``/``-`` head-action string and report the motion."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from snake_bullet.backends import choose_backend
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.rollout import rollout, summarize
from snake_bullet.sim.config import FRICTION_MODELS, PhysicsConfig
from snake_bullet.sim.provenance import provenance
from training.cli._types import (
    add_backend_argument,
    add_engine_argument,
    finite_float,
    positive_float,
    unit_count,
    writable_directory,
    writable_file,
)


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "rollout",
        help="run a head-action string through propagation of motion",
        description=(
            "Start a straight N-unit snake at (x, y, yaw), apply one head action per "
            "0.5 s control step ('+' = +5°, '-' = -5°; propagation moves the rest), "
            "and report the head pose and measured joint angles after every step."
        ),
    )
    parser.add_argument("--units", type=unit_count, required=True, help="number of units N")
    parser.add_argument(
        "--actions",
        required=True,
        help="head actions, e.g. '+++++-----' (write --actions=-+ when it starts with '-')",
    )
    parser.add_argument("--x", type=finite_float, default=0.0, help="initial head x (m)")
    parser.add_argument("--y", type=finite_float, default=0.0, help="initial head y (m)")
    parser.add_argument("--yaw", type=finite_float, default=0.0, help="initial heading (rad)")
    parser.add_argument("--friction", choices=FRICTION_MODELS, default=PhysicsConfig.friction)
    parser.add_argument(
        "--hz", type=positive_float, default=PhysicsConfig.hz, help="physics substeps per second"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_engine_argument(parser, default=PhysicsConfig.engine)
    add_backend_argument(parser)
    parser.add_argument("--cache-dir", type=writable_directory, help="primitive cache directory")
    parser.add_argument(
        "--gif",
        metavar="PATH",
        type=writable_file,
        help="also write the rollout as an animated GIF (TinyRenderer)",
    )
    parser.set_defaults(func=run)


def _physics(args: argparse.Namespace) -> PhysicsConfig:
    from snake_bullet.sim.engines import require_engine

    require_engine(args.engine)
    return PhysicsConfig(engine=args.engine, friction=args.friction, hz=args.hz)


def _simulate(
    args: argparse.Namespace, spec: UnitSpec, physics: PhysicsConfig
) -> tuple[str, dict[str, list[list[float]]]]:
    """The one place that picks how a rollout is computed: the backend and the result."""
    pose = (args.x, args.y, args.yaw)
    backend, _ = choose_backend(args.backend, physics.friction)  # the default needs no note
    if backend == "cached":
        from snake_bullet.rollout import cached_rollout

        return backend, cached_rollout(
            args.units,
            args.actions,
            spec=spec,
            physics=physics,
            pose=pose,
            cache_dir=args.cache_dir,
        )
    return backend, rollout(args.units, args.actions, spec=spec, physics=physics, pose=pose)


def _write_gif(
    args: argparse.Namespace, spec: UnitSpec, result: dict[str, list[list[float]]]
) -> None:
    from snake_bullet.render.frames import render_frames, write_gif

    frames = render_frames(spec, args.units, result["head"], result["joints"])
    path = write_gif(frames, args.gif)
    print(f"wrote {path} ({len(frames)} frames)", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    physics = _physics(args)
    spec = UnitSpec.from_urdf()  # read once, for the simulation and the GIF
    backend, result = _simulate(args, spec, physics)
    if args.gif:
        _write_gif(args, spec, result)
    if args.json:
        payload = {
            "units": args.units,
            "actions": args.actions,
            "steps": len(result["head"]) - 1,
            "friction": physics.friction,
            "hz": physics.hz,
            "backend": backend,
            **provenance(physics),  # what made the numbers: engine, its version, physics
            "head": result["head"],
            "joints": result["joints"],
        }
        sys.stdout.write(json.dumps(payload) + "\n")
        return 0
    s = summarize(result)
    x0, y0, a0 = s["start"]
    x1, y1, a1 = s["end"]
    forward, left = s["body_frame_displacement_m"]
    print(
        f"{args.units} units, {s['steps']} steps, {physics.friction} friction at {physics.hz:g} Hz"
    )
    print(f"start head pose: x={x0:.4f} m  y={y0:.4f} m  yaw={a0:.4f} rad")
    print(f"end head pose:   x={x1:.4f} m  y={y1:.4f} m  yaw={a1:.4f} rad")
    print(
        f"distance travelled: {s['displacement_m']:.4f} m net "
        f"(forward {forward:.4f} m, left {left:.4f} m), path {s['path_length_m']:.4f} m"
    )
    turn = s["heading_change_rad"]
    print(f"heading change: {turn:+.4f} rad ({math.degrees(turn):+.2f}°)")
    return 0
