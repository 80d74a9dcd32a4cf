"""Training speed of the paper config, side by side in one run (issue: primitive cache).

Reports, for N = 9, p = 8, 20,000 trials:
  * cached backend, cold cache (parallel pre-fill of every reachable primitive + training);
  * cached backend, warm cache (training only);
  * full PyBullet backend on the first few trials, its agent steps/s, and the time the
    whole run would take at that rate (extrapolated from the cached run's step count).
It also checks that the full backend's first trials have the same outcomes as the
cached run with the same seed.

    python benchmarks/train_speed.py [--trials 20000] [--full-trials 200] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from training.config import load_config
from training.run import prefill_cache
from training.trainer import Trainer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20000)
    parser.add_argument("--full-trials", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--config", default="training/configs/paper.toml")
    args = parser.parse_args()
    config = load_config(args.config, **{"learning.trials": args.trials})

    with tempfile.TemporaryDirectory(prefix="sb-bench-") as cache_dir:
        start = time.perf_counter()
        with Trainer(config, cache_dir=cache_dir) as cold:
            filled = prefill_cache(cold, args.jobs)
            fill_s = time.perf_counter() - start
            cold.learn()
        cold_s = time.perf_counter() - start
        steps = sum(cold.history.steps)

        start = time.perf_counter()
        with Trainer(config, cache_dir=cache_dir) as warm:
            warm.learn()
        warm_s = time.perf_counter() - start
        assert warm.history == cold.history, "warm and cold runs must be identical"

    full_config = config.replace(backend="full")
    start = time.perf_counter()
    with Trainer(full_config) as full:
        full.learn(trials=args.full_trials)
    full_s = time.perf_counter() - start
    full_steps = sum(full.history.steps)
    full_rate = full_steps / full_s
    extrapolated = steps / full_rate

    print(
        f"paper config: N={config.robot.units}, p={config.encoding.past}, "
        f"{args.trials} trials, {steps:,} agent steps; {args.jobs} jobs"
    )
    print("| backend | wall time | agent steps/s | vs full |")
    print("|---|---|---|---|")
    print(
        f"| cached, cold ({filled} primitives filled in {fill_s:.1f} s) | {cold_s:.1f} s | "
        f"{steps / cold_s:,.0f} | {extrapolated / cold_s:,.0f}x |"
    )
    print(
        f"| cached, warm | {warm_s:.1f} s | {steps / warm_s:,.0f} | {extrapolated / warm_s:,.0f}x |"
    )
    print(
        f"| full ({args.full_trials} trials, {full_steps} steps in {full_s:.1f} s) | "
        f"{extrapolated / 3600:.1f} h (extrapolated) | {full_rate:,.1f} | 1x |"
    )
    pairs = list(zip(full.history.outcome, full.history.steps, strict=True))
    cached_head = list(zip(cold.history.outcome, cold.history.steps, strict=False))[: len(pairs)]
    mismatch = next(
        (i for i, (a, b) in enumerate(zip(pairs, cached_head, strict=True)) if a != b), None
    )
    verdict = (
        "identical outcomes and step counts"
        if mismatch is None
        else f"first difference at trial {mismatch + 1}: full {pairs[mismatch]}, "
        f"cached {cached_head[mismatch]}"
    )
    print(f"full vs cached on the first {len(pairs)} trials: {verdict}")


if __name__ == "__main__":
    main()
