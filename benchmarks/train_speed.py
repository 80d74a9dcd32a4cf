"""Training speed of the paper config, each figure next to a reference timed in the same run.

    python benchmarks/train_speed.py loop [--trials 20000] [--check-trials 2000] [--repeats 7]
    python benchmarks/train_speed.py process [--reference-tree DIR] [--repeats 3]
    python benchmarks/train_speed.py backends [--trials 20000] [--full-trials 200] [--jobs 2]

``loop``: the learning loop alone on a warm primitive cache (N = 9, p = 8).  The
compiled kernel (training/learner/kernel.py) against the pure-Python inlined loop it
replaced, which is kept below as the reference workload; both must give the same
history and Q-table.  Then the paper-config check: the first ``--check-trials``
trials of the kernel against the readable ReachTask loop on the same cached
primitives, per-trial outcome, steps, return and the Q-table's bytes.  The filled-table
figure runs ``--repeats`` times, each beside its own reference, and gives the median ratio
(the reference alone varies by 20% between runs on a shared machine).

``process``: a whole warm ``snake-bullet train`` of the paper config as a fresh
process (import, numba's on-disk cache, 41 checkpoints, results, figures), and the
same in ``--reference-tree`` (e.g. a checkout of main before the kernel) alternately.

``backends``: cold vs warm cache vs the full PyBullet backend (the primitive cache).

Every mode needs the N = 9 primitives; the first run fills them (about 2 minutes on
2 cores) into ``--cache-dir`` (default: the user cache).
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import subprocess
import sys
import tempfile
import time
from bisect import bisect_right
from collections.abc import Sequence
from typing import Any

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import numpy as np

from training.cli._types import config_file, directory, positive_int, trial_count, worker_count
from training.learner.config import TrainConfig, load_config
from training.learner.encoding import bin_index, goal_observation
from training.learner.task import PENALTY_DIRECTION, PENALTY_JOINT, SUCCESS, TIMEOUT
from training.learner.trainer import Trainer
from training.run import prefill_cache

PAPER = "training/configs/paper.toml"

#: The pure-Python reference rate (issue 20): iterations per second of a bare loop
#: ``for _ in range(n): pass`` at module scope (``_`` a global, as in a script or at the
#: prompt), with this fixed ``n``, timed in the same run beside each kernel figure.
REFERENCE_N = 10_000_000
_BARE = compile("for _ in range(n):\n    pass\n", "<reference>", "exec")


def reference_rate(local: bool = False) -> float:
    """Iterations/s of the bare loop; ``local=True``: the same loop in a function (``_`` a
    fast local), about twice as fast, for information."""
    if local:
        start = time.perf_counter()
        for _ in range(REFERENCE_N):
            pass
        return REFERENCE_N / (time.perf_counter() - start)
    scope = {"n": REFERENCE_N}
    start = time.perf_counter()
    exec(_BARE, scope)
    return REFERENCE_N / (time.perf_counter() - start)


# -- the reference workload: the inlined Python loop the kernel replaced --------------------------
def inlined_reference(trainer: Trainer, count: int) -> None:
    """The trainer's hot loop before the kernel, verbatim but for its inputs (plain Python
    floats and ints; the memo read from the cached backend).  Dense tables only."""
    cfg, task, enc = trainer.config, trainer.config.task, trainer.encoder
    q = trainer.qtable.values
    n_actions = len(task.actions_deg)
    alpha, gamma, temp = cfg.learning.alpha, cfg.learning.gamma, cfg.learning.temperature
    x0, y0, yaw0 = task.start_pose
    gx, gy = task.goal
    goal_r, dir_lim, max_steps = task.goal_radius, task.direction_limit_deg, task.max_steps
    r_goal, r_dir, r_joint = task.reward_goal, task.penalty_direction, task.penalty_joint
    d_edges, r_edges, a_edges = enc.distance_edges, enc.direction_edges, enc.angle_edges
    d_last, r_last = len(d_edges) - 1, len(r_edges) - 1
    _, n_dir, n_ang, n_hist = enc.shape
    offsets, past, wrap = enc.history.offsets, enc.config.past, n_actions**enc.config.past
    graph = trainer.graph
    successors, nxt, states, root = graph.successors, graph.next, graph.states, graph.root
    transition = trainer.backend.transition
    memo_get = trainer.backend.resolved.get  # type: ignore[attr-defined]
    cos, sin, atan2, hypot, exp, degrees = (
        math.cos,
        math.sin,
        math.atan2,
        math.hypot,
        math.exp,
        math.degrees,
    )
    angle_codes: list[int] = []
    d_lo, d_hi, r_lo, r_hi = d_edges[0], d_edges[d_last], r_edges[0], r_edges[r_last]
    stride_d, stride_r = n_dir * n_ang * n_hist, n_ang * n_hist
    s_start = enc.index(*goal_observation(x0, y0, yaw0, task.goal), states[root].angles[0], 0)
    draws, di = trainer._draws.tolist(), trainer._draw_index
    hist = trainer.history
    out_o, out_s, out_r = hist.outcome.append, hist.steps.append, hist.returns.append
    for _ in range(count):
        x, y, yaw, node, hl, hv = x0, y0, yaw0, root, 0, 0
        s, code = s_start, 0
        ret, outcome, steps = 0.0, TIMEOUT, 0
        while steps < max_steps:
            steps += 1
            if di >= len(draws):
                draws = trainer.rng.random(1 << 16).tolist()
                di = 0
            u = draws[di]
            di += 1
            base = s * n_actions
            z = (q[base + 1] - q[base]) / temp
            p0 = 1.0 / (1.0 + exp(z)) if z < 700.0 else 0.0
            a = 0 if u < p0 else 1
            succ_row = nxt[node]
            if succ_row is None:
                succ_row = successors(node)
            succ = succ_row[a]
            if succ < 0:
                r, outcome, target = r_joint, PENALTY_JOINT, r_joint
            else:
                delta = memo_get(node * n_actions + a)
                if delta is None:
                    delta = transition(node, a)
                dx, dy, dth = delta
                c, sn = cos(yaw), sin(yaw)
                x, y, yaw = x + c * dx - sn * dy, y + sn * dx + c * dy, yaw + dth
                node = succ
                if hl < past:
                    hl, hv = hl + 1, hv * n_actions + a
                else:
                    hv = (hv * n_actions + a) % wrap
                code = offsets[hl] + hv
                dxg, dyg = gx - x, gy - y
                dist = hypot(dxg, dyg)
                rel = degrees(atan2(dyg, dxg) - yaw) % 360.0
                if rel > 180.0:
                    rel -= 360.0
                if dist <= goal_r:
                    r, outcome, target = r_goal, SUCCESS, r_goal
                elif rel > dir_lim or rel < -dir_lim:
                    r, outcome, target = r_dir, PENALTY_DIRECTION, r_dir
                else:
                    if dist < d_lo or dist > d_hi:
                        db = d_last
                    else:
                        db = bisect_right(d_edges, dist) - 1
                        if db == d_last:
                            db -= 1
                    if not rel >= r_lo or rel > r_hi:
                        rb = r_last
                    else:
                        rb = bisect_right(r_edges, rel) - 1
                        if rb == r_last:
                            rb -= 1
                    while len(angle_codes) <= node:
                        angle_codes.append(
                            bin_index(a_edges, states[len(angle_codes)].angles[0]) * n_hist
                        )
                    s2 = db * stride_d + rb * stride_r + angle_codes[node] + code
                    b2 = s2 * n_actions
                    best = q[b2]
                    for k in range(1, n_actions):
                        if q[b2 + k] > best:
                            best = q[b2 + k]
                    r, target = 0.0, gamma * best
            i = base + a
            q[i] += alpha * (target - q[i])
            ret += r
            if outcome != TIMEOUT:
                break
            s = s2
        out_o(outcome)
        out_s(steps)
        out_r(ret)
    trainer._draws, trainer._draw_index = np.array(draws), di


class _Readable:
    """A backend seen as not pure, so the trainer runs the readable ReachTask loop on it."""

    pure = False

    def __init__(self, inner: Any) -> None:
        self.inner, self.name = inner, inner.name

    def begin_trial(self) -> None:
        self.inner.begin_trial()

    def transition(self, node: int, action: int) -> tuple[float, float, float]:
        return self.inner.transition(node, action)

    def close(self) -> None:
        self.inner.close()


def _digest(trainer: Trainer) -> str:
    h = trainer.history.to_arrays()
    q = trainer.qtable.to_arrays()
    blob = b"".join(h[k].tobytes() for k in sorted(h)) + b"".join(q[k].tobytes() for k in sorted(q))
    return hashlib.sha256(blob).hexdigest()[:16]


def _warm(config: TrainConfig, cache_dir: str | None, jobs: int) -> None:
    with Trainer(config, cache_dir=cache_dir) as trainer:
        filled = prefill_cache(trainer, jobs)
    if filled:
        print(f"(filled {filled} primitives first)")


def _timed(config: TrainConfig, cache_dir: str | None, run: Any) -> tuple[Trainer, float]:
    trainer = Trainer(config, cache_dir=cache_dir)
    start = time.perf_counter()
    run(trainer)
    elapsed = time.perf_counter() - start
    trainer.close()
    return trainer, elapsed


def loop_mode(args: argparse.Namespace) -> None:
    config = load_config(args.config, **{"learning.trials": args.trials})
    _warm(config, args.cache_dir, args.jobs)
    Trainer(config, cache_dir=args.cache_dir).run_trials(1)  # numba's cache loaded once
    rows = []
    for label, run in (
        ("inlined Python loop (reference)", lambda t: inlined_reference(t, args.trials)),
        ("compiled kernel", lambda t: t.run_trials(args.trials)),
        ("inlined Python loop (reference)", lambda t: inlined_reference(t, args.trials)),
        ("compiled kernel", lambda t: t.run_trials(args.trials)),
    ):
        bare = reference_rate()
        trainer, elapsed = _timed(config, args.cache_dir, run)
        loop = trainer._loop
        stops = f"{loop.stops:,} ({loop.replays} replays)" if loop is not None else "0"
        rows.append((label, elapsed, sum(trainer.history.steps), _digest(trainer), bare, stops))
    steps = rows[0][2]
    ref = min(r[1] for r in rows if r[0].startswith("inlined"))
    print(
        f"paper config: N={config.robot.units}, p={config.encoding.past}, {args.trials} "
        f"trials, {steps:,} agent steps, warm primitive cache; load average "
        f"{os.getloadavg()[0]:.1f}"
    )
    print(
        "| loop | wall time | agent steps/s | vs inlined loop | bare-loop reference, "
        "timed just before | vs reference | returns to Python | history+Q digest |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, elapsed, n, digest, bare, stops in rows:
        rate, ratio = n / elapsed, ref / elapsed
        print(
            f"| {label} | {elapsed:.2f} s | {rate:,.0f} | {ratio:.1f}x | {bare:,.0f}/s "
            f"| {rate / bare:.3f} | {stops} | {digest} |"
        )
    same = len({r[3] for r in rows}) == 1
    print(f"identical histories and Q-tables: {same}")
    with Trainer(config, cache_dir=args.cache_dir) as trainer:  # the kernel alone
        trainer.run_trials(args.trials)
        ratios = []
        for _ in range(args.repeats):  # filled tables: the next trials, each beside the reference
            bare = reference_rate()
            loop = trainer._loop
            assert loop is not None
            before, stops0, replays0 = sum(trainer.history.steps), loop.stops, loop.replays
            start = time.perf_counter()
            trainer.run_trials(args.trials)
            elapsed = time.perf_counter() - start
            more = sum(trainer.history.steps) - before
            ratios.append(more / elapsed / bare)
            print(
                f"kernel, {args.trials} more trials on filled tables: {more:,} steps in "
                f"{elapsed:.2f} s, {more / elapsed:,.0f} steps/s ({loop.stops - stops0} returns "
                f"to Python, {loop.replays - replays0} fast-pose replays); reference "
                f"{bare:,.0f}/s, ratio {ratios[-1]:.3f} (the same loop in a function: "
                f"{reference_rate(local=True):,.0f}/s); load {os.getloadavg()[0]:.1f}"
            )
        ratios.sort()
        print(
            f"filled tables, {len(ratios)} runs: ratio median {ratios[len(ratios) // 2]:.3f}, "
            f"range {ratios[0]:.3f}-{ratios[-1]:.3f}"
        )

    # The paper-config check against the readable loop (ReachTask on the same primitives).
    n = args.check_trials
    compiled = Trainer(config, cache_dir=args.cache_dir)
    compiled.run_trials(n)
    readable_cfg = Trainer(config, cache_dir=args.cache_dir)
    readable = Trainer(config, backend=_Readable(readable_cfg.backend))
    readable.graph = readable_cfg.graph  # the backend's graph
    start = time.perf_counter()
    readable.run_trials(n)
    readable_s = time.perf_counter() - start
    h1, h2 = compiled.history, readable.history
    q1, q2 = compiled.qtable.to_arrays(), readable.qtable.to_arrays()
    equal = (
        h1.outcome == h2.outcome
        and h1.steps == h2.steps
        and h1.returns == h2.returns
        and q1.keys() == q2.keys()
        and all(q1[k].tobytes() == q2[k].tobytes() for k in q1)
    )
    print(
        f"kernel vs readable ReachTask loop, first {n} trials ({sum(h2.steps):,} steps; "
        f"readable {sum(h2.steps) / readable_s:,.0f} steps/s): "
        + ("identical outcome, steps, return and Q-table bytes" if equal else "DIFFERENT")
    )
    if not (same and equal):
        sys.exit(1)


def process_mode(args: argparse.Namespace) -> None:
    config = load_config(args.config)
    _warm(config, args.cache_dir, args.jobs)
    trees = [("this tree", os.getcwd())]
    if args.reference_tree:
        trees.append(("reference tree", os.path.abspath(args.reference_tree)))
    times: dict[str, list[float]] = {label: [] for label, _ in trees}
    cache = ["--cache-dir", args.cache_dir] if args.cache_dir else []
    for _ in range(args.repeats):
        for label, tree in trees:
            with tempfile.TemporaryDirectory(prefix="sb-bench-") as out:
                env = {**os.environ, "PYTHONPATH": tree}
                cli = "training.cli" if os.path.isdir(os.path.join(tree, "training", "cli")) else (
                    "snake_bullet.cli"
                )  # fmt: skip
                command = [sys.executable, "-m", cli, "train", "--config", args.config]
                start = time.perf_counter()
                subprocess.run(
                    [*command, "--out", os.path.join(out, "run"), *cache],
                    cwd=tree,
                    env=env,
                    check=True,
                    capture_output=True,
                )
                times[label].append(time.perf_counter() - start)
    print(f"warm `snake-bullet train --config {args.config}`, whole process, {args.repeats} runs")
    print("| tree | wall times | best | vs reference |")
    print("|---|---|---|---|")
    ref = min(times[trees[-1][0]])
    for label, values in times.items():
        shown = ", ".join(f"{v:.1f} s" for v in values)
        print(f"| {label} | {shown} | {min(values):.1f} s | {min(values) / ref:.2f} |")


def backends_mode(args: argparse.Namespace) -> None:
    config = load_config(args.config, **{"learning.trials": args.trials})
    with tempfile.TemporaryDirectory(prefix="sb-bench-") as cache_dir:
        start = time.perf_counter()
        with Trainer(config, cache_dir=cache_dir) as cold:
            filled = prefill_cache(cold, args.jobs)
            fill_s = time.perf_counter() - start
            cold.learn()
        cold_s = time.perf_counter() - start
        steps = sum(cold.history.steps)
        start = time.perf_counter()
        with Trainer(config, cache_dir=cache_dir) as warm:
            warm.learn()
        warm_s = time.perf_counter() - start
        assert warm.history == cold.history, "warm and cold runs must be identical"
    with Trainer(config.replace(backend="continuous")) as full:
        start = time.perf_counter()
        full.learn(trials=args.full_trials)
        full_s = time.perf_counter() - start
    full_steps = sum(full.history.steps)
    full_rate = full_steps / full_s
    extrapolated = steps / full_rate
    print(
        f"paper config: N={config.robot.units}, p={config.encoding.past}, "
        f"{args.trials} trials, {steps:,} agent steps; {args.jobs} jobs"
    )
    print("| backend | wall time | agent steps/s | vs full |")
    print("|---|---|---|---|")
    print(
        f"| cached, cold ({filled} primitives filled in {fill_s:.1f} s) | {cold_s:.1f} s | "
        f"{steps / cold_s:,.0f} | {extrapolated / cold_s:,.0f}x |"
    )
    print(
        f"| cached, warm | {warm_s:.1f} s | {steps / warm_s:,.0f} | {extrapolated / warm_s:,.0f}x |"
    )
    print(
        f"| full ({args.full_trials} trials, {full_steps} steps in {full_s:.1f} s) | "
        f"{extrapolated / 3600:.1f} h (extrapolated) | {full_rate:,.1f} | 1x |"
    )
    pairs = list(zip(full.history.outcome, full.history.steps, strict=True))
    head = list(zip(cold.history.outcome, cold.history.steps, strict=False))[: len(pairs)]
    mismatch = next((i for i, (a, b) in enumerate(zip(pairs, head, strict=True)) if a != b), None)
    verdict = (
        "identical outcomes and step counts"
        if mismatch is None
        else f"first difference at trial {mismatch + 1}: full {pairs[mismatch]}, "
        f"cached {head[mismatch]}"
    )
    print(f"full vs cached on the first {len(pairs)} trials: {verdict}")


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("mode", choices=("loop", "process", "backends"))
    parser.add_argument("--config", type=config_file, default=PAPER)
    parser.add_argument("--trials", type=trial_count, default=20000)
    parser.add_argument("--check-trials", type=trial_count, default=2000)
    parser.add_argument("--full-trials", type=trial_count, default=200)
    parser.add_argument("--jobs", type=worker_count, default=os.cpu_count() or 1)
    parser.add_argument("--cache-dir", type=directory, default=None)
    parser.add_argument("--reference-tree", type=directory, default=None)
    parser.add_argument("--repeats", type=positive_int, default=3)
    return parser


def _body(args: argparse.Namespace) -> int | None:
    {"loop": loop_mode, "process": process_mode, "backends": backends_mode}[args.mode](args)


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


if __name__ == "__main__":
    sys.exit(main())
