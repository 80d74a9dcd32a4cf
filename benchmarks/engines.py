"""Engines against converged physics and against each other, on the same primitives.

    nice -n 19 python benchmarks/engines.py --units 9,15 --pairs 200 --out runs/engines
    nice -n 19 python benchmarks/engines.py --units 21 --pairs 200 --reference mujoco-3840
    python benchmarks/engines.py --report runs/engines          # the tables, from the JSON

For each N it draws ``--pairs`` distinct (shape, target) pairs along random propagation
walks from straight (seeded), simulates every pair with every engine at 240 and 960 Hz
(one process, one core), and reports each against the named reference and every engine
against every other: median, p95 and max of the relative displacement error and of the
heading error.  Results go to ``OUT/N<units>.json`` as they finish (one file per
engine and rate), so an interrupted run resumes, and the slow PyBullet reference is
computed once.

References:
- ``pybullet-converged``: PyBullet at 960 Hz with 1000 solver iterations, where its servo
  tracks the commanded path exactly (docs/physics.md#agreement-with-converged-physics);
  1.5 s per primitive at N = 9, 3.3 s at N = 15.
- ``mujoco-3840`` / ``reduced-3840``: an engine at 3840 Hz, for N too long for PyBullet.

``--speed`` adds the table of ms per primitive per engine for N = 5..31, each next to a
same-run reference (5 PyBullet default N = 9 primitives).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from snake_bullet.cache.primitive import simulate_primitive
from snake_bullet.fidelity import random_in_limit_actions
from snake_bullet.poses import wrap_angle
from snake_bullet.propagation import ShapeGraph
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import make_world, require_engine
from snake_bullet.storage import atomic_write_text
from training.cli._types import positive_int, unit_counts

ACTIONS, LIMIT, COAST = (-5, 5), 25, 0.1
#: Each run's physics, by name: an engine at a rate, and PyBullet's converged reference.
RUNS: dict[str, PhysicsConfig] = {
    "pybullet-240": PhysicsConfig(),
    "pybullet-converged": PhysicsConfig(
        hz=960.0, solver_iterations=1000, solver_iterations_per_unit=0
    ),
    "mujoco-240": PhysicsConfig(engine="mujoco"),
    "mujoco-960": PhysicsConfig(engine="mujoco", hz=960.0),
    "mujoco-3840": PhysicsConfig(engine="mujoco", hz=3840.0),
    "reduced-240": PhysicsConfig(engine="reduced"),
    "reduced-960": PhysicsConfig(engine="reduced", hz=960.0),
    "reduced-3840": PhysicsConfig(engine="reduced", hz=3840.0),
}
#: What runs at each N by default: PyBullet is left out past N = 15 (hours per 200 pairs).
DEFAULT_RUNS = ("pybullet-240", "mujoco-240", "mujoco-960", "reduced-240", "reduced-960")


def walk_pairs(units: int, count: int, seed: int = 0) -> list[tuple[tuple[int, ...], ...]]:
    """Distinct (shape, target) pairs met along seeded random legal walks from straight."""
    rng = np.random.default_rng(seed)
    pairs: list[tuple[tuple[int, ...], ...]] = []
    seen: set[tuple[tuple[int, ...], ...]] = set()
    while len(pairs) < count:
        graph = ShapeGraph((0,) * units, ACTIONS, LIMIT)
        node = graph.root
        for action in random_in_limit_actions(graph, 40, rng):
            succ = graph.successors(node)[action]
            pair = (graph.states[node].angles, graph.states[succ].angles)
            if pair not in seen:
                seen.add(pair)
                pairs.append(pair)
            node = succ
            if len(pairs) == count:
                break
    return pairs


def simulate_all(units: int, physics: PhysicsConfig, pairs: list[Any]) -> tuple[list[Any], float]:
    """Every pair's primitive from one world of ``physics``'s engine; ms per primitive."""
    with make_world(Body(units=units, physics=physics)) as world:
        simulate_primitive(world, *pairs[0], COAST)  # compile / warm up once
        start = time.process_time()
        values = [simulate_primitive(world, s, t, COAST) for s, t in pairs]
        ms = (time.process_time() - start) * 1000 / len(pairs)
    return [list(v) for v in values], ms


def errors(values: list[Any], reference: list[Any]) -> dict[str, list[float]]:
    def stats(xs: list[float]) -> list[float]:
        xs = sorted(xs)
        return [statistics.median(xs), xs[min(len(xs) - 1, math.ceil(0.95 * len(xs)) - 1)], xs[-1]]

    disp = [
        math.hypot(v[0] - r[0], v[1] - r[1]) / math.hypot(r[0], r[1])
        for v, r in zip(values, reference, strict=True)
    ]
    yaw = [
        abs(math.degrees(wrap_angle(v[2] - r[2]))) for v, r in zip(values, reference, strict=True)
    ]
    return {"displacement": stats(disp), "yaw_deg": stats(yaw)}


def run(units: int, names: list[str], count: int, out: Path) -> dict[str, Any]:
    """Simulate what ``OUT/N<units>.json`` lacks; returns the whole record."""
    path = out / f"N{units}.json"
    record = json.loads(path.read_text()) if path.is_file() else {}
    pairs = walk_pairs(units, count)
    if record.get("pairs") != [list(map(list, p)) for p in pairs]:
        record = {"units": units, "pairs": [list(map(list, p)) for p in pairs], "runs": {}}
    for name in names:
        if name in record["runs"]:
            continue
        physics = RUNS[name]
        require_engine(physics.engine)
        load = os.getloadavg()[0]
        values, ms = simulate_all(units, physics, pairs)
        record["runs"][name] = {"values": values, "ms": ms, "load": load}
        print(f"N={units} {name}: {ms:.3g} ms per primitive (load {load:.2f})", flush=True)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(record))
    return record


def report(record: dict[str, Any], reference: str) -> str:
    runs = record["runs"]
    lines = [
        f"### N = {record['units']}: {len(record['pairs'])} pairs, reference {reference}",
        "",
        "| engine | ms / primitive | relative displacement error: median | p95 | max "
        "| yaw error °: median | p95 | max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ref = runs[reference]["values"]
    for name, data in runs.items():
        if name == reference:
            lines.append(f"| {name} (reference) | {data['ms']:.3g} | | | | | | |")
            continue
        e = errors(data["values"], ref)
        d, y = e["displacement"], e["yaw_deg"]
        lines.append(
            f"| {name} | {data['ms']:.3g} | {d[0]:.1e} | {d[1]:.1e} | {d[2]:.1e} | "
            f"{y[0]:.1e} | {y[1]:.1e} | {y[2]:.1e} |"
        )
    names = list(runs)
    lines += ["", "Every engine against every other (displacement median / max):", ""]
    lines.append("| | " + " | ".join(names) + " |")
    lines.append("|---|" + "---|" * len(names))
    for a in names:
        cells = []
        for b in names:
            if a == b:
                cells.append("–")
            else:
                d = errors(runs[a]["values"], runs[b]["values"])["displacement"]
                cells.append(f"{d[0]:.1e} / {d[2]:.1e}")
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def speed(units_list: list[int], engines: list[str], count: int = 10) -> str:
    """ms per primitive per engine and N at 240 Hz, each row beside a same-run reference."""
    ref_pairs = walk_pairs(9, 5, seed=1)
    lines = [
        "| N | "
        + " | ".join(f"{e} ms" for e in engines)
        + " | ref ms | "
        + " | ".join(f"{e} / ref" for e in engines)
        + " | load |",
        "|---|" + "---|" * (2 * len(engines) + 2),
    ]
    for n in units_list:
        _, ref = simulate_all(9, PhysicsConfig(), ref_pairs)
        pairs = walk_pairs(n, count, seed=2)
        cells = []
        for engine in engines:
            physics = dataclasses.replace(PhysicsConfig(), engine=engine)
            cells.append(simulate_all(n, physics, pairs)[1])
        lines.append(
            f"| {n} | "
            + " | ".join(f"{c:.3g}" for c in cells)
            + f" | {ref:.3g} | "
            + " | ".join(f"{c / ref:.4f}" for c in cells)
            + f" | {os.getloadavg()[0]:.2f} |"
        )
        print(lines[-1], flush=True)
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument(
        "--units", type=_cli.text_of(unit_counts), default="9,15", help="comma-separated N"
    )
    parser.add_argument("--pairs", type=positive_int, default=200)
    parser.add_argument(
        "--runs",
        type=_cli.text_of(_cli.name_list(sorted(RUNS), "runs")),
        default=",".join(DEFAULT_RUNS) + ",pybullet-converged",
    )
    parser.add_argument("--reference", default="pybullet-converged", choices=sorted(RUNS))
    parser.add_argument("--out", type=Path, default=Path("runs/engines"))
    parser.add_argument("--report", type=Path, help="only print the tables of this folder")
    parser.add_argument("--speed", action="store_true", help="the speed table for N = 5..31")
    parser.add_argument(
        "--speed-engines", type=_cli.text_of(_cli.engine_list), default="pybullet,mujoco,reduced"
    )
    return parser


def _body(args: argparse.Namespace) -> int | None:
    if args.speed:
        units = [5, 9, 13, 15, 17, 21, 25, 31]
        print(speed(units, args.speed_engines.split(",")))
        return 0
    folder = args.report or args.out
    for n in (int(u) for u in args.units.split(",")):
        if args.report:
            record = json.loads((folder / f"N{n}.json").read_text())
        else:
            names = [r for r in args.runs.split(",") if r]
            if args.reference not in names:
                names.append(args.reference)
            record = run(n, names, args.pairs, folder)
        print(report(record, args.reference))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
