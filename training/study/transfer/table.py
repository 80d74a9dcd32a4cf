"""Transfer across N, measured: head policies trained at N, rolled out at N - 2, N + 2, N + 4.

For each source body N (default 7, 9, 11, 13, 15) and seed, one run is trained
natively with the body-scaled goal (the task that is fair across N,
docs/results.md) and one encoding and memory p for every N (default: the paper's
bins and p = 6, the memory that learns at every N of the study sweep; p = N - 1
collapses there for N >= 11, because the table doubles with each p).  The
encoder does not depend on N, so each finished policy indexes the same states on
every body: it is rolled out on its own body and on every other body of the grid
within N - 2..N + 4 by :func:`training.study.transfer.rollout.transfer`, one greedy trial and
``--episodes`` Boltzmann trials at the learner's temperature.  The yardstick is the
native policy of the target body: the run trained at M with the same encoding and
p.  Runs are kept in ``--out`` and reused, so a second call only evaluates (and a
killed one resumes).

    snake-bullet report transfer [--units 7,9,11,13,15] [--past 6] [--encoding paper]
        [--seeds 3] [--out runs/transfer] [--engine reduced]

prints the transfer table of docs/results.md and writes ``OUT/transfer.json``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from snake_bullet.storage import atomic_write_text
from training.learner.config import TrainConfig, load_config
from training.study.axes import apply_axes

OFFSETS = (-2, 2, 4)
DEFAULT_ENGINE = "pybullet"
#: Every run's memory and encoding unless asked otherwise (see the module doc).
PAST, ENCODING = 6, "paper"


def source_config(
    units: int,
    seed: int,
    trials: int,
    past: int = PAST,
    encoding: str = ENCODING,
    engine: str = DEFAULT_ENGINE,
) -> TrainConfig:
    """The native run at ``units``: the body-scaled goal, ``encoding``'s bins, memory ``past``,
    simulated by ``engine``."""
    base = apply_axes(load_config(None), encoding, "body")
    return base.replace(
        **{
            "robot.units": units,
            "encoding.past": past,
            "learning.seed": seed,
            "learning.trials": trials,
            "physics.engine": engine,
        }
    )


def run_name(units: int, seed: int, past: int, encoding: str, engine: str) -> str:
    """A run's folder in ``--out`` (PyBullet runs keep the names they had before engines)."""
    suffix = "" if engine == DEFAULT_ENGINE else f"-{engine}"
    return f"N{units}-p{past}-{encoding}-s{seed}{suffix}"


def ensure_run(config: TrainConfig, out: Path, cache_dir: str | None, jobs: int | None) -> Path:
    """Train ``config`` into ``out`` unless it has finished there; resume a killed run."""
    from training.run import train

    if (out / "summary.json").is_file():
        return out
    train(config, out, resume=(out / "checkpoint.sbc").is_file(), cache_dir=cache_dir, jobs=jobs)
    return out


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def study(
    units: list[int],
    seeds: int,
    trials: int,
    episodes: int,
    out: Path,
    cache_dir: str | None = None,
    jobs: int | None = None,
    past: int = PAST,
    encoding: str = ENCODING,
    engine: str = DEFAULT_ENGINE,
) -> list[dict[str, Any]]:
    """One record per (source N, target M, seed): greedy and stochastic success and steps."""
    from training.study.transfer.rollout import transfer

    runs: dict[tuple[int, int], Path] = {}
    for n in units:
        for seed in range(seeds):
            start = time.perf_counter()
            runs[n, seed] = ensure_run(
                source_config(n, seed, trials, past, encoding, engine),
                out / run_name(n, seed, past, encoding, engine),
                cache_dir,
                jobs,
            )
            print(f"trained N={n} seed={seed} ({time.perf_counter() - start:.0f} s)", flush=True)
    records = []
    for (n, seed), run in runs.items():
        for m in [n, *(n + d for d in OFFSETS)]:
            if m not in units:
                continue
            result = transfer(run, m, episodes, stochastic=True, seed=seed, cache_dir=cache_dir)
            records.append(
                {
                    "trained_units": n,
                    "units": m,
                    "seed": seed,
                    "past": past,
                    "encoding": encoding,
                    "engine": engine,
                    "greedy_success": int(result["greedy"]["outcome"] == "success"),
                    "greedy_steps": result["greedy"]["steps"],
                    "stochastic_success": result["stochastic"]["success_rate"],
                    "stochastic_steps": result["stochastic"]["steps_mean_success"],
                }
            )
    atomic_write_text(out / "transfer.json", json.dumps(records, indent=1) + "\n")
    return records


def table(records: list[dict[str, Any]]) -> str:
    """Per (trained N, body M), seed means next to the native policy at M."""
    summaries = _summaries(records)
    native = {r["units"]: r for r in summaries if r["trained_units"] == r["units"]}
    lines = [
        "| trained at N | body M | greedy success | greedy steps (successes) | "
        "Boltzmann success | Boltzmann steps (successes) | native at M: greedy / Boltzmann |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in summaries:
        home = native.get(row["units"])
        yardstick = (
            f"{home['greedy_success']:.0%} / {home['stochastic_success']:.1%}" if home else "—"
        )
        lines.append(
            f"| {row['trained_units']} | {row['units']} | {row['greedy_success']:.0%} | "
            f"{_fmt(row['greedy_steps'])} | {row['stochastic_success']:.1%} | "
            f"{_fmt(row['stochastic_steps'])} | {yardstick} |"
        )
    return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "—" if value is None else f"{value:.0f}"


def _summaries(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    groups: dict[tuple[int, int], list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["trained_units"], r["units"]), []).append(r)
    rows = []
    for (n, m), group in sorted(groups.items()):
        wins = [r for r in group if r["greedy_success"]]
        steps = [r["stochastic_steps"] for r in group if r["stochastic_steps"] is not None]
        rows.append(
            {
                "trained_units": n,
                "units": m,
                "greedy_success": _mean([r["greedy_success"] for r in group]),
                "greedy_steps": _mean([r["greedy_steps"] for r in wins]),
                "stochastic_success": _mean([r["stochastic_success"] for r in group]),
                "stochastic_steps": _mean(steps),
            }
        )
    return rows
