"""``snake-bullet baselines``: random, whole-body Q-learning and a designed gait vs the paper."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from training.cli._types import (
    config_file,
    int_range,
    nonnegative_int,
    trial_count,
    unit_count,
    worker_count,
    writable_directory,
)


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "baselines",
        help="compare the learner with random, whole-body Q-learning and a designed gait",
        description=(
            "Run the proposed learner, a random policy and a steered serpenoid-like gait at N "
            "units, and whole-body Q-learning (eqs. (8)-(9), no propagation, N <= 4) next to "
            "the proposed learner at each small N, all on the same task and physics. Writes "
            "OUT/baselines.md, OUT/baselines.csv and OUT/baselines.json."
        ),
    )
    parser.add_argument("--units", type=unit_count, default=9, help="N (default 9)")
    parser.add_argument(
        "--trials", type=trial_count, default=10000, help="trials at N (default 10000)"
    )
    parser.add_argument(
        "--whole-body-units",
        type=int_range,
        default=[2, 3, 4],
        help="small N for whole-body vs proposed (default 2..4; at most 4)",
    )
    parser.add_argument(
        "--whole-body-trials",
        type=trial_count,
        default=300,
        help="trials per small-N run (default 300)",
    )
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="RNG seed (default 0)")
    parser.add_argument(
        "--out", default="runs/baselines", type=writable_directory, help="output directory"
    )
    parser.add_argument(
        "--config", type=config_file, help="TOML config (default: the paper's values)"
    )
    parser.add_argument(
        "--cache-dir",
        type=writable_directory,
        help="primitive cache directory (default $SNAKE_BULLET_CACHE or ~/.cache/snake-bullet)",
    )
    parser.add_argument("--jobs", type=worker_count, help="workers for the cache pre-fill")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from snake_bullet.errors import ConfigError, expected
    from snake_bullet.storage import atomic_write_text
    from training.learner.config import load_config
    from training.study.baselines.comparison import (
        MAX_WHOLE_BODY_UNITS,
        baselines_csv,
        baselines_markdown,
        gait_grid_markdown,
        run_baselines,
    )

    bad = [n for n in args.whole_body_units if n > MAX_WHOLE_BODY_UNITS]
    if bad:
        raise ConfigError(expected("--whole-body-units", f"N <= {MAX_WHOLE_BODY_UNITS}", bad))
    config = load_config(
        args.config,
        **{"robot.units": args.units, "learning.trials": args.trials, "learning.seed": args.seed},
    )
    start = time.perf_counter()
    result = run_baselines(
        config,
        whole_body_units=args.whole_body_units,
        whole_body_trials=args.whole_body_trials,
        cache_dir=args.cache_dir,
        jobs=args.jobs,
        progress=True,
        notify=lambda message: print(f"baselines: {message}", file=sys.stderr),
    )
    wall = time.perf_counter() - start
    out = Path(args.out)
    table = baselines_markdown(result["rows"])
    grid = gait_grid_markdown(result["gait_grid"])
    atomic_write_text(
        out / "baselines.md", f"{table}\nDesigned gait grid (N={args.units}):\n\n{grid}"
    )
    atomic_write_text(out / "baselines.csv", baselines_csv(result["rows"]))
    atomic_write_text(
        out / "baselines.json",
        json.dumps({**result, "wall_s": round(wall, 1), "config": config.to_dict()}, indent=1)
        + "\n",
    )
    print(table, end="")
    print(f"wall time {wall:.1f} s; written {out / 'baselines.md'}, baselines.csv, baselines.json")
    return 0
