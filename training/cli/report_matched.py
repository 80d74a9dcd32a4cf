"""``snake-bullet report matched RESULTS.csv``: the budget-matched study's tables."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from training.cli._types import results_file, writable_directory


def add_parser(verbs: Any) -> None:
    p = verbs.add_parser(
        "matched",
        help="the budget-matched study's tables (cells, trials-to-90%% factors, threshold)",
        description="Tables of a plateau sweep's results.csv (docs/matched_study.md).",
    )
    p.add_argument("results", type=results_file, help="a plateau sweep's results.csv")
    p.add_argument("--figures", type=writable_directory, help="also draw the study's figures here")
    p.add_argument("--prefix", default="matched_", help="figure file name prefix")
    p.add_argument(
        "--replace",
        type=results_file,
        action="append",
        default=[],
        help="another results.csv whose (N, p, encoding, goal) groups replace this one's "
        "(e.g. the same cells rerun with a higher cap)",
    )
    p.add_argument(
        "--compare",
        type=results_file,
        help="another engine's results.csv: print only the table of the cells both ran",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from training.report.sweep_results import read_cells, read_results
    from training.study.sweep.matched import engine_table, replace_groups, report

    rows = read_cells(args.results)
    for path in args.replace:
        rows = replace_groups(rows, read_results(path))
    if args.compare:
        print(engine_table(rows, read_results(args.compare)), end="")
        return 0
    print(report(rows), end="")
    if args.figures:
        from training.report.plots_matched import plot_matched

        for path in plot_matched(rows, args.figures, args.prefix):
            print(f"figure: {path}", file=sys.stderr)
    return 0
