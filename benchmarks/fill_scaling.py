"""Fill costs: the cold paper run then and now, and on-demand filling for N = 5..15.

Every time is printed next to a reference measured in the same run, because this
machine's speed drifts 2-3x and other jobs share its cores: the reference is the
mean time of one primitive over a fixed set of 24 N = 9 pairs, simulated serially
in this process (``ref ms``), measured before and after each part.

Parts (``--parts``, default all):

``cold``
    The paper run (training/configs/paper.toml: N = 9, 20,000 trials) with an empty
    cache, through ``snake-bullet train --jobs J``, timed from outside: once with the
    code of ``--baseline`` (a checkout of the commit before on-demand filling, e.g.
    ``git worktree add --detach /tmp/base 4d30b90``), then with this tree (on demand,
    the default), then with this tree and ``--prefill``.  The histories must match.
``scaling``
    For each ``--units`` N: ms per primitive (16 reachable pairs simulated serially),
    then a cold 20,000-trial paper-like run (the paper config at that N, p = 8) on
    demand with J workers, stopped after ``--budget`` seconds: trials done, pairs
    reached, pairs simulated (reached plus look-ahead) and the reachable count.
    With ``--cache-dir DIR`` the runs fill DIR instead of a temporary folder, so a
    later sweep reuses what they simulated; an N whose cache file is already in DIR
    is refused (the run would not be cold).

Usage::

    python benchmarks/fill_scaling.py --baseline /tmp/base --jobs 2
    python benchmarks/fill_scaling.py --parts scaling --units 5,7,9,11,13 --budget 1200
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import _cli  # noqa: E402  (benchmarks/_cli.py: the one argparse and error shell)

from snake_bullet.cache.primitive import DEFAULT_VALIDITY, simulate_primitive  # noqa: E402
from snake_bullet.propagation import ShapeGraph, reachable_pair_count  # noqa: E402
from snake_bullet.sim.body import Body  # noqa: E402
from snake_bullet.sim.config import PhysicsConfig  # noqa: E402
from training.cli._types import (  # noqa: E402
    nonnegative_int,
    positive_float,
    trial_count,
    unit_counts,
    worker_count,
)
from training.learner.config import load_config  # noqa: E402

#: The coast every primitive is simulated with (part of its validity check).
COAST = DEFAULT_VALIDITY.coast_duration

PAPER = ROOT / "training" / "configs" / "paper.toml"


def sample_pairs(units: int, count: int) -> list:
    """``count`` reachable pairs spread evenly over the sorted list (fixed, no RNG)."""
    config = load_config(PAPER, **{"robot.units": units})
    task = config.task
    graph = ShapeGraph(task.shape(units), task.actions_deg, task.joint_limit_deg)
    pairs, node = [], graph.root
    for i in range(count * 3):  # a fixed, varied action string from the start
        succ = graph.successors(node)
        a = (i // 3 + i) % 2 if succ[(i // 3 + i) % 2] >= 0 else 1 - (i // 3 + i) % 2
        pairs.append((graph.states[node].angles, graph.states[succ[a]].angles))
        node = succ[a]
    pairs = sorted(set(pairs))
    step = max(1, len(pairs) // count)
    return pairs[::step][:count]


def _timed_ms(
    units: int, pairs: list, warm_up: bool, physics: PhysicsConfig | None = None
) -> float:
    """Mean ms of ``simulate_primitive`` over ``pairs``, serially, on one fresh world
    (the paper config's physics unless ``physics`` is given)."""
    from snake_bullet.sim.bullet_world import BulletWorld

    config = load_config(PAPER, **{"robot.units": units})
    world = BulletWorld(units, config.robot.spec, physics or config.physics)
    try:
        if warm_up:
            simulate_primitive(world, *pairs[0], COAST)
        start = time.perf_counter()
        for p in pairs:
            simulate_primitive(world, *p, COAST)
        return (time.perf_counter() - start) / len(pairs) * 1000
    finally:
        world.close()


def ms_per_primitive(units: int, count: int = 16, physics: PhysicsConfig | None = None) -> float:
    return _timed_ms(units, sample_pairs(units, count), warm_up=True, physics=physics)


_REF_PAIRS: list = []


def reference() -> float:
    """ms per primitive over the fixed 24 N = 9 pairs (the yardstick of every time)."""
    global _REF_PAIRS
    if not _REF_PAIRS:
        _REF_PAIRS = sample_pairs(9, 24)
    return _timed_ms(9, _REF_PAIRS, warm_up=False)


def _train(tree: Path, work: Path, label: str, jobs: int, extra: list[str]) -> tuple[float, str]:
    out, cache = work / f"run-{label}", work / f"cache-{label}"
    env = {**os.environ, "PYTHONPATH": str(tree)}
    cmd = [sys.executable, "-m", "training.cli", "train", "--config", str(PAPER), "--out",
           str(out), "--cache-dir", str(cache), "--jobs", str(jobs), *extra]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - start
    digest = hashlib.sha256((out / "history.csv").read_bytes()).hexdigest()[:12]
    return wall, digest


def part_cold(baseline: Path | None, jobs: int) -> None:
    print(f"## cold paper run (N = 9, 20,000 trials, empty cache, --jobs {jobs})")
    print("| code | wall s | ref ms before | ref ms after | wall / ref ms | history |")
    print("|---|---|---|---|---|---|")
    runs = []
    if baseline is not None:
        runs.append(("today (baseline tree), prefill", baseline, []))
    runs.append(("this tree, on demand (default)", ROOT, []))
    runs.append(("this tree, --prefill", ROOT, ["--prefill"]))
    with tempfile.TemporaryDirectory() as tmp:
        digests = set()
        for index, (label, tree, extra) in enumerate(runs):
            before = reference()
            wall, digest = _train(tree, Path(tmp), str(index), jobs, extra)
            after = reference()
            digests.add(digest)
            ref = (before + after) / 2
            ratio = f"{wall / ref * 1000:.0f}"
            cells = [label, f"{wall:.1f}", f"{before:.1f}", f"{after:.1f}", ratio]
            print("| " + " | ".join([*cells, digest]) + " |", flush=True)
        print(f"\nhistories identical: {len(digests) == 1}\n")


def part_scaling(
    units_list: list[int],
    trials: int,
    jobs: int,
    budget: float,
    keep: Path | None = None,
    physics: dict[str, object] | None = None,
) -> None:
    from snake_bullet.cache.memo import cache_file, physics_key
    from training.learner.trainer import Trainer

    print(f"## on-demand scaling ({trials:,}-trial paper-like runs, p = 8, --jobs {jobs}, "
          f"budget {budget:.0f} s per N)")  # fmt: skip
    print("| N | ms / primitive | ref ms | reachable pairs | trials done | pairs reached | "
          "reached / reachable | couples reached | pairs simulated | unused guesses | wall s | "
          "wall / ref ms |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in units_list:
        ref = reference()
        overrides = {f"physics.{k}": v for k, v in (physics or {}).items()}
        config = load_config(PAPER, **{"robot.units": n, "learning.trials": trials, **overrides})
        ms = ms_per_primitive(n, physics=config.physics)
        task = config.task
        total = reachable_pair_count(task.shape(n), task.actions_deg, task.joint_limit_deg)
        with tempfile.TemporaryDirectory() as scratch:
            tmp = str(keep) if keep is not None else scratch
            key = physics_key(Body(config.robot.spec, n, config.physics), DEFAULT_VALIDITY)
            existing = cache_file(Path(tmp), n, key)
            if existing.exists():
                print(f"| {n} | refused: {existing} exists, so the run would not be cold |||||")
                continue
            start = time.perf_counter()
            note = ""
            try:
                with Trainer(config, cache_dir=tmp, jobs=jobs, progress=False) as trainer:
                    while len(trainer.history) < trials:
                        trainer.learn(trials=min(trials, len(trainer.history) + 250))
                        if time.perf_counter() - start > budget:
                            note = " (budget)"
                            break
                    backend = trainer.backend
                    reached = len(backend.resolved)  # type: ignore[attr-defined]
                    couples = len(reached_couples(backend))
                    simulated = backend.primitives_simulated
                    done = len(trainer.history)
            except Exception as exc:  # e.g. the validity guard at this N
                print(f"| {n} | {ms:.1f} | {ref:.1f} | {total:,} | refused: {exc} |||||")
                continue
            wall = time.perf_counter() - start
        print(f"| {n} | {ms:.1f} | {ref:.1f} | {total:,} | {done:,}{note} | {reached:,} | "
              f"{reached / total:.1%} | {couples:,} | {simulated:,} | {simulated - couples:,} | "
              f"{wall:.0f} | {wall / ref * 1000:.0f} |",
              flush=True)  # fmt: skip


def reached_couples(backend: object) -> set:
    """The mirror couples (one simulation each) of the pairs a cached backend reached."""
    from snake_bullet.cache.primitive import canonical_pair

    graph, actions = backend.graph, len(backend.graph.actions)  # type: ignore[attr-defined]
    couples = set()
    for key in backend.resolved:  # type: ignore[attr-defined]
        node, action = divmod(key, actions)
        pair = (graph.states[node].angles, graph.states[graph.successors(node)[action]].angles)
        couples.add(canonical_pair(pair)[0])
    return couples


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument(
        "--parts",
        type=_cli.text_of(_cli.name_list(("cold", "scaling"), "parts")),
        default="cold,scaling",
    )
    parser.add_argument("--baseline", type=Path, help="checkout of the code before on-demand")
    parser.add_argument("--jobs", type=worker_count, default=os.cpu_count() or 1)
    parser.add_argument("--units", type=_cli.text_of(unit_counts), default="5,7,9,11,13,15")
    parser.add_argument("--trials", type=trial_count, default=20_000)
    parser.add_argument("--budget", type=positive_float, default=1800.0)
    parser.add_argument("--cache-dir", type=Path, help="fill (and keep) this cache folder")
    parser.add_argument(
        "--iterations-per-unit",
        type=nonnegative_int,
        help="scaling runs with this physics.solver_iterations_per_unit (default: the default)",
    )
    return parser


def _body(args: argparse.Namespace) -> int | None:
    physics = {}
    if args.iterations_per_unit is not None:
        physics["solver_iterations_per_unit"] = args.iterations_per_unit
    parts = args.parts.split(",")
    print(f"load average at start: {os.getloadavg()}")
    if "cold" in parts:
        part_cold(args.baseline, args.jobs)
    if "scaling" in parts:
        part_scaling([int(u) for u in args.units.split(",")], args.trials, args.jobs, args.budget,
                     args.cache_dir, physics)  # fmt: skip
    print(f"load average at end: {os.getloadavg()}")


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
