"""``snake-bullet report task-family``: gait speeds per N, behind ``goal_scaling = "body"``."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from training.cli._types import step_count, unit_counts


def add_parser(verbs: Any) -> None:
    p = verbs.add_parser(
        "task-family",
        help="gait speeds per N on the continuous backend "
        "(docs/results.md#a-task-family-fair-across-n)",
        description="Triangle head waves of every amplitude per N, and the steps the best "
        "needs for the fixed and the body-scaled goal.",
    )
    p.add_argument(
        "--units", type=unit_counts, default=[7, 9, 11, 13, 15], help="N values, e.g. 7,9,11"
    )
    p.add_argument("--steps", type=step_count, default=80, help="steps per rollout (80)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from training.study.baselines.task_family import family_markdown, family_rows

    rows = family_rows(args.units, args.steps)
    sys.stdout.write(family_markdown(rows))
    for r in rows:
        print(f"N={r['units']}: {r['speeds']} ({r['wall_s']} s)", file=sys.stderr)
    return 0
