"""argparse type validators: bad values become one-line usage errors (exit 2)."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any


def _number(text: str, kind: type) -> float | int:
    try:
        value = kind(text)
    except ValueError:
        name = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"expected {name}, got {text!r}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def task_name(text: str) -> str:
    """``--task``: a name of the task table (imported only when the option is given)."""
    from training.learner.task import TASKS

    if text not in TASKS:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(TASKS)}, got {text!r}")
    return text


def positive_int(text: str) -> int:
    value = int(_number(text, int))
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def _at_most(text: str, maximum: int, why: str) -> int:
    value = positive_int(text)
    if value > maximum:
        raise argparse.ArgumentTypeError(f"expected at most {maximum:,} ({why}), got {text!r}")
    return value


def unit_count(text: str) -> int:
    """``--units``: 1 .. ``snake_bullet.robot.generator.MAX_UNITS``."""
    from snake_bullet.robot.generator import MAX_UNITS

    return _at_most(text, MAX_UNITS, "units a snake may have")


def trial_count(text: str) -> int:
    """A count of trials or episodes: 1 .. ``training.learner.config.MAX_TRIALS``."""
    from training.learner.config import MAX_TRIALS

    return _at_most(text, MAX_TRIALS, "trials of one run")


def shard_size(text: str) -> int:
    """``--shard-size``: 1 .. ``snake_bullet.cache.cost.MAX_FILL_PAIRS`` (no fill has more)."""
    from snake_bullet.cache.cost import MAX_FILL_PAIRS

    return _at_most(text, MAX_FILL_PAIRS, "pairs a fill may have")


def seed_count(text: str) -> int:
    """``sweep --seeds``: 1 .. ``training.study.sweep.cost.MAX_CELLS`` (each seed is a cell)."""
    from training.study.sweep.cost import MAX_CELLS

    return _at_most(text, MAX_CELLS, "cells a sweep plans")


def nonnegative_int(text: str) -> int:
    value = int(_number(text, int))
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def max_local_jobs() -> int:
    """Worker processes one machine may start: 4 per core.  Each worker builds its own
    PyBullet world, so more only add memory and start-up time, and ``--jobs 1000000``
    would try to fork a million processes before simulating anything."""
    return 4 * (os.cpu_count() or 1)


def worker_count(text: str) -> int:
    """``--jobs`` for a local process pool: 1 .. :func:`max_local_jobs`."""
    value = positive_int(text)
    if value > max_local_jobs():
        raise argparse.ArgumentTypeError(
            f"expected at most {max_local_jobs()} (4 per core), got {text!r}"
        )
    return value


def finite_float(text: str) -> float:
    return float(_number(text, float))


def positive_float(text: str) -> float:
    value = float(_number(text, float))
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def directory(text: str) -> str:
    """A folder that may not exist yet, but is not (and does not lie under) a file."""
    path = Path(text)
    for candidate in (path, *path.parents):
        if os.path.exists(candidate):  # False, not OSError, for a name too long
            if not candidate.is_dir():
                raise argparse.ArgumentTypeError(
                    f"expected a directory, got {text!r} ({str(candidate)!r} is a file)"
                )
            break
    return text


def writable_directory(text: str) -> str:
    """A folder the command can write into, checked now, before any expensive work."""
    from snake_bullet.storage import check_writable_dir

    directory(text)
    try:
        check_writable_dir(text)
    except OSError as exc:
        raise argparse.ArgumentTypeError(
            f"cannot write into {text!r}: {exc.strerror or exc}"
        ) from None
    return text


def writable_file(text: str) -> str:
    """A file path the command can write (atomically), checked before any expensive work."""
    from snake_bullet.storage import check_writable_file

    directory(str(Path(text).parent))
    try:
        check_writable_file(text)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"cannot write {text!r}: {exc.strerror or exc}") from None
    return text


#: Most values a range argument may expand to (``1..10000000000`` is refused, not built).
MAX_RANGE_VALUES = 10_000


def int_range(text: str) -> list[int]:
    """Parse ``3,5,7`` or ``0..10`` (inclusive) or a mix like ``1..3,9``."""
    values: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if ".." in part:
                lo, hi = (int(x) for x in part.split("..", 1))
                if hi < lo:
                    raise ValueError
                if len(values) + hi - lo + 1 > MAX_RANGE_VALUES:
                    raise argparse.ArgumentTypeError(
                        f"expected at most {MAX_RANGE_VALUES:,} values, got {text!r} "
                        f"({hi - lo + 1:,} in {part!r})"
                    )
                values.extend(range(lo, hi + 1))
            else:
                values.append(int(part))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected integers like '3,5,7' or '0..10', got {text!r}"
            ) from None
    return values


def add_engine_argument(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--engine``: which physics engine simulates (the config's, else PyBullet); the
    choices and the help come from the engine records."""
    from snake_bullet.sim.engines import engine_help, engine_names

    parser.add_argument("--engine", choices=engine_names(), default=default, help=engine_help())


def add_backend_argument(parser: argparse.ArgumentParser) -> None:
    """``--backend``: the primitive memo or continuous physics (``full`` is an alias)."""
    from snake_bullet.backends import BACKEND_ALIASES, BACKENDS

    parser.add_argument(
        "--backend",
        choices=(*BACKENDS, *BACKEND_ALIASES),
        help="cached: exact motion primitives (the default with coulomb friction); "
        "continuous: every step simulated on the chosen engine (the default with native "
        "friction; 'full' is an alias)",
    )


def engine_installed(config: Any) -> Any:
    """``config``, after checking that its engine's library is installed: one line naming
    the extra, before any work.  ``--engine`` is one of the config's overrides, so the
    body is validated once, on the engine that will simulate it."""
    from snake_bullet.sim.engines import require_engine

    require_engine(config.physics.engine)
    return config


def unit_counts(text: str) -> list[int]:
    """A list of N values (``7,9,11`` or ``7..15``), each a :func:`unit_count`."""
    values = int_range(text)
    for value in values:
        unit_count(str(value))
    return values


def step_count(text: str) -> int:
    """Control steps of one rollout: 1 .. ``snake_bullet.propagation.MAX_STEPS``."""
    from snake_bullet.propagation import MAX_STEPS

    return _at_most(text, MAX_STEPS, "steps of one trial")


def config_file(text: str) -> str:
    """``--config``: a training TOML, read by the command (``load_config`` refuses one
    that is missing, truncated or not TOML in one line).  The type marks the argument as
    an input file, so tests/test_entry_points.py feeds it a truncated one."""
    return text


def results_file(text: str) -> str:
    """A sweep's ``results.csv``, read by the command (``read_results`` refuses one that
    is missing, truncated, binary or mistyped in one line); marks an input file as
    :func:`config_file` does."""
    return text


#: The argparse types that name an input file, by the kind of file they read.
INPUT_FILES = {config_file: "config", results_file: "results"}
