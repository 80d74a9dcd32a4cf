"""Q-table memory per p and N: the dense size (any N) and the hash table after a run.

    python benchmarks/qtable_memory.py [--units 3,5,7,9] [--past 8,12,16] [--trials 10000]
    python benchmarks/qtable_memory.py --cells 9:20,21:20:reduced [--trials 2000]

The dense table has 360 x (2^(p+1) - 1) x 2 entries of 8 bytes for the paper's bins,
whatever N.  A sparse (hash) table holds the entries ever updated, 16 bytes a slot at
most half full; how many depends on N, p and the run, so each cell trains the paper
task for ``--trials`` trials on the cached primitives with the hash table forced.
N with no primitives in the cache is filled first (N = 9: about 2 minutes on 2 cores).

``--cells N:p[:engine]``: each cell in a fresh process, on the hash table the budget
gives it (p = 20 is 12 GiB dense): entries, the table's bytes, the process's peak
RSS, and the same for a 1-trial run of the cell (the fixed cost: Python, numba, the
engine, the primitives), beside the sweep's estimate (``training/study/sweep/cost.py``
``qtable_bytes``), which must bound the table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from training.cli._types import config_file, directory, trial_count, unit_counts
from training.learner.config import load_config
from training.learner.encoding import StateEncoder
from training.learner.trainer import Trainer
from training.run import prefill_cache
from training.study.sweep.cost import qtable_bytes


def _cell_config(base, units: int, past: int, engine: str, trials: int):  # type: ignore[no-untyped-def]
    return base.replace(
        **{
            "robot.units": units,
            "encoding.past": past,
            "physics.engine": engine,
            "learning.trials": trials,
        }
    )


def _one_cell(args: argparse.Namespace) -> None:
    """Child process: train one cell (primitives filled on demand), print its figures."""
    units, past, engine = args.one.split(":")
    config = _cell_config(load_config(args.config), int(units), int(past), engine, args.trials)
    with Trainer(config, cache_dir=args.cache_dir) as trainer:
        start = time.perf_counter()
        trainer.learn()
        elapsed = time.perf_counter() - start
        table = trainer.qtable
        print(
            json.dumps(
                {
                    "kind": table.kind,
                    "entries": len(table.values),
                    "bytes": table.memory_bytes,
                    "steps": sum(trainer.history.steps),
                    "seconds": elapsed,
                    "estimate": qtable_bytes(config),
                }
            )
        )


def cells_mode(args: argparse.Namespace) -> None:
    print(
        "| cell | trials | agent steps | table | entries | table bytes | sweep estimate "
        "| peak RSS | peak RSS, 1 trial | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for cell in args.cells.split(","):
        units, past, *rest = cell.split(":")
        spec = f"{units}:{past}:{rest[0] if rest else 'pybullet'}"
        rows = [_peak(spec, n, args) for n in (1, args.trials)]
        (_, small_rss), (big, big_rss) = rows
        print(
            f"| N = {units}, p = {past}, {spec.split(':')[2]} | {args.trials:,} | {big['steps']:,} "
            f"| {big['kind']} | {big['entries']:,} | {big['bytes'] / 2**20:.1f} MiB "
            f"| {big['estimate'] / 2**20:,.1f} MiB | {big_rss / 2**20:.0f} MiB "
            f"| {small_rss / 2**20:.0f} MiB | {os.getloadavg()[0]:.1f} |"
        )


def _peak(spec: str, trials: int, args: argparse.Namespace) -> tuple[dict, int]:
    """The child's figures and its peak resident set (``ru_maxrss``, KiB on Linux)."""
    command = [sys.executable, __file__, "--one", spec, "--trials", str(trials)]
    command += ["--config", args.config] + (
        ["--cache-dir", args.cache_dir] if args.cache_dir else []
    )
    child = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    out = child.stdout.read()
    _, status, usage = os.wait4(child.pid, 0)
    if status:
        sys.exit(f"cell {spec} failed ({status})")
    return json.loads(out.strip().splitlines()[-1]), usage.ru_maxrss * 1024


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=_cli.text_of(unit_counts), default="3,5,7,9")
    parser.add_argument("--past", type=_cli.text_of(_cli.past_list), default="8,12,16")
    parser.add_argument("--trials", type=trial_count, default=10000)
    parser.add_argument("--cache-dir", type=directory, default=None)
    parser.add_argument("--config", type=config_file, default="training/configs/paper.toml")
    parser.add_argument(
        "--cells",
        type=_cli.text_of(_cli.cell_list),
        default=None,
        help="N:p[:engine],... in fresh processes",
    )
    parser.add_argument(
        "--one", type=_cli.text_of(_cli.cell_list), default=None, help=argparse.SUPPRESS
    )
    return parser


def _body(args: argparse.Namespace) -> int | None:
    if args.one:
        return _one_cell(args)
    if args.cells:
        return cells_mode(args)
    units = [int(u) for u in args.units.split(",")]
    pasts = [int(p) for p in args.past.split(",")]
    base = load_config(args.config)
    print("| p | dense table (any N) | " + " | ".join(f"hash, N = {n}" for n in units) + " |")
    print("|---|---|" + "---|" * len(units))
    for p in pasts:
        enc = StateEncoder(base.replace(**{"encoding.past": p}).encoding, 2)
        dense = enc.n_states * 2 * 8
        cells = []
        for n in units:
            config = base.replace(
                **{
                    "robot.units": n,
                    "encoding.past": p,
                    "learning.trials": args.trials,
                    "learning.qtable_budget_mb": 1e-9,
                }
            )
            with Trainer(config, cache_dir=args.cache_dir) as trainer:
                prefill_cache(trainer, None)
                start = time.perf_counter()
                trainer.run_trials(args.trials)
                elapsed = time.perf_counter() - start
                table = trainer.qtable
                steps = sum(trainer.history.steps)
                cells.append(
                    f"{len(table.values):,} entries, {table.memory_bytes / 2**20:.1f} MiB "
                    f"({steps / elapsed / 1e6:.1f} M steps/s)"
                )
        print(f"| {p} | {dense / 2**20:,.1f} MiB | " + " | ".join(cells) + " |")


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
