"""``snake-bullet report threshold RESULTS.csv``: the paired effects into p = N − 1."""

from __future__ import annotations

import argparse
from typing import Any

from training.cli._types import results_file


def add_parser(verbs: Any) -> None:
    p = verbs.add_parser(
        "threshold",
        help="paired effects of p around N - 1 from a sweep's results.csv",
        description="The table of docs/results.md#the-answer (training/study/sweep/threshold.py).",
    )
    p.add_argument("results", type=results_file, help="a sweep's results.csv")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from training.report.sweep_results import read_cells
    from training.study.sweep.threshold import effects_markdown

    print(effects_markdown(read_cells(args.results)), end="")
    return 0
