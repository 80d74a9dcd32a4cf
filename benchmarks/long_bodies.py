"""Any chain length on one machine: cold fills and cold training runs on the reduced engine.

    nice -n 5 python benchmarks/long_bodies.py                 # all parts, ~15 min on 2 cores
    python benchmarks/long_bodies.py --parts fill15,train31    # some of them

Each part runs the real command in this process (``training.cli.main``) against a fresh
cache folder, and prints its wall time next to a reference timed just before it in the
same run (the mean ms of 5 PyBullet default N = 9 primitives), with the load average:

- ``fill15``: ``cache fill --units 15 --engine reduced`` (106,794 mirror couples);
- ``fill17``: ``cache fill --units 17 --engine reduced`` (398,562);
- ``train21``: ``train --units 21 --engine reduced --trials 20000`` from a cold cache;
- ``train31``: ``train --units 31 --engine reduced --trials 20000`` from a cold cache.

The targets (docs/cache.md#long-bodies-on-the-reduced-engine): fill15 <= 2 min, fill17
<= 10 min, train21 <= 20 min on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from snake_bullet.cache.primitive import simulate_primitive
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import make_world
from training.cli import main as cli_main

PARTS = {
    "fill15": ["cache", "fill", "--units", "15", "--engine", "reduced"],
    "fill17": ["cache", "fill", "--units", "17", "--engine", "reduced"],
    "train21": ["train", "--units", "21", "--engine", "reduced", "--trials", "20000"],
    "train31": ["train", "--units", "31", "--engine", "reduced", "--trials", "20000"],
}


def reference_ms() -> float:
    """Mean ms of 5 PyBullet default N = 9 primitives (a straight start's first steps)."""
    pairs = [((0,) * 9, (5,) + (0,) * 8), ((5,) + (0,) * 8, (10, 5) + (0,) * 7)] * 3
    with make_world(Body(units=9, physics=PhysicsConfig())) as world:
        simulate_primitive(world, *pairs[0], 0.1)
        start = time.perf_counter()
        for shape, target in pairs[1:]:
            simulate_primitive(world, shape, target, 0.1)
        return (time.perf_counter() - start) * 1000 / 5


def run_part(name: str, folder: Path) -> dict[str, float | str]:
    ref = reference_ms()
    load = os.getloadavg()[0]
    argv = [*PARTS[name], "--cache-dir", str(folder / "cache")]
    if argv[0] == "train":
        argv += ["--out", str(folder / name)]
    start = time.perf_counter()
    code = cli_main(argv)
    wall = time.perf_counter() - start
    if code != 0:
        raise SystemExit(f"{name}: {' '.join(argv)} exited {code}")
    row: dict[str, float | str] = {"part": name, "wall_s": wall, "ref_ms": ref, "load": load}
    row["wall_per_ref_ms"] = wall * 1000 / ref
    summary = folder / name / "summary.json"
    if summary.is_file():
        data = json.loads(summary.read_text())
        row["success_last10"] = data.get("success_rate_last_10pct", "")
    return row


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument(
        "--parts", type=_cli.text_of(_cli.name_list(tuple(PARTS), "parts")), default=",".join(PARTS)
    )
    return parser


def _body(args: argparse.Namespace) -> int | None:
    print("| part | wall s | ref ms | wall / ref ms | load | success, last 10% |")
    print("|---|---|---|---|---|---|")
    for name in args.parts.split(","):
        with tempfile.TemporaryDirectory() as tmp:
            row = run_part(name, Path(tmp))
        print(
            f"| {row['part']} | {row['wall_s']:.0f} | {row['ref_ms']:.1f} | "
            f"{row['wall_per_ref_ms']:,.0f} | {row['load']:.2f} | "
            f"{row.get('success_last10', '')} |",
            flush=True,
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
