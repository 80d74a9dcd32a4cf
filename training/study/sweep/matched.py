"""The budget-matched study's tables: does anything change at p = N − 1 when no cell is
decided by its budget?

Reads a sweep run under ``--budget plateau`` (training/study/sweep/budget.py) and prints
three markdown tables for docs/results.md:

* per (N, p, encoding, goal): success over the last 10% of each cell's trials, trials
  to 90%, the trials the cells ran and how many the cap decided, greedy success and
  steps, visited aliasing, each with its 95% t interval over seeds;
* per (N, encoding, goal): how trials-to-90% scale with p, as the paired factor
  ``t90(p + 1) / t90(p)`` of each seed (geometric mean and 95% interval, on logs),
  for every step of the grid; a Markov threshold would show as a step into p = N − 1
  unlike its neighbours;
* the paired success steps around the threshold (:mod:`training.study.sweep.threshold`).

    snake-bullet report matched runs/matched/study/results.csv [--figures DIR]
    snake-bullet report matched runs/matched/study/results.csv \
        --compare runs/matched/pybullet/results.csv      # the engine check
    snake-bullet report matched runs/matched/study/results.csv \
        --replace runs/matched/n15_cap1m/results.csv     # N = 15, p = 14..15 at a higher cap

The engine check pairs the cells both sweeps ran, seed by seed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from training.report.sweep_results import mean_interval
from training.study.sweep.threshold import effects_markdown

Group = tuple[int, str, str]


def _groups(rows: Iterable[dict[str, Any]]) -> dict[Group, dict[int, list[dict[str, Any]]]]:
    """(N, encoding, goal) -> p -> the cells (one per seed)."""
    out: dict[Group, dict[int, list[dict[str, Any]]]] = {}
    for r in rows:
        key = (r["units"], r.get("encoding") or "", r.get("goal") or "")
        out.setdefault(key, {}).setdefault(r["past"], []).append(r)
    return out


def replace_groups(
    rows: Sequence[dict[str, Any]], newer: Sequence[dict[str, Any]]
) -> list[dict[str, Any]]:
    """``rows`` with every (N, p, encoding, goal) group that ``newer`` has taken from it."""

    def key(r: dict[str, Any]) -> tuple[Any, ...]:
        return (r["units"], r["past"], r.get("encoding") or "", r.get("goal") or "")

    replaced = {key(r) for r in newer}
    return [r for r in rows if key(r) not in replaced] + list(newer)


def _interval(values: Sequence[float], fmt: str, scale: float = 1.0) -> str:
    if not values:
        return "–"
    mean, half = mean_interval([v * scale for v in values])
    return format(mean, fmt) + ("" if half is None else " ± " + format(half, fmt.lstrip("+")))


def cell_table(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| N | p | encoding | goal | seeds | success, last 10% | trials to 90% | reached 90% "
        "| trials run (mean) | capped | greedy reaches goal | greedy steps | aliased visited |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (n, enc, goal), by_p in sorted(_groups(rows).items()):
        for p, cells in sorted(by_p.items()):
            t90 = [c["trial_to_90"] for c in cells if c["trial_to_90"] is not None]
            greedy = [c["greedy_steps"] for c in cells if isinstance(c["greedy_steps"], int)]
            alias = [c["aliasing_rate"] for c in cells if c.get("aliasing_rate") is not None]
            capped = sum(int(c.get("capped") or 0) for c in cells)
            run = np.mean([c.get("trials_run") or c["trials"] for c in cells])
            mark = "*" if p == n - 1 else ""
            lines.append(
                f"| {n} | {p}{mark} | {enc or '–'} | {goal or '–'} | {len(cells)} | "
                f"{_interval([c['success_rate_last10'] for c in cells], '.1f', 100)}% | "
                f"{_interval(t90, ',.0f')} | {len(t90)}/{len(cells)} | {run:,.0f} | "
                f"{capped or '–'} | {len(greedy)}/{len(cells)} | {_interval(greedy, '.0f')} | "
                f"{_interval(alias, '.1f', 100) + '%' if alias else '–'} |"
            )
    return "\n".join(lines) + "\n"


def t90_factors(cells_by_p: dict[int, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """For each step p -> p + 1 of the grid: the per-seed factor t90(p + 1) / t90(p) over
    the seeds that reached 90% at both (geometric mean, 95% interval on logs)."""
    by_seed = {
        p: {c["seed"]: c["trial_to_90"] for c in cells if c["trial_to_90"] is not None}
        for p, cells in cells_by_p.items()
    }
    out = []
    for p in sorted(by_seed):
        if p + 1 not in by_seed:
            continue
        seeds = sorted(set(by_seed[p]) & set(by_seed[p + 1]))
        logs = [math.log(by_seed[p + 1][s] / by_seed[p][s]) for s in seeds]
        record: dict[str, Any] = {"from": p, "to": p + 1, "seeds": len(seeds)}
        if logs:
            mean, half = mean_interval(logs)
            record["factor"] = math.exp(mean)
            record["low"] = None if half is None else math.exp(mean - half)
            record["high"] = None if half is None else math.exp(mean + half)
        out.append(record)
    return out


def factor_table(rows: Sequence[dict[str, Any]]) -> str:
    groups = _groups(rows)
    steps = sorted({s for by_p in groups.values() for s in by_p})
    lines = [
        "| N | encoding | goal | " + " | ".join(f"p {p}→{p + 1}" for p in steps[:-1]) + " |",
        "|---|---|---|" + "---|" * (len(steps) - 1),
    ]
    for (n, enc, goal), by_p in sorted(groups.items()):
        cols = dict.fromkeys(steps[:-1], "")
        for f in t90_factors(by_p):
            if "factor" not in f:
                text = f"– (0/{len(by_p[f['from']])})"
            elif f["low"] is None:
                text = f"×{f['factor']:.2f} (1 seed)"
            else:
                text = f"×{f['factor']:.2f} [{f['low']:.2f}, {f['high']:.2f}]"
            cols[f["from"]] = f"**{text}**" if f["to"] == n - 1 else text
        lines.append(f"| {n} | {enc or '–'} | {goal or '–'} | " + " | ".join(cols.values()) + " |")
    return "\n".join(lines) + "\n"


def engine_table(rows: Sequence[dict[str, Any]], other: Sequence[dict[str, Any]]) -> str:
    """The same cells on two engines, paired by seed: success and trials to 90% on each,
    and the per-seed differences (``other`` minus ``rows``) with 95% intervals."""
    mine = {(r["units"], r["past"], r["encoding"], r["goal"], r["seed"]): r for r in rows}
    pairs: dict[tuple[int, int, str, str], list[tuple[dict[str, Any], dict[str, Any]]]] = {}
    for r in other:
        key = (r["units"], r["past"], r["encoding"], r["goal"])
        if (*key, r["seed"]) in mine:
            pairs.setdefault(key, []).append((mine[(*key, r["seed"])], r))
    lines = [
        "| N | p | encoding | goal | seeds | success: this / other | difference (points) | "
        "trials to 90%: this / other | ratio other / this | greedy reaches goal: this / other |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (n, p, enc, goal), both in sorted(pairs.items()):
        a = [x["success_rate_last10"] for x, _ in both]
        b = [y["success_rate_last10"] for _, y in both]
        t90 = [(x["trial_to_90"], y["trial_to_90"]) for x, y in both]
        ratios = [math.log(y / x) for x, y in t90 if x is not None and y is not None]
        if ratios:
            mean, half = mean_interval(ratios)
            ratio = f"×{math.exp(mean):.2f}" + (
                ""
                if half is None
                else f" [{math.exp(mean - half):.2f}, {math.exp(mean + half):.2f}]"
            )
        else:
            ratio = "–"
        greedy = (
            f"{sum(int(x['greedy_success'] or 0) for x, _ in both)}/"
            f"{sum(int(y['greedy_success'] or 0) for _, y in both)}"
        )
        mark = "*" if p == n - 1 else ""
        lines.append(
            f"| {n} | {p}{mark} | {enc or '–'} | {goal or '–'} | {len(both)} | "
            f"{100 * np.mean(a):.1f}% / {100 * np.mean(b):.1f}% | "
            f"{_interval([y - x for x, y in zip(a, b, strict=True)], '+.1f', 100)} | "
            f"{_interval([x for x, _ in t90 if x is not None], ',.0f')} / "
            f"{_interval([y for _, y in t90 if y is not None], ',.0f')} | {ratio} | {greedy} |"
        )
    return "\n".join(lines) + "\n"


def report(rows: Sequence[dict[str, Any]]) -> str:
    return "\n".join(
        [
            "## Cells\n",
            cell_table(rows),
            "## Trials to 90%: the paired factor per step in p (bold: the step into p = N − 1)\n",
            factor_table(rows),
            "## Paired success steps around p = N − 1\n",
            effects_markdown(rows),
        ]
    )
