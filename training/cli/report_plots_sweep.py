"""``snake-bullet report plots-sweep DIR``: redraw a sweep directory's figures."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from training.cli._types import writable_directory


def add_parser(verbs: Any) -> None:
    p = verbs.add_parser(
        "plots-sweep",
        help="redraw the figures of a sweep directory (results.csv and cells/)",
        description="Heatmap, success, learning speed and gait quality against p, and the "
        "learning curves (training/report/plots_sweep.py).",
    )
    p.add_argument("out", help="sweep directory (with results.csv and cells/)")
    p.add_argument(
        "--figures", type=writable_directory, help="figure directory (default OUT/figures)"
    )
    p.add_argument("--prefix", default="sweep_", help="file name prefix (default sweep_)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from training.report.plots_sweep import plot_sweep
    from training.report.sweep_results import read_cells

    rows = read_cells(Path(args.out) / "results.csv")
    for figure in plot_sweep(args.out, rows, figures=args.figures, prefix=args.prefix):
        print(figure)
    return 0
