"""The fixed costs of a training run: one checkpoint, and the results (CSV, Q-table, figures).

    python benchmarks/fixed_costs.py RUN_DIR [--repeats 10]

``RUN_DIR`` is a finished paper run (``snake-bullet train --config
training/configs/paper.toml --out RUN_DIR``).  Its checkpoint is loaded into a
trainer, which then writes ``--repeats`` synchronous checkpoints into a scratch
run directory (what a background write costs its thread) and the results twice
(the second without matplotlib's import).  Run it with ``PYTHONPATH`` set to two
checkouts for a side-by-side; only the script's own imports are shared.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from training.cli._types import directory, positive_int
from training.learner.config import load_config
from training.learner.trainer import Trainer
from training.run import CHECKPOINT, Run


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("run_dir")
    parser.add_argument("--repeats", type=positive_int, default=10)
    parser.add_argument("--cache-dir", type=directory, default=None)
    return parser


def _body(args: argparse.Namespace) -> int | None:
    source = Path(args.run_dir)
    config = load_config(source / "config.toml")
    scratch = Path(tempfile.mkdtemp(prefix="sb-fixed-"))
    try:
        shutil.copytree(source, scratch / "run")
        run = Run(scratch / "run", config, resume=True)
        with Trainer(config, cache_dir=args.cache_dir) as trainer:
            run.load_checkpoint(trainer)
            start = time.perf_counter()
            for _ in range(args.repeats):
                run.save_checkpoint(trainer)
            per = (time.perf_counter() - start) / args.repeats
            size = (scratch / "run" / CHECKPOINT).stat().st_size
            times = []
            for _ in range(2):
                start = time.perf_counter()
                run.write_results(trainer)
                times.append(time.perf_counter() - start)
        print(
            f"{len(trainer.history)} trials: checkpoint {size / 1e6:.2f} MB, "
            f"{per * 1e3:.1f} ms each; results {times[0]:.2f} s first (with imports), "
            f"{times[1]:.2f} s again"
        )
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
