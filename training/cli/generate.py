"""``snake-bullet generate``: write the URDF of an N-unit snake."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from snake_bullet.errors import ConfigError
from snake_bullet.robot.generator import load_spec, urdf_text, write_urdf
from training.cli._types import positive_float, unit_count, writable_file


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "generate",
        help="write the URDF of an N-unit snake",
        description="Generate the URDF of a head link plus N units (byte-stable text).",
    )
    parser.add_argument("--units", type=unit_count, required=True, help="number of units N")
    parser.add_argument(
        "--out", type=writable_file, help="output file (written atomically); stdout when omitted"
    )
    parser.add_argument("--link-length", type=positive_float, help="link length (m)")
    parser.add_argument("--radius", type=positive_float, help="link radius (m)")
    parser.add_argument("--mass", type=positive_float, help="link mass (kg)")
    parser.add_argument(
        "--joint-limit", type=positive_float, help="symmetric joint limit (degrees, < 180)"
    )
    parser.add_argument("--unit", help="unit URDF to start from (default: urdf/unit.urdf)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    spec = load_spec(
        args.unit,
        link_length=args.link_length,
        radius=args.radius,
        mass=args.mass,
        joint_limit_deg=args.joint_limit,
    )
    text = urdf_text(spec, args.units)
    if args.out is None:
        sys.stdout.write(text)
    else:
        try:
            path = write_urdf(args.out, text)
        except OSError as exc:
            raise ConfigError(f"cannot write {args.out!r}: {exc.strerror or exc}") from None
        print(f"wrote {path} ({args.units} units, {len(text.encode('utf-8'))} bytes)")
    return 0
