"""The goal distance of the compiled loop against CPython's ``math.hypot``, on 10^7 inputs.

    python benchmarks/hypot_check.py [--n 10000000] [--seed 0]

Goal offsets as they occur in training (uniform in ±20 m), then the same count of
mixed inputs (small offsets, magnitudes over the whole exponent range, raw bit
patterns).  Prints how many results differ in any bit from ``math.hypot``: for
the port (``training.learner.hypot.hypot_port`` compiled by numba, what the kernel calls)
and for numba's own ``math.hypot`` (the C library's), the reason for the port.
The CI test (tests/test_kernel.py) runs 2·10^6 of the mixed inputs.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import numpy as np
from numba import njit

from training.cli._types import nonnegative_int, positive_int
from training.learner.kernel import _hypot


@njit(cache=True)
def _port(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = _hypot(a[i], b[i])
    return out


@njit(cache=True)
def _libm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = math.hypot(a[i], b[i])
    return out


def _mixed(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = n // 4
    small = rng.uniform(-1.0, 1.0, (2, q)) * 10.0 ** rng.uniform(-8, 0, (2, q))
    near = rng.uniform(-10.0, 10.0, (2, q))
    wide = np.sign(rng.uniform(-1, 1, (2, q))) * 10.0 ** rng.uniform(-300, 300, (2, q))
    raw = rng.integers(0, 2**63 - 1, (2, n - 3 * q), dtype=np.int64).view(np.float64)
    a, b = np.concatenate([near, small, wide, raw], axis=1)
    return a, b


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--n", type=positive_int, default=10_000_000)
    parser.add_argument("--seed", type=nonnegative_int, default=0)
    return parser


def _body(args: argparse.Namespace) -> int | None:
    rng = np.random.default_rng(args.seed)
    sets = {
        "goal offsets, uniform in ±20 m": (
            rng.uniform(-20, 20, args.n),
            rng.uniform(-20, 20, args.n),
        ),
        "mixed (small, full exponent range, raw bits)": _mixed(args.n, rng),
    }
    print("| inputs | count | port differs | numba math.hypot differs |")
    print("|---|---|---|---|")
    for label, (a, b) in sets.items():
        ref = np.array(list(map(math.hypot, a.tolist(), b.tolist()))).view(np.int64)
        port = int(np.count_nonzero(_port(a, b).view(np.int64) != ref))
        libm = int(np.count_nonzero(_libm(a, b).view(np.int64) != ref))
        print(f"| {label} | {a.size:,} | {port:,} | {libm:,} ({100 * libm / a.size:.2f}%) |")


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
