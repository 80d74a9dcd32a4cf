"""One sweep cell timed in-process: ``training.study.sweep.run_cell`` on the paper config.

    python benchmarks/sweep_cell.py [--units 9] [--past 4,8] [--seed 3] [--trials 10000]

Run it with ``PYTHONPATH`` at two checkouts for a side-by-side; the rows must match.
"""

from __future__ import annotations

import argparse
import time

from training.learner.config import load_config
from training.study.sweep import Cell, base_mapping, run_cell


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--units", type=int, default=9)
    parser.add_argument("--past", default="4,8")
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--trials", type=int, default=10000)
    parser.add_argument("--cache-dir", default=None)
    parser.add_argument("--config", default="training/configs/paper.toml")
    args = parser.parse_args()
    base = base_mapping(load_config(args.config))
    for past in (int(p) for p in args.past.split(",")):
        cell = Cell(units=args.units, past=past, seed=args.seed, trials=args.trials)
        start = time.perf_counter()
        row = run_cell(base, cell, args.cache_dir)["row"]
        elapsed = time.perf_counter() - start
        shown = {k: v for k, v in row.items() if k != "wall_s"}
        print(f"N={args.units} p={past} seed={args.seed}: {elapsed:.2f} s; {shown}")


if __name__ == "__main__":
    main()
