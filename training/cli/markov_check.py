"""``snake-bullet markov-check``: does (head-angle bin, last P actions) fix the state?"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from training.cli._types import nonnegative_int, positive_int, unit_count
from training.study.markov.check import DEFAULT_SAMPLES, MAX_EXHAUSTIVE_STARTS, markov_check


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "markov-check",
        help="count observations shared by several propagation states (no physics)",
        description=(
            "Enumerate every (propagation state, last min(t, P) actions) pair reachable "
            "within the ±25° joint limit and count observations that more than one state "
            "produces. Zero means the observation is Markov for the kinematics."
        ),
    )
    parser.add_argument("--units", type=unit_count, required=True, help="number of joints N")
    parser.add_argument(
        "--past", type=nonnegative_int, required=True, help="past actions P in the observation"
    )
    parser.add_argument(
        "--angle-bin",
        type=positive_int,
        default=10,
        help="head-angle region width in degrees (default 10; last region closed)",
    )
    parser.add_argument(
        "--initial",
        choices=("straight", "random"),
        default="straight",
        help="fixed straight start, or the union over random grid starts",
    )
    parser.add_argument(
        "--seed", type=nonnegative_int, default=0, help="sampling seed for --initial random"
    )
    parser.add_argument(
        "--samples",
        type=positive_int,
        default=DEFAULT_SAMPLES,
        help=f"random starts drawn when 11^N > {MAX_EXHAUSTIVE_STARTS} (default %(default)s)",
    )
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    result = markov_check(
        args.units,
        args.past,
        angle_bin_deg=args.angle_bin,
        initial=args.initial,
        rng=np.random.default_rng(args.seed),
        samples=args.samples,
    )
    if args.json:
        print(json.dumps(result))
        return 0
    aliased = result["aliased_observations"]
    verdict = "Markov (no aliasing)" if aliased == 0 else "NOT Markov"
    print(
        f"N={args.units} P={args.past} angle bin {args.angle_bin}° ({args.initial} start): "
        f"{result['observations']} observations, {aliased} aliased, "
        f"at most {result['max_shapes_per_observation']} states per observation — {verdict}"
    )
    return 0
