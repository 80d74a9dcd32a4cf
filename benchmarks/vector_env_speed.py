"""Env steps per second of the batched vector env against SyncVectorEnv of the single env.

    PYTHONPATH=$PWD python benchmarks/vector_env_speed.py [--units 9] [--envs 1024]

Same run, same machine: the compiled :class:`training.envs.vector.ReachVectorEnv` at B
envs, and Gymnasium's ``SyncVectorEnv`` of 8 single ``SnakeBullet/Reach-v0`` envs (a
common RL baseline), both under uniform random actions drawn before timing, both on
the cached backend with a warm cache.  Prints steps/s, the ratio and the load average
(the machine is shared: a loaded core slows both).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import gymnasium
import numpy as np

import snake_bullet  # noqa: F401  (registers the envs)
from snake_bullet.envs import VECTOR_ENTRY_POINTS
from training.cli._types import positive_float, positive_int, unit_count


def _rate(env: Any, actions: np.ndarray, seconds: float) -> float:
    env.reset(seed=0)
    env.step(actions[0])  # compile / warm
    done, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions:
            env.step(a)
        done += actions.size
    return done / (time.perf_counter() - start)


def build_parser() -> argparse.ArgumentParser:
    p = _cli.parser(__doc__, __file__)
    p.add_argument("--units", type=unit_count, default=9)
    p.add_argument("--envs", type=positive_int, default=1024)
    p.add_argument("--seconds", type=positive_float, default=3.0, help="timed per row")
    p.add_argument("--env-id", choices=tuple(VECTOR_ENTRY_POINTS), default="SnakeBullet/Reach-v0")
    return p


def _body(args: argparse.Namespace) -> int:
    rng = np.random.default_rng(0)
    kw = {"units": args.units}
    venv = gymnasium.make_vec(
        args.env_id, num_envs=args.envs, vectorization_mode="vector_entry_point", **kw
    )
    fast = _rate(venv, rng.integers(0, 2, size=(200, args.envs)), args.seconds)
    venv.close()
    sync = gymnasium.make_vec(args.env_id, num_envs=8, vectorization_mode="sync", **kw)
    slow = _rate(sync, rng.integers(0, 2, size=(200, 8)), args.seconds)
    sync.close()
    load = os.getloadavg()
    print(f"{args.env_id} N={args.units}")
    print(f"vector env B={args.envs}: {fast:,.0f} env steps/s")
    print(f"SyncVectorEnv x8 of the single env: {slow:,.0f} env steps/s")
    print(f"ratio {fast / slow:.0f}x; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
