"""``snake-bullet report transfer``: the transfer table across N (training/study/transfer/table.py).

Trains the source runs it lacks into ``--out`` (reused and resumed on the next call),
then rolls each policy out on the other bodies of the grid.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from training.cli._types import (
    add_engine_argument,
    directory,
    engine_installed,
    nonnegative_int,
    seed_count,
    trial_count,
    unit_counts,
    worker_count,
    writable_directory,
)


def add_parser(verbs: Any) -> None:
    from training.study.axes import ENCODINGS
    from training.study.transfer.table import DEFAULT_ENGINE, ENCODING, PAST

    p = verbs.add_parser(
        "transfer",
        help="policies trained at N rolled out at N - 2, N + 2, N + 4 (trains what is missing)",
        description=(__doc__ or "").splitlines()[0],
    )
    p.add_argument("--units", type=unit_counts, default=[7, 9, 11, 13, 15], help="source N values")
    p.add_argument(
        "--past", type=nonnegative_int, default=PAST, help="memory p of every run (%(default)s)"
    )
    p.add_argument("--encoding", choices=ENCODINGS, default=ENCODING)
    p.add_argument("--seeds", type=seed_count, default=3, help="seeds per N (3)")
    p.add_argument("--trials", type=trial_count, default=20_000, help="trials per run")
    p.add_argument("--episodes", type=trial_count, default=100, help="Boltzmann rollouts")
    p.add_argument(
        "--out", type=writable_directory, default="runs/transfer", help="runs and transfer.json"
    )
    p.add_argument("--cache-dir", type=directory, help="primitive cache directory")
    p.add_argument("--jobs", type=worker_count, help="worker processes of a cold-cache fill")
    add_engine_argument(p, default=DEFAULT_ENGINE)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from training.learner.config import load_config
    from training.study.transfer.table import study, table

    engine_installed(load_config(None, **{"physics.engine": args.engine}))  # before any run
    records = study(
        args.units,
        args.seeds,
        args.trials,
        args.episodes,
        Path(args.out),
        args.cache_dir,
        args.jobs,
        args.past,
        args.encoding,
        args.engine,
    )
    print(table(records))
    return 0
