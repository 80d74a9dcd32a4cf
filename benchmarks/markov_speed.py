"""Speed of the exact aliasing check at the long bodies (N = 13..15), with a reference.

The vectorised engine (``training.study.markov.check._count_numpy``) is timed on the heaviest
cells of docs/markov_tables.md, the random starts at P = N + 1, next to the Python
reference engine (``_count_python``) on one cell both can do, so the ratio holds
whatever the machine's load.  Before the packed keys, every cell whose key passed
int64 (``11^N * 2^P``, N >= 13 at large P) fell back to the Python engine: N = 13,
P = 14 from random starts took about a minute.  CPU seconds of this process, best of
``--repeats``.  Usage::

    python benchmarks/markov_speed.py [--repeats 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import numpy as np

from training.cli._types import positive_int
from training.study.markov.check import _count_numpy, _count_python, _starts


def _best(run: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.process_time()
        run()
        times.append(time.process_time() - start)
    return min(times)


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--repeats", type=positive_int, default=2)
    return parser


def _body(args: argparse.Namespace) -> int | None:
    ref = _starts(9, "random", np.random.default_rng(0), 64, 25)
    fast = _best(lambda: _count_numpy(ref, 8, 10), args.repeats)
    slow = _best(lambda: _count_python(ref, 8, 10), args.repeats)
    print(
        f"reference N=9 P=8, 64 random starts: numpy {fast:.3f} s, python {slow:.3f} s, "
        f"{slow / fast:.1f}x"
    )
    for units in (13, 14, 15):
        for initial in ("straight", "random"):
            starts = _starts(units, initial, np.random.default_rng(0), 1024, 25)
            seconds = _best(lambda s=starts, n=units: _count_numpy(s, n + 1, 5), args.repeats)
            print(
                f"N={units} P={units + 1} {initial:8s}: {seconds:.2f} s "
                f"({seconds / fast:.0f}x the reference's numpy time)"
            )


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
