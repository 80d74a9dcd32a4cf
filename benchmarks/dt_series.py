"""How far each engine's primitive is from its own dt-limit: a time-step series with a
Richardson estimate of the limit.

One random walk of in-limit head actions from the straight start (seed = N) gives
``--pairs`` consecutive (shape, target) pairs per N.  Every pair is simulated as a cache
primitive (settle, step, coast) at each rate of ``--rates`` (substeps per second), all
other physics at its defaults.  Per pair, the three finest rates give the observed
order ``p = log2(|d(r/4) - d(r/2)| / |d(r/2) - d(r)|)`` of the head's displacement
``d = (dx, dy)``, and the limit ``L = d(r) + (d(r) - d(r/2)) / (2^p - 1)``
(Richardson; ``p`` is clipped to [0.5, 4] and a pair whose differences vanish is its own
limit).  The error of each rate is ``|d - L| / |L|`` (of the path), and the heading's
``|dyaw - L_yaw|`` in degrees.  Tables: median and max over the pairs per engine, N and
rate, the median observed order, and the CPU time per primitive.

This is "dt-converged": the limit of the engine's own formulation as dt -> 0, not
agreement with another engine or with PyBullet's 960 Hz
(docs/physics.md#dt-converged-each-engine-against-its-own-limit-in-dt).

    PYTHONPATH=$PWD python benchmarks/dt_series.py --engines reduced,mujoco --units 9,15,21
    PYTHONPATH=$PWD python benchmarks/dt_series.py --engines pybullet --units 9 --json out.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import numpy as np

from snake_bullet.cache.primitive import DEFAULT_VALIDITY, simulate_primitive
from snake_bullet.fidelity import random_in_limit_actions
from snake_bullet.propagation import ShapeGraph
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import make_world, require_engine
from snake_bullet.storage import atomic_write_text
from training.cli._types import positive_int, unit_counts, writable_file

ACTIONS, LIMIT = (-5, 5), 25
RATES = (240.0, 480.0, 960.0, 1920.0, 3840.0)


def walk_pairs(units: int, count: int) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """``count`` consecutive (shape, target) pairs of one seeded in-limit walk."""
    graph = ShapeGraph((0,) * units, ACTIONS, LIMIT)
    actions = random_in_limit_actions(graph, count, np.random.default_rng(units))
    node, pairs = graph.root, []
    for action in actions:
        succ = graph.successors(node)[action]
        pairs.append((graph.states[node].angles, graph.states[succ].angles))
        node = succ
    return pairs


def simulate(engine: str, units: int, hz: float, pairs: Sequence[Any]) -> tuple[np.ndarray, float]:
    """``(dx, dy, dyaw)`` of every pair at ``hz``, and the CPU ms per primitive."""
    physics = dataclasses.replace(PhysicsConfig(engine=engine), hz=hz)
    coast = DEFAULT_VALIDITY.coast_duration
    with make_world(Body(units=units, physics=physics)) as world:
        simulate_primitive(world, *pairs[0], coast)  # compile / warm up
        start = time.process_time()
        values = [simulate_primitive(world, s, t, coast)[:3] for s, t in pairs]
        ms = (time.process_time() - start) * 1000.0 / len(pairs)
    return np.asarray(values, dtype=np.float64), ms


def richardson(
    fine: np.ndarray, mid: np.ndarray, coarse: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pair limits of the rows (the last axis is the quantity) and observed orders."""
    a = np.linalg.norm(coarse - mid, axis=-1)
    b = np.linalg.norm(mid - fine, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        order = np.clip(np.log2(a / b), 0.5, 4.0)
    order = np.where((a > 0) & (b > 0), order, 1.0)
    limit = fine + (fine - mid) / (2.0**order - 1.0)[:, None]
    return limit, order


def series(engine: str, units: int, pairs: Sequence[Any], rates: Sequence[float]) -> dict[str, Any]:
    runs = {hz: simulate(engine, units, hz, pairs) for hz in rates}
    values = {hz: v for hz, (v, _) in runs.items()}
    fine, mid, coarse = (values[r] for r in sorted(rates)[::-1][:3])
    limit_xy, order = richardson(fine[:, :2], mid[:, :2], coarse[:, :2])
    limit_yaw, _ = richardson(fine[:, 2:], mid[:, 2:], coarse[:, 2:])
    path = np.linalg.norm(limit_xy, axis=1)
    rows = []
    for hz in rates:
        rel = np.linalg.norm(values[hz][:, :2] - limit_xy, axis=1) / path
        yaw = np.degrees(np.abs(values[hz][:, 2] - limit_yaw[:, 0]))
        rows.append(
            {
                "hz": hz,
                "median": float(np.median(rel)),
                "max": float(np.max(rel)),
                "yaw_median_deg": float(np.median(yaw)),
                "yaw_max_deg": float(np.max(yaw)),
                "ms": runs[hz][1],
            }
        )
    return {
        "engine": engine,
        "units": units,
        "pairs": len(pairs),
        "order_median": float(np.median(order)),
        "rows": rows,
    }


def markdown(results: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| engine | N | pairs | hz | median | max | yaw median (°) | yaw max (°) | ms/primitive |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        for row in r["rows"]:
            lines.append(
                f"| {r['engine']} | {r['units']} | {r['pairs']} | {row['hz']:.0f} | "
                f"{row['median']:.2e} | {row['max']:.2e} | {row['yaw_median_deg']:.2e} | "
                f"{row['yaw_max_deg']:.2e} | {row['ms']:.2f} |"
            )
    orders = ", ".join(f"{r['engine']} N={r['units']}: {r['order_median']:.2f}" for r in results)
    return "\n".join(lines) + f"\n\nobserved order (median over pairs): {orders}\n"


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--engines", type=_cli.engine_list, default=["reduced", "mujoco"])
    parser.add_argument("--units", type=unit_counts, default=[9, 15, 21])
    parser.add_argument("--pairs", type=positive_int, default=200)
    parser.add_argument("--json", type=writable_file, default=None, help="also write the rows")
    return parser


def _body(args: argparse.Namespace) -> int:
    for engine in args.engines:
        require_engine(engine)
    load = os.getloadavg()
    started = time.perf_counter()
    results = []
    for engine in args.engines:
        for units in args.units:
            pairs = walk_pairs(units, args.pairs)
            results.append(series(engine, units, pairs, RATES))
            print(f"{engine} N={units}: done", file=sys.stderr)
    text = markdown(results)
    print(text)
    wall = time.perf_counter() - started
    print(
        f"load average before {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {wall:.0f} s wall",
        file=sys.stderr,
    )
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(results, indent=2) + "\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
