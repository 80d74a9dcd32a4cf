"""``snake-bullet evaluate``: roll out a saved policy, rewrite its figure and summary;
with ``--units M`` or ``--stochastic``, roll it out on a body of M units (transfer)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from snake_bullet.errors import ConfigError
from training.cli._types import (
    add_engine_argument,
    nonnegative_int,
    positive_float,
    trial_count,
    unit_count,
    writable_directory,
    writable_file,
)


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "evaluate",
        help="roll out a trained run's policy (greedy; or on another body, --units M)",
        description=(
            "Without --units/--stochastic: the greedy rollout of the run, rewriting its "
            "locomotion figure and summary. With --units M and/or --stochastic: the run's "
            "head policy on a body of M units (default: its own), greedy plus, with "
            "--stochastic, --episodes Boltzmann trials; prints success and steps and "
            "writes nothing into the run. With --gui: the greedy rollout played in "
            "PyBullet's GUI window at --speed times real time; writes nothing."
        ),
    )
    p.add_argument(
        "--run", required=True, type=writable_directory, help="run directory written by 'train'"
    )
    p.add_argument(
        "--greedy",
        action="store_true",
        help="greedy (argmax-Q) rollout; always done, accepted for clarity",
    )
    p.add_argument("--units", type=unit_count, help="roll out on a body of M units (transfer)")
    p.add_argument(
        "--stochastic", action="store_true", help="also --episodes Boltzmann (eq. 12) trials"
    )
    p.add_argument(
        "--episodes", type=trial_count, help="--stochastic: Boltzmann trials (default 100)"
    )
    p.add_argument(
        "--temperature", type=positive_float, help="--stochastic: Boltzmann T (default: the run's)"
    )
    p.add_argument(
        "--seed", type=nonnegative_int, help="--stochastic: the trials' seed (default 0)"
    )
    p.add_argument("--json", action="store_true", help="transfer: print one JSON object")
    p.add_argument("--gif", type=writable_file, help="also write an animated GIF of the rollout")
    p.add_argument(
        "--gui",
        action="store_true",
        help="watch the greedy rollout in PyBullet's GUI window (needs a display), then exit; "
        "writes nothing into the run",
    )
    p.add_argument(
        "--speed",
        type=positive_float,
        help="--gui: times real time (default 1: one control step per 0.5 s)",
    )
    p.add_argument("--cache-dir", type=writable_directory, help="primitive cache directory")
    add_engine_argument(p)
    p.set_defaults(func=_run)


#: Options that mean something in one mode only: (option, attribute, the mode it needs).
MODE_ONLY = (
    ("--episodes", "episodes", "stochastic"),
    ("--temperature", "temperature", "stochastic"),
    ("--seed", "seed", "stochastic"),
    ("--speed", "speed", "gui"),
)


def _check_modes(args: argparse.Namespace) -> None:
    """Refuse, before any work, an option the chosen mode would ignore (it used to be
    silently dropped: ``--episodes 5`` without ``--stochastic`` ran one greedy trial).
    ``--gui``'s own exclusions come first: they name the mode the user asked for."""
    if args.gui:
        for flag, given in (
            ("--units", args.units is not None),
            ("--stochastic", args.stochastic),
            ("--gif", args.gif is not None),
            ("--json", args.json),
        ):
            if given:
                raise ConfigError(f"--gui: not with {flag} (it plays the run's own greedy rollout)")
    for flag, name, mode in MODE_ONLY:
        if getattr(args, name) is not None and not getattr(args, mode):
            raise ConfigError(f"{flag}: only with --{mode}")
    if args.json and not (args.units is not None or args.stochastic):
        raise ConfigError("--json: only with --units or --stochastic (the transfer result)")
    args.episodes = 100 if args.episodes is None else args.episodes
    args.seed = 0 if args.seed is None else args.seed
    args.speed = 1.0 if args.speed is None else args.speed


def _run(args: argparse.Namespace) -> int:
    _check_modes(args)
    if args.gui:
        return _watch(args)
    if args.units is not None or args.stochastic:
        return _transfer(args)
    from training.run import evaluate

    summary = evaluate(args.run, cache_dir=args.cache_dir, gif=args.gif, engine=args.engine)
    greedy = summary["greedy"]
    print(
        f"greedy policy: {greedy['outcome']} in {greedy['steps']} steps "
        f"(final distance {greedy['final_distance_m']} m); wrote {args.run}/locomotion.png"
    )
    if args.gif:
        print(f"wrote {args.gif}")
    return 0


def _watch(args: argparse.Namespace) -> int:
    from training.run import watch

    greedy = watch(args.run, speed=args.speed, cache_dir=args.cache_dir, engine=args.engine)
    print(
        f"greedy policy: {greedy['outcome']} in {greedy['steps']} steps "
        f"(final distance {greedy['final_distance_m']} m), watched at {args.speed:g}x real time"
    )
    return 0


def _transfer(args: argparse.Namespace) -> int:
    from training.study.transfer.rollout import transfer

    if args.gif:
        raise ConfigError("--gif: only for the run's own greedy rollout (without --units)")
    result = transfer(
        args.run,
        args.units,
        episodes=args.episodes,
        stochastic=args.stochastic,
        temperature=args.temperature,
        seed=args.seed,
        cache_dir=args.cache_dir,
        engine=args.engine,
    )
    if args.json:
        print(json.dumps(result))
        return 0
    head = (
        f"policy trained at N={result['trained_units']} (p={result['past']}) on N={result['units']}"
    )
    greedy = result["greedy"]
    print(f"{head}: greedy {greedy['outcome']} in {greedy['steps']} steps")
    if "stochastic" in result:
        s = result["stochastic"]
        steps = "–" if s["steps_mean_success"] is None else f"{s['steps_mean_success']:.1f}"
        print(
            f"{head}: stochastic (T={s['temperature']:g}, seed {s['seed']}) "
            f"{s['success_rate']:.1%} of {s['episodes']} episodes reach the goal, "
            f"mean steps of those {steps}"
        )
    return 0
