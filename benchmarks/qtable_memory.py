"""Q-table memory per p and N: the dense size (any N) and the hash table after a run.

    python benchmarks/qtable_memory.py [--units 3,5,7,9] [--past 8,12,16] [--trials 10000]

The dense table has 360 x (2^(p+1) - 1) x 2 entries of 8 bytes for the paper's bins,
whatever N.  A sparse (hash) table holds the entries ever updated, 16 bytes a slot at
most half full; how many depends on N, p and the run, so each cell trains the paper
task for ``--trials`` trials on the cached primitives with the hash table forced.
N with no primitives in the cache is filled first (N = 9: about 2 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import time

from training.learner.config import load_config
from training.learner.encoding import StateEncoder
from training.learner.trainer import Trainer
from training.run import prefill_cache


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--units", default="3,5,7,9")
    parser.add_argument("--past", default="8,12,16")
    parser.add_argument("--trials", type=int, default=10000)
    parser.add_argument("--cache-dir", default=None)
    parser.add_argument("--config", default="training/configs/paper.toml")
    args = parser.parse_args()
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


if __name__ == "__main__":
    main()
