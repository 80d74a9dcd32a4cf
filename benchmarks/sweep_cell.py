"""One sweep cell timed in-process: ``training.study.sweep.cells.run_cell`` on the paper config.

    python benchmarks/sweep_cell.py [--units 9] [--past 4,8] [--seed 3] [--trials 10000]

Run it with ``PYTHONPATH`` at two checkouts for a side-by-side; the rows must match.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from training.cli._types import config_file, directory, nonnegative_int, trial_count, unit_count
from training.learner.config import load_config
from training.study.sweep.cells import Cell, base_mapping, run_cell


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, default=9)
    parser.add_argument("--past", type=_cli.text_of(_cli.past_list), default="4,8")
    parser.add_argument("--seed", type=nonnegative_int, default=3)
    parser.add_argument("--trials", type=trial_count, default=10000)
    parser.add_argument("--cache-dir", type=directory, default=None)
    parser.add_argument("--config", type=config_file, default="training/configs/paper.toml")
    return parser


def _body(args: argparse.Namespace) -> int | None:
    base = base_mapping(load_config(args.config))
    for past in (int(p) for p in args.past.split(",")):
        cell = Cell(units=args.units, past=past, seed=args.seed, trials=args.trials)
        start = time.perf_counter()
        row = run_cell(base, cell, args.cache_dir)["row"]
        elapsed = time.perf_counter() - start
        shown = {k: v for k, v in row.items() if k != "wall_s"}
        print(f"N={args.units} p={past} seed={args.seed}: {elapsed:.2f} s; {shown}")


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
