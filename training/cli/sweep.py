"""``snake-bullet sweep``: the learner over a grid of (N, p, seed), resumable, in parallel."""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

from training.cli._types import (
    add_engine_argument,
    config_file,
    engine_installed,
    int_range,
    seed_count,
    trial_count,
    worker_count,
    writable_directory,
)

#: ``training.study.sweep.budget.KINDS`` (not imported here: ``--help`` stays light; a test
#: checks the two agree).
BUDGET_KINDS = ("fixed", "plateau")


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="train every (N, p, seed) cell; results.csv and figures",
        description=(
            "Run the paper's learner for every (units N, action memory p, seed) cell on the "
            "cached backend. Each N's primitive cache is pre-filled once in parallel; finished "
            "cells are written to OUT/cells/ and skipped on a rerun; OUT/results.csv has one "
            "row per cell and OUT/figures/ the plots."
        ),
    )
    parser.add_argument(
        "--units", type=int_range, default=[3, 5, 7, 9], help="N values, e.g. 3,5,7,9 or 3..9"
    )
    parser.add_argument(
        "--past",
        type=_past_values,
        default=list(range(11)),
        help="p values, e.g. 0..10; or 'study': 0..N+1 for N <= 11, else 0, N//2, N-4..N+1; "
        "or 'matched': N//2..N+1",
    )
    parser.add_argument(
        "--encodings",
        type=_names,
        default=("",),
        help="head-angle encodings as a grid axis: paper,exact (default: the config's own)",
    )
    parser.add_argument(
        "--goals",
        type=_names,
        default=("",),
        help="goal families as a grid axis: fixed,body (default: the config's own)",
    )
    parser.add_argument(
        "--aliasing-episodes",
        type=trial_count,
        default=None,
        help="Boltzmann episodes of each final table that measure the visited aliasing",
    )
    parser.add_argument(
        "--seeds", type=seed_count, default=5, help="seeds per cell: 0..SEEDS-1 (default 5)"
    )
    parser.add_argument(
        "--trials",
        type=trial_count,
        help="trials per cell; its cap under --budget plateau (default: the config's)",
    )
    parser.add_argument(
        "--budget",
        choices=BUDGET_KINDS,
        default="fixed",
        help="fixed: every cell runs --trials; plateau: a cell stops once its success has "
        "settled (docs/sweeps.md), at the latest at --trials, and its row says which",
    )
    parser.add_argument(
        "--min-trials",
        type=trial_count,
        default=None,
        help="plateau: trials every cell runs before it may stop (default 20000, >= 5000)",
    )
    parser.add_argument("--jobs", type=worker_count, help="worker processes (default: all cores)")
    parser.add_argument(
        "--out",
        default="runs/sweep",
        type=writable_directory,
        help="sweep directory (default runs/sweep)",
    )
    parser.add_argument("--executor", choices=("local", "ray"), default="local")
    parser.add_argument("--address", help="Ray cluster address (default: start a local Ray)")
    parser.add_argument(
        "--config", type=config_file, help="TOML config for everything but N, p, seed, trials"
    )
    parser.add_argument(
        "--cache-dir",
        type=writable_directory,
        help="primitive cache directory (default $SNAKE_BULLET_CACHE or ~/.cache/snake-bullet)",
    )
    parser.add_argument(
        "--figures", type=writable_directory, help="figure directory (default OUT/figures)"
    )
    parser.add_argument(
        "--figure-prefix", default="sweep_", help="figure file name prefix (default sweep_)"
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    add_engine_argument(parser)
    parser.set_defaults(func=_run)


def _past_values(text: str) -> list[int] | str:
    name = text.strip()
    return name if name in ("study", "matched") else int_range(text)


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"expected names like 'paper,exact', got {text!r}")
    return names


def _run(args: argparse.Namespace) -> int:
    from snake_bullet.cache.cost import describe_seconds
    from snake_bullet.cache.fill_ray import check_ray_address
    from training.learner.config import load_config
    from training.report.sweep_results import summary_markdown
    from training.study.sweep.budget import BudgetRule
    from training.study.sweep.cells import ALIASING_EPISODES, PAST_GRIDS, plan_cells
    from training.study.sweep.driver import Sweep, import_ray

    if args.executor == "ray":
        check_ray_address(args.address)  # a cluster that is not there, before any work
        import_ray()  # fail fast with the install hint
    elif args.address:
        print(
            "snake-bullet sweep: note: --address is only used with --executor ray", file=sys.stderr
        )
    config = engine_installed(load_config(args.config, **{"physics.engine": args.engine}))
    trials = args.trials if args.trials is not None else config.learning.trials
    pasts = PAST_GRIDS[args.past] if isinstance(args.past, str) else args.past
    if args.min_trials is not None and args.budget != "plateau":
        print("snake-bullet sweep: error: --min-trials needs --budget plateau", file=sys.stderr)
        return 2
    budget = BudgetRule(
        args.budget, **({} if args.min_trials is None else {"min_trials": args.min_trials})
    )
    cells = plan_cells(args.units, pasts, range(args.seeds), trials, args.encodings, args.goals)
    sweep = Sweep(
        args.out,
        config,
        cells,
        cache_dir=args.cache_dir,
        jobs=args.jobs,
        executor=args.executor,
        address=args.address,
        aliasing_episodes=args.aliasing_episodes or ALIASING_EPISODES,
        budget=budget,
    )
    est = sweep.estimate
    print(
        f"snake-bullet sweep: {est['cells']} cells, budget {budget.describe()}; about "
        f"{est['expected_agent_steps']:.3g} agent steps expected "
        f"({describe_seconds(est['expected_learning_s'])} of learning), at most "
        f"{est['max_agent_steps']:.3g}; a cold cache would simulate about "
        f"{est['cold_fill_cpu_hours']:.2g} CPU-hours of primitives",
        file=sys.stderr,
    )
    start = time.perf_counter()
    skipped = len(cells) - len(sweep.pending())
    rows = sweep.run()
    wall = time.perf_counter() - start
    print(summary_markdown(rows), end="")
    print(
        f"{len(cells)} cells ({skipped} already done) in {wall:.1f} s "
        f"(prefill {sweep.timings.get('prefill_s', 0.0):.1f} s, cells "
        f"{sweep.timings.get('cells_s', 0.0):.1f} s, {sweep.jobs} jobs, {args.executor})"
    )
    print(f"results: {os.path.join(args.out, 'results.csv')}")
    if not args.no_plots:
        from training.report.plots_sweep import plot_sweep
        from training.report.sweep_results import read_results

        figures = plot_sweep(
            args.out, read_results(sweep.results_path), args.figures, args.figure_prefix
        )
        print("figures: " + ", ".join(str(f) for f in figures))
    return 0
