"""``snake-bullet evaluate``: roll out a saved policy, rewrite its figure and summary."""

from __future__ import annotations

import argparse
from typing import Any

from training.cli._types import writable_directory, writable_file


def add_parser(sub: Any) -> None:
    p = sub.add_parser("evaluate", help="roll out a trained run's greedy policy")
    p.add_argument(
        "--run", required=True, type=writable_directory, help="run directory written by 'train'"
    )
    p.add_argument(
        "--greedy",
        action="store_true",
        help="greedy (argmax-Q) rollout; the only mode, accepted for clarity",
    )
    p.add_argument("--gif", type=writable_file, help="also write an animated GIF of the rollout")
    p.add_argument("--cache-dir", type=writable_directory, help="primitive cache directory")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from training.run import evaluate

    summary = evaluate(args.run, cache_dir=args.cache_dir, gif=args.gif)
    greedy = summary["greedy"]
    print(
        f"greedy policy: {greedy['outcome']} in {greedy['steps']} steps "
        f"(final distance {greedy['final_distance_m']} m); wrote {args.run}/locomotion.png"
    )
    if args.gif:
        print(f"wrote {args.gif}")
    return 0
