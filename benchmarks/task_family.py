"""The task-family study: Forward speeds and Waypoints reached, learner against baselines.

    nice -n 10 python benchmarks/task_family.py --out runs/task_family --figures docs/figures

(docs/results.md#the-task-family-forward-and-waypoints gives the two parallel
``--parts`` commands it was run as, and their wall time.)

Everything runs on cached primitives of ``--engine`` (default: the reduced engine, the
exact planar model), the paper's learner (α = 0.5, γ = 0.9, T = 1, p = 8):

- ``forward``: at each N of ``--units``, ``--seeds`` learner runs of ``--forward-trials``
  trials (greedy speed and the mean of the last 10% of trials, body lengths per step);
  the random policy (``--random-trials`` trials per seed); the designed gait's grid
  (``--amplitudes`` × ``--gains``, steer gain 0 is "no goal"); and the fastest zero-mean
  periodic head pattern up to ``--pattern-period`` (the upper reference).
- ``waypoints``: N = 9, ``--waypoint-seeds`` runs of ``--waypoint-trials`` trials on the
  fixed square and on random sequences; each greedy table is evaluated on both
  (``--eval-episodes`` random sequences from a seed of its own; the square is one).

Each run writes ``OUT/runs/NAME.json``; a run whose file exists is skipped (resumable).
The per-seed rows go to ``OUT/forward.csv``, ``OUT/gait_grid.csv``, ``OUT/patterns.csv``,
``OUT/waypoints.csv``; the tables are printed as markdown and the figures drawn into
``--figures``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import _cli  # benchmarks/_cli.py: the one argparse and error shell

from training.cli._types import (
    add_engine_argument,
    finite_float,
    int_range,
    positive_int,
    seed_count,
    trial_count,
    unit_counts,
    writable_directory,
)

PARTS = ("forward", "waypoints")
#: The seed of the random sequences every waypoint policy is evaluated on.
EVAL_SEED = 12345
#: The study's memory p (the paper's).
PAST = 8


def float_list(text: str) -> list[float]:
    """``--gains 0,0.2``: finite numbers."""
    return [finite_float(part) for part in text.split(",")]


def build_parser() -> argparse.ArgumentParser:
    p = _cli.parser(__doc__, __file__)
    p.add_argument("--out", type=writable_directory, required=True, help="output folder")
    p.add_argument("--parts", type=_cli.name_list(PARTS, "parts"), default=list(PARTS))
    p.add_argument("--units", type=unit_counts, default=[5, 9, 15], help="Forward's N")
    p.add_argument("--seeds", type=seed_count, default=5, help="Forward learner seeds")
    p.add_argument("--forward-trials", type=trial_count, default=2000)
    p.add_argument("--random-trials", type=trial_count, default=100)
    p.add_argument("--amplitudes", type=int_range, default=[5, 10, 15, 20, 25])
    p.add_argument("--gains", type=float_list, default=[0.0, 0.2, 0.4])
    p.add_argument("--pattern-period", type=positive_int, default=10)
    p.add_argument("--waypoint-seeds", type=seed_count, default=3)
    p.add_argument("--waypoint-trials", type=trial_count, default=8000)
    p.add_argument("--eval-episodes", type=trial_count, default=20)
    add_engine_argument(p, default="reduced")
    p.add_argument("--cache-dir", type=writable_directory, help="default OUT/cache")
    p.add_argument("--figures", type=writable_directory, help="figure folder (default: none)")
    return p


def _config(name: str, **overrides: Any) -> Any:
    from training.learner.config import load_config

    path = Path(__file__).resolve().parents[1] / "training" / "configs" / f"{name}.toml"
    return load_config(str(path), **{"encoding.past": PAST, **overrides})


def _cached(path: Path, compute: Any) -> dict[str, Any]:
    """The run's result file, computed and written once (resumable)."""
    if path.is_file():
        return dict(json.loads(path.read_text(encoding="utf-8")))
    start = time.perf_counter()
    result = dict(compute())
    result["wall_s"] = round(time.perf_counter() - start, 2)
    from snake_bullet.storage import atomic_write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(result) + "\n")
    print(f"  {path.name}: {result['wall_s']} s", file=sys.stderr, flush=True)
    return result


def forward_runs(args: argparse.Namespace, runs: Path, cache: str) -> dict[str, list[Any]]:
    from training.learner.trainer import Trainer
    from training.learners.random_policy import RandomLearner
    from training.study.baselines.gait import periodic_gait_speeds
    from training.study.tasks.family import (
        body_length,
        forward_tail,
        forward_trial,
        gait_grid,
    )

    rows: dict[str, list[Any]] = {"forward": [], "gait_grid": [], "patterns": []}
    for n in args.units:
        base = dict(**{"robot.units": n, "physics.engine": args.engine})
        for seed in range(args.seeds):
            config = _config(
                "forward", **base, **{"learning.trials": args.forward_trials, "learning.seed": seed}
            )

            def learn(config: Any = config) -> dict[str, Any]:
                with Trainer(config, cache_dir=cache, progress=False) as trainer:
                    trainer.learn()
                    trial = forward_trial(config, trainer.parts, trainer.qtable.greedy)
                    return {**trial, "tail_bl_per_step": forward_tail(trainer.history, config)}

            r = _cached(runs / f"forward-N{n}-paper-s{seed}.json", learn)
            rows["forward"].append(
                {
                    "N": n,
                    "policy": "paper",
                    "seed": seed,
                    "trials": args.forward_trials,
                    "greedy_bl_per_step": r["speed_bl_per_step"],
                    "greedy_outcome": r["outcome"],
                    "greedy_steps": r["steps"],
                    "tail_bl_per_step": r["tail_bl_per_step"],
                    "wall_s": r["wall_s"],
                }
            )

            rconfig = _config(
                "forward", **base, **{"learning.trials": args.random_trials, "learning.seed": seed}
            )

            def rand(config: Any = rconfig) -> dict[str, Any]:
                with RandomLearner(config, cache_dir=cache) as learner:
                    learner.fit()
                    return {"mean_bl_per_step": forward_tail(learner.history, config, 1.0)}

            r = _cached(runs / f"forward-N{n}-random-s{seed}.json", rand)
            rows["forward"].append(
                {
                    "N": n,
                    "policy": "random",
                    "seed": seed,
                    "trials": args.random_trials,
                    "greedy_bl_per_step": "",
                    "greedy_outcome": "",
                    "greedy_steps": "",
                    "tail_bl_per_step": r["mean_bl_per_step"],
                    "wall_s": r["wall_s"],
                }
            )
        config = _config("forward", **base)
        grid = _cached(
            runs / f"forward-N{n}-gait-grid.json",
            lambda config=config: {
                "rows": gait_grid(config, args.amplitudes, args.gains, cache_dir=cache)
            },
        )
        rows["gait_grid"].extend({"N": n, **row} for row in grid["rows"])

        def patterns(config: Any = config) -> dict[str, Any]:
            best = periodic_gait_speeds(config, args.pattern_period, 120, cache, top=1)
            return {
                "rows": [
                    {**row, "bl_per_step": row["speed_m_per_step"] / body_length(config)}
                    for row in best
                ]
            }

        top = _cached(runs / f"forward-N{n}-patterns.json", patterns)
        rows["patterns"].extend(
            {"N": n, "max_period": args.pattern_period, **row} for row in top["rows"]
        )
    return rows


def waypoint_runs(args: argparse.Namespace, runs: Path, cache: str) -> list[dict[str, Any]]:
    from training.learner.trainer import Trainer
    from training.study.tasks.family import steps_per_waypoint, waypoint_episodes, waypoint_tail

    configs = {"square": "waypoints", "random": "waypoints_random"}
    base = {"physics.engine": args.engine, "learning.trials": args.waypoint_trials}
    rows = []
    for trained, name in configs.items():
        for seed in range(args.waypoint_seeds):
            config = _config(name, **base, **{"learning.seed": seed})

            def learn(config: Any = config) -> dict[str, Any]:
                with Trainer(config, cache_dir=cache, progress=False) as trainer:
                    trainer.learn()
                    out: dict[str, Any] = {"tail": waypoint_tail(trainer.history, config)}
                    for evaluated, other in configs.items():
                        episodes = 1 if evaluated == "square" else args.eval_episodes
                        ev = waypoint_episodes(
                            _config(other, **base),
                            trainer.qtable.greedy,
                            episodes,
                            EVAL_SEED,
                            cache_dir=cache,
                            record=True,
                        )
                        out[evaluated] = ev
                    return out

            r = _cached(runs / f"waypoints-{trained}-s{seed}.json", learn)
            for evaluated in configs:
                ev = r[evaluated]
                rows.append(
                    {
                        "trained_on": trained,
                        "seed": seed,
                        "trials": args.waypoint_trials,
                        "evaluated_on": evaluated,
                        "episodes": len(ev),
                        "waypoints": ev[0]["waypoints"],
                        "greedy_reached": sum(e["reached"] for e in ev) / len(ev),
                        "greedy_all_reached": sum(e["outcome"] == "success" for e in ev) / len(ev),
                        "greedy_steps_per_waypoint": steps_per_waypoint(ev),
                        "tail_reached": r["tail"]["reached"] if evaluated == trained else "",
                        "tail_success_rate": (
                            r["tail"]["success_rate"] if evaluated == trained else ""
                        ),
                        "tail_steps_per_waypoint": (
                            r["tail"]["steps_per_waypoint"] if evaluated == trained else ""
                        ),
                        "wall_s": r["wall_s"],
                    }
                )
    return rows


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        return
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()}
            )


def interval(values: Sequence[float]) -> str:
    """mean ± the 95% t half-width (the mean alone for one value)."""
    from scipy import stats

    vals = [v for v in values if not math.isnan(v)]
    if not vals:
        return "n/a"
    mean = sum(vals) / len(vals)
    if len(vals) < 2:
        return f"{mean:.4f}"
    sd = math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1))
    half = float(stats.t.ppf(0.975, len(vals) - 1)) * sd / math.sqrt(len(vals))
    return f"{mean:.4f} ± {half:.4f}"


def forward_tables(rows: dict[str, list[Any]]) -> str:
    lines = [
        "| N | body (m) | learner greedy | learner, last 10% | greedy outcomes | random "
        "| designed gait (best grid point) | fastest periodic pattern |",
        "|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for n in sorted({r["N"] for r in rows["forward"]}):
        paper = [r for r in rows["forward"] if r["N"] == n and r["policy"] == "paper"]
        rand = [r for r in rows["forward"] if r["N"] == n and r["policy"] == "random"]
        grid = [r for r in rows["gait_grid"] if r["N"] == n]
        best = max(grid, key=lambda r: r["speed_bl_per_step"])
        flat = max(
            (r for r in grid if r["steer_gain"] == 0.0),
            key=lambda r: r["speed_bl_per_step"],
            default=best,
        )
        pat = [r for r in rows["patterns"] if r["N"] == n]
        outcomes = ", ".join(sorted({str(r["greedy_outcome"]) for r in paper}))
        lines.append(
            f"| {n} | {(n + 1) * 0.2:.1f} | {interval([r['greedy_bl_per_step'] for r in paper])} "
            f"| {interval([r['tail_bl_per_step'] for r in paper])} | {outcomes} "
            f"| {interval([r['tail_bl_per_step'] for r in rand])} "
            f"| {best['speed_bl_per_step']:.4f} (A = {best['amplitude_deg']}°, gain "
            f"{best['steer_gain']:g}; gain 0: {flat['speed_bl_per_step']:.4f} at "
            f"A = {flat['amplitude_deg']}°) "
            f"| {pat[0]['bl_per_step']:.4f} ({pat[0]['pattern']}) |"
            if pat
            else "| n/a |"
        )
    grid_lines = [
        "",
        "| N | amplitude (°) | period (steps) | "
        + " | ".join(f"gain {g:g}" for g in sorted({r["steer_gain"] for r in rows["gait_grid"]}))
        + " |",
    ]
    gains = sorted({r["steer_gain"] for r in rows["gait_grid"]})
    grid_lines.append("|---:|---:|---:|" + "---:|" * len(gains))
    for n in sorted({r["N"] for r in rows["gait_grid"]}):
        for a in sorted({r["amplitude_deg"] for r in rows["gait_grid"]}):
            cells = {
                r["steer_gain"]: r
                for r in rows["gait_grid"]
                if r["N"] == n and r["amplitude_deg"] == a
            }
            period = next(iter(cells.values()))["period_steps"]
            grid_lines.append(
                f"| {n} | {a} | {period} | "
                + " | ".join(
                    f"{cells[g]['speed_bl_per_step']:.4f}"
                    + ("" if cells[g]["outcome"] == "timeout" else f" ({cells[g]['outcome']})")
                    for g in gains
                )
                + " |"
            )
    return "\n".join(lines + grid_lines)


def waypoint_tables(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| trained on | evaluated on | greedy: waypoints reached / episode | greedy: all "
        "reached | greedy: steps / waypoint | last 10%: reached / trial | last 10%: "
        "success | last 10%: steps / waypoint |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for trained in ("square", "random"):
        for evaluated in ("square", "random"):
            sel = [r for r in rows if r["trained_on"] == trained and r["evaluated_on"] == evaluated]
            if not sel:
                continue
            tail = evaluated == trained
            n_wp, eps = sel[0]["waypoints"], sel[0]["episodes"]
            lines.append(
                f"| {trained} | {evaluated} ({n_wp} waypoints, {eps} episode(s)/seed) "
                f"| {interval([r['greedy_reached'] for r in sel])} "
                f"| {interval([r['greedy_all_reached'] for r in sel])} "
                f"| {interval([r['greedy_steps_per_waypoint'] for r in sel])} "
                + (
                    f"| {interval([r['tail_reached'] for r in sel])} "
                    f"| {interval([r['tail_success_rate'] for r in sel])} "
                    f"| {interval([r['tail_steps_per_waypoint'] for r in sel])} |"
                    if tail
                    else "| – | – | – |"
                )
            )
    return "\n".join(lines)


def draw(args: argparse.Namespace, runs: Path) -> None:
    from training.report import plots

    figures = Path(args.figures)
    if "forward" in args.parts and 9 in args.units:
        # The "goal" disc of the figure marks the direction, 1 m along −x (no goal).
        r = json.loads((runs / "forward-N9-paper-s0.json").read_text(encoding="utf-8"))
        path = figures / "task_family_forward_N9_seed0.png"
        plots.locomotion(
            r,
            (-1.0, 0.0),
            0.05,
            0.2,
            0.5,
            path,
            f"Forward (−x), N=9, seed 0: {r['speed_bl_per_step']:.4f} BL/step",
        )
        print(f"figure: {path}", file=sys.stderr)
    if "waypoints" in args.parts:
        path = figures / "task_family_waypoints_seed0.png"
        waypoint_figure(runs, path)
        print(f"figure: {path}", file=sys.stderr)


def waypoint_figure(runs: Path, path: Path) -> None:
    """Greedy head paths of seed 0's tables: each trained policy on the square and on the
    first random sequence, with the waypoints (discs of the goal radius, 0.5 m)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    from snake_bullet.poses import body_points
    from snake_bullet.storage import atomic_write_bytes

    fig = Figure(figsize=(11, 9), dpi=80)
    axes = fig.subplots(2, 2)
    for i, trained in enumerate(("square", "random")):
        r = json.loads((runs / f"waypoints-{trained}-s0.json").read_text(encoding="utf-8"))
        for j, evaluated in enumerate(("square", "random")):
            ax, ep = axes[i][j], r[evaluated][0]
            for k, (x, y) in enumerate(ep["targets"]):
                ax.add_patch(Circle((x, y), 0.5, color="tab:green", alpha=0.25))
                ax.annotate(str(k + 1), (x, y), ha="center", va="center")
            xs, ys = [p[0] for p in ep["poses"]], [p[1] for p in ep["poses"]]
            ax.plot(xs, ys, "-", color="tab:blue", lw=1, label="head")
            pts = body_points(ep["poses"][-1], ep["shapes"][-1], 0.2)
            ax.plot(
                [p[0] for p in pts],
                [p[1] for p in pts],
                "-o",
                ms=2,
                color="k",
                label="last body shape",
            )
            ax.set_aspect("equal")
            ax.set_title(
                f"trained on {trained}, on {evaluated}: {ep['reached']} of "
                f"{ep['waypoints']} reached, {ep['outcome']} at step {ep['steps']}",
                fontsize=9,
            )
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    runs = out / "runs"
    cache = args.cache_dir or str(out / "cache")
    start = time.perf_counter()
    if "forward" in args.parts:
        rows = forward_runs(args, runs, cache)
        write_csv(out / "forward.csv", rows["forward"])
        write_csv(out / "gait_grid.csv", rows["gait_grid"])
        write_csv(out / "patterns.csv", rows["patterns"])
        print(forward_tables(rows) + "\n")
    if "waypoints" in args.parts:
        wrows = waypoint_runs(args, runs, cache)
        write_csv(out / "waypoints.csv", wrows)
        print(waypoint_tables(wrows) + "\n")
    if args.figures:
        draw(args, runs)
    load = os.getloadavg()
    print(
        f"wall {time.perf_counter() - start:.1f} s; load average {load[0]:.2f} "
        f"{load[1]:.2f} {load[2]:.2f}"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), run, argv)


if __name__ == "__main__":
    raise SystemExit(main())
