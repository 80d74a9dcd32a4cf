"""The task family across N: what a good gait can do at each body length.

``task.goal_scaling`` offers the paper's goal at every N (``fixed``) or a goal
that keeps the paper's bearing and its distance in body lengths at N = 9
(``body``; see :mod:`training.learner.config`).  This
module measures the numbers that rule is justified by, with the full PyBullet
backend on short rollouts (no primitive cache needed, so any N): the speed of
centred triangle head waves of every amplitude from the straight start, and how
many steps the best of them needs for each goal.  ``snake-bullet report task-family``
prints the table of docs/results.md#a-task-family-fair-across-n.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

from training.learner.assembly import assemble
from training.learner.config import TrainConfig, body_scale, load_config
from training.study.baselines.gait import pattern_speed

#: Centred triangle waves: +k, -2k, +k steps of 5°: amplitude 5k°, period 4k steps.
TRIANGLES = tuple(tuple([1] * k + [0] * (2 * k) + [1] * k) for k in range(1, 6))


def gait_speeds(
    config: TrainConfig, patterns: Sequence[Sequence[int]] = TRIANGLES, steps: int = 80
) -> list[dict[str, Any]]:
    """:func:`training.study.baselines.gait.pattern_speed` of each pattern on the continuous
    backend."""
    rows = []
    for pattern in patterns:
        with assemble(config, backend_name="continuous") as parts:
            result = pattern_speed(parts.graph, parts.backend, pattern, steps)
        if result is not None:
            rows.append(result)
    return rows


def _distance(config: TrainConfig) -> float:
    x, y, _ = config.task.start
    gx, gy = config.task.goal
    return math.hypot(gx - x, gy - y) - config.task.goal_radius


def family_rows(units: Sequence[int], steps: int = 80) -> list[dict[str, Any]]:
    """Per N: body length, both goals, and the best triangle wave's speed and step need."""
    rows = []
    for n in units:
        fixed = load_config(None, **{"robot.units": n})
        body = fixed.replace(**{"task.goal_scaling": "body"})
        start = time.perf_counter()
        speeds = gait_speeds(fixed, steps=steps)
        best = max(speeds, key=lambda r: r["speed_m_per_step"])
        speed = best["speed_m_per_step"]
        link = fixed.robot.spec.link_length
        rows.append(
            {
                "units": n,
                "body_m": round((n + 1) * link, 4),
                "scale": round(body_scale(n, 9), 4),
                "best_pattern": best["pattern"],
                "amplitude_deg": 5 * best["pattern"].count("+") // 2,
                "speed_m_per_step": speed,
                "speed_body_per_step": speed / ((n + 1) * link),
                "speeds": {r["pattern"]: round(r["speed_m_per_step"], 4) for r in speeds},
                "fixed_goal_steps": _distance(fixed) / speed if speed > 0 else math.inf,
                "cap": fixed.task.max_steps,
                "body_goal": body.task.goal,
                "body_goal_steps": _distance(body) / speed if speed > 0 else math.inf,
                "wall_s": round(time.perf_counter() - start, 1),
            }
        )
    return rows


def family_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| N | body (m) | best wave (amplitude) | speed (m/step) | body lengths/step "
        "| paper goal: steps needed / cap | body goal | steps needed / cap |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        gx, gy = r["body_goal"]
        lines.append(
            f"| {r['units']} | {r['body_m']:.1f} | {r['amplitude_deg']}° | "
            f"{r['speed_m_per_step']:.4f} | {r['speed_body_per_step']:.4f} | "
            f"{r['fixed_goal_steps']:.0f} / {r['cap']} | ({gx:g}, {gy:g}) | "
            f"{r['body_goal_steps']:.0f} / {r['cap']} |"
        )
    return "\n".join(lines) + "\n"
