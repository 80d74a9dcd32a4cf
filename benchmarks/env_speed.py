"""Env steps per second of ``SnakeBullet/Reach-v0`` with random actions, per info mode.

Rows, all on the cached backend (the primitive memo) with the same seeded actions:

- ``make``: one env from ``gymnasium.make`` (its wrappers included), reset when an
  episode ends;
- ``make_vec sync``: ``gymnasium.make_vec(..., vectorization_mode="sync")``, a
  ``SyncVectorEnv`` of ``--envs`` envs that resets them itself; env steps are vector
  steps × envs;
- ``DummyVecEnv``: Stable-Baselines3's, when it is installed; otherwise the same loop
  written out (``DummyVecEnv.step_wait``: step each env, add ``TimeLimit.truncated``,
  reset on done, and ``copy.deepcopy`` the list of infos), marked ``emulated``.

Each row runs ``--info full`` and ``minimal``.  A warm-up of ``--warmup`` steps per env
is not timed, and every row reports the primitives simulated while timed (0: the table
is the memo's speed, not the simulator's).  Rates are per CPU second of this process
(the envs run in this thread), best of ``--repeats``.  Next to them, for comparing
machines and loads: the CPU time of a pure-Python loop of 10**6 additions, and the load
average before and after.  Usage::

    python benchmarks/env_speed.py [--units 9] [--steps 20000] [--envs 8] [--cache-dir DIR]
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import gymnasium
import numpy as np

import snake_bullet  # noqa: F401  (registers the envs)
from training.cli._types import directory, nonnegative_int, positive_int, unit_count

ENV_ID = "SnakeBullet/Reach-v0"


def reference_seconds() -> float:
    """CPU seconds of ``for i in range(10**6): total += i``, best of three."""
    best = float("inf")
    for _ in range(3):
        started = time.process_time()
        total = 0
        for i in range(1_000_000):
            total += i
        best = min(best, time.process_time() - started)
    return best


def _simulated(envs: list[Any]) -> int:
    return sum(env.unwrapped.task.backend.primitives_simulated for env in envs)


def single(kwargs: dict[str, Any], actions: np.ndarray, warmup: int) -> tuple[int, float, int]:
    env = gymnasium.make(ENV_ID, **kwargs)
    try:
        env.reset(seed=0)

        def run(chunk: np.ndarray) -> None:
            step, reset = env.step, env.reset
            for action in chunk:
                _, _, terminated, truncated, _ = step(action)
                if terminated or truncated:
                    reset()

        run(actions[:warmup])
        before = _simulated([env])
        started = time.process_time()
        run(actions)
        return len(actions), time.process_time() - started, _simulated([env]) - before
    finally:
        env.close()


def sync_vector(
    kwargs: dict[str, Any], actions: np.ndarray, warmup: int, n: int
) -> tuple[int, float, int]:
    vec = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", **kwargs)
    try:
        vec.reset(seed=0)
        batches = actions[: (len(actions) // n) * n].reshape(-1, n)
        for batch in batches[: max(1, warmup // n)]:
            vec.step(batch)
        envs = list(vec.envs)  # type: ignore[attr-defined]
        before = _simulated(envs)
        started = time.process_time()
        for batch in batches:
            vec.step(batch)
        return batches.size, time.process_time() - started, _simulated(envs) - before
    finally:
        vec.close()


def dummy_vec(
    kwargs: dict[str, Any], actions: np.ndarray, warmup: int, n: int
) -> tuple[int, float, int, bool]:
    """SB3's DummyVecEnv when installed, else its ``step_wait`` loop written out."""
    batches = actions[: (len(actions) // n) * n].reshape(-1, n)
    try:
        from stable_baselines3.common.vec_env import DummyVecEnv
    except ImportError:
        DummyVecEnv = None
    if DummyVecEnv is not None:
        fns: list[Callable[[], Any]] = [lambda: gymnasium.make(ENV_ID, **kwargs)] * n
        vec = DummyVecEnv(fns)
        try:
            vec.reset()
            for batch in batches[: max(1, warmup // n)]:
                vec.step(batch)
            envs = vec.envs
            before = _simulated(envs)
            started = time.process_time()
            for batch in batches:
                vec.step(batch)
            return batches.size, time.process_time() - started, _simulated(envs) - before, True
        finally:
            vec.close()
    envs = [gymnasium.make(ENV_ID, **kwargs) for _ in range(n)]
    try:
        infos: list[dict[str, Any]] = [{} for _ in envs]
        for i, env in enumerate(envs):
            env.reset(seed=i)

        def run(chunk: np.ndarray) -> None:
            for batch in chunk:
                for i, env in enumerate(envs):
                    obs, _, terminated, truncated, info = env.step(batch[i])
                    info["TimeLimit.truncated"] = truncated and not terminated
                    if terminated or truncated:
                        info["terminal_observation"] = obs
                        env.reset()
                    infos[i] = info
                copy.deepcopy(infos)

        run(batches[: max(1, warmup // n)])
        before = _simulated(envs)
        started = time.process_time()
        run(batches)
        return batches.size, time.process_time() - started, _simulated(envs) - before, False
    finally:
        for env in envs:
            env.close()


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--units", type=unit_count, default=9)
    parser.add_argument(
        "--steps", type=positive_int, default=20_000, help="timed env steps per row"
    )
    parser.add_argument("--envs", type=positive_int, default=8, help="envs of the vector rows")
    parser.add_argument("--warmup", type=nonnegative_int, default=4_000, help="untimed steps first")
    parser.add_argument("--repeats", type=positive_int, default=3)
    parser.add_argument(
        "--cache-dir", type=directory, help="primitive cache (default: the user cache)"
    )
    return parser


def _body(args: argparse.Namespace) -> int | None:

    load_before = os.getloadavg()
    reference = reference_seconds()
    actions = np.random.default_rng(0).integers(0, 2, size=args.steps)
    print(
        f"N = {args.units}, {args.steps} timed steps a row, {args.envs} envs a vector, "
        f"best of {args.repeats}; reference: 10**6 additions in {reference:.3f} CPU s; "
        f"load average {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}"
    )
    print("| path | info | env steps/s | primitives simulated while timed |")
    print("|---|---|---:|---:|")
    for info in ("full", "minimal"):
        kwargs = {"units": args.units, "info": info, "cache_dir": args.cache_dir}
        rows: dict[str, list[tuple[int, float, int]]] = {}
        emulated = True
        for _ in range(args.repeats):  # the rows take turns
            rows.setdefault("make", []).append(single(kwargs, actions, args.warmup))
            rows.setdefault(f"make_vec sync ({args.envs})", []).append(
                sync_vector(kwargs, actions, args.warmup, args.envs)
            )
            *result, real = dummy_vec(kwargs, actions, args.warmup, args.envs)
            emulated = not real
            name = f"DummyVecEnv ({args.envs}{', emulated' if emulated else ''})"
            rows.setdefault(name, []).append((result[0], result[1], result[2]))
        for name, runs in rows.items():
            best = max(runs, key=lambda r: r[0] / r[1])
            print(f"| {name} | {info} | {best[0] / best[1]:,.0f} | {sum(r[2] for r in runs)} |")
    load_after = os.getloadavg()
    try:
        import stable_baselines3  # noqa: F401

        sb3 = "Stable-Baselines3 is installed: the DummyVecEnv rows are its own"
    except ImportError:
        sb3 = "Stable-Baselines3 is not installed: the DummyVecEnv rows are emulated"
    print(f"{sb3}; load average after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
