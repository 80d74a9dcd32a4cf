"""``snake-bullet train``: a headless training run with a progress bar and checkpoints."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from training.cli._types import (
    add_backend_argument,
    add_engine_argument,
    config_file,
    engine_installed,
    nonnegative_int,
    task_name,
    trial_count,
    unit_count,
    worker_count,
    writable_directory,
)


def add_common_config(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=config_file, help="TOML config (default: the paper's values)")
    p.add_argument("--units", type=unit_count, help="number of units N")
    p.add_argument("--past", type=nonnegative_int, help="action memory p")
    add_backend_argument(p)
    p.add_argument("--friction", choices=("coulomb", "native"), help="friction model")
    add_engine_argument(p)
    p.add_argument(
        "--cache-dir",
        type=writable_directory,
        help="primitive cache directory (default $SNAKE_BULLET_CACHE or ~/.cache/snake-bullet)",
    )


def config_from_args(args: argparse.Namespace, **extra: Any) -> Any:
    from snake_bullet.backends import choose_backend
    from training.learner.config import load_config

    config = load_config(
        args.config,
        **{
            "robot.units": args.units,
            "encoding.past": args.past,
            "backend": args.backend,
            "physics.friction": args.friction,
            "physics.engine": args.engine,
            **extra,
        },
    )
    config = engine_installed(config)
    backend, note = choose_backend(args.backend, config.physics.friction, config.backend)
    if note is not None:
        print(note, file=sys.stderr)
    if backend != config.backend:
        config = config.replace(backend=backend)
    return config


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "train",
        help="train the paper's learner headless",
        description="Q-learning with propagation of motion; writes a run "
        "directory with history, Q-table, figures and checkpoints.",
    )
    add_common_config(p)
    from training.learners.base import DEFAULT_LEARNER, LEARNERS

    p.add_argument(
        "--learner",
        choices=tuple(LEARNERS),
        default=DEFAULT_LEARNER,
        help="; ".join(f"{r.name}: {r.summary}" for r in LEARNERS.values())
        + f" (default {DEFAULT_LEARNER})",
    )
    p.add_argument(
        "--task",
        type=task_name,
        help="reach (the paper's), waypoints, forward or pegs; without --config its file in "
        "training/configs/ gives the defaults (docs/tasks.md)",
    )
    p.add_argument("--trials", type=trial_count, help="number of trials")
    p.add_argument("--seed", type=nonnegative_int, help="RNG seed")
    p.add_argument(
        "--out",
        type=writable_directory,
        help="run directory (default runs/N<units>-p<past>-s<seed>)",
    )
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    p.add_argument("--checkpoint-every", type=trial_count, help="trials between checkpoints")
    p.add_argument(
        "--jobs",
        type=worker_count,
        help="workers simulating missing primitives (default: all cores)",
    )
    fill = p.add_mutually_exclusive_group()
    fill.add_argument(
        "--prefill",
        dest="prefill",
        action="store_const",
        const=True,
        help="simulate every reachable primitive first (the default for N <= 11)",
    )
    fill.add_argument(
        "--on-demand",
        dest="prefill",
        action="store_const",
        const=False,
        help="simulate only the primitives the run reaches (the default for N >= 12)",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from training.learner.config import load_config

    out = args.out
    if args.resume and out and args.config is None and (Path(out) / "config.toml").is_file():
        args.config = str(Path(out) / "config.toml")
    if args.task is not None and args.config is None:
        from training.learner.config import task_config_file

        args.config = str(task_config_file(args.task))
    config = config_from_args(
        args,
        **{
            "learning.trials": args.trials,
            "learning.seed": args.seed,
            "learning.checkpoint_every": args.checkpoint_every,
        },
    )
    if args.task is not None and config.task.name != args.task:
        from snake_bullet.errors import ConfigError

        raise ConfigError(f"--task {args.task}: the config's task.name is {config.task.name!r}")
    if out is None:
        tag = "" if config.task.name == "reach" else f"{config.task.name}-"
        out = f"runs/{tag}N{config.robot.units}-p{config.encoding.past}-s{config.learning.seed}"
    del load_config
    # Only now: the learner pulls in numba (~0.2 CPU-s), which a refused config never needs.
    from training.run import Interrupted, train, train_learner

    if args.learner != "paper":
        from snake_bullet.errors import ConfigError
        from training.learners.base import learner_record

        learner_record(args.learner).require()
        if args.resume:
            raise ConfigError(
                f"--resume continues the paper learner's checkpoints; --learner "
                f"{args.learner} runs are written whole (run it again with a new --out)"
            )
        result = train_learner(config, args.learner, out, cache_dir=args.cache_dir)
        greedy = result["greedy"]
        print(
            f"{args.learner}: {result['trials']} trials in {result['wall_s']:.1f} s; greedy "
            f"policy: {greedy['outcome']} in {greedy['steps']} steps"
        )
        print(f"run directory: {out} (summary.json, history.csv)")
        return 0

    bars: list[Any] = []  # created on the first update, after any cache pre-fill bar

    def progress(done: int, n: int, recent: int) -> None:
        if not bars:
            bars.append(
                tqdm(
                    total=config.learning.trials,
                    desc="trials",
                    unit="trial",
                    file=sys.stderr,
                    disable=None,
                )
            )
        bars[0].n = done
        bars[0].set_postfix_str(f"successes/50={recent}")
        bars[0].refresh()

    try:
        summary = train(
            config,
            out,
            resume=args.resume,
            cache_dir=args.cache_dir,
            jobs=args.jobs,
            progress=progress,
            prefill=args.prefill,
            notify=lambda note: print(f"snake-bullet train: {note}", file=sys.stderr),
        )
    except Interrupted as exc:
        for bar in bars:
            bar.close()  # before the message, so the bar cannot overwrite it
        print(f"snake-bullet train: {exc}", file=sys.stderr)
        return 130
    finally:
        for bar in bars:
            bar.close()
    greedy = summary["greedy"]
    print(
        f"{summary['trials']} trials in {summary.get('wall_s', 0):.1f} s; success rate over "
        f"the last 10%: {summary['success_rate_last_10pct']:.1%}; greedy policy: "
        f"{greedy['outcome']} in {greedy['steps']} steps"
    )
    print(f"run directory: {out} (learning_curve.png, locomotion.png, summary.json)")
    return 0
