"""The paper's figures: Fig. 6 (successes per 50 trials) and Fig. 7 (the learned gait).

Drawn with matplotlib's object API on the Agg canvas, without ``pyplot`` (whose
import and figure manager cost more than the drawing) and with a fixed layout
rather than ``bbox_inches="tight"`` (which draws every figure twice): a warm
training run spends most of its fixed cost here otherwise (docs/speed.md).
"""

from __future__ import annotations

import io
import os
import threading
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.poses import body_points
from snake_bullet.storage import atomic_write_bytes


def _import() -> None:
    from matplotlib import colormaps, patches  # noqa: F401
    from matplotlib.backends import backend_agg  # noqa: F401
    from matplotlib.figure import Figure  # noqa: F401


def import_in_background() -> threading.Thread:
    """Start importing matplotlib on a thread (a second of a warm run's fixed cost):
    the compiled trial loop releases the GIL, so both cores work."""
    thread = threading.Thread(target=_import, name="import-matplotlib", daemon=True)
    thread.start()
    return thread


def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=80)


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    buffer = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buffer)
    return atomic_write_bytes(path, buffer.getvalue())


def successes_per_window(successes: np.ndarray, window: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Successes in consecutive blocks of ``window`` trials, with each block's last trial."""
    blocks = len(successes) // window
    counts = successes[: blocks * window].reshape(blocks, window).sum(axis=1)
    return (np.arange(blocks) + 1) * window, counts


def learning_curve(
    successes: np.ndarray, path: str | os.PathLike[str], title: str, window: int = 50
) -> Path:
    fig = _figure(7, 3.6)
    ax = fig.subplots()
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.14, top=0.91)
    trials, counts = successes_per_window(np.asarray(successes, dtype=int), window)
    ax.plot(trials, counts, lw=0.6, color="tab:blue", label=f"successes per {window} trials")
    if len(counts) >= 20:
        k = max(len(counts) // 50, 1)
        smooth = np.convolve(counts, np.ones(k) / k, mode="valid")  # trailing, no edge dip
        ax.plot(
            trials[k - 1 :], smooth, lw=1.8, color="tab:orange", label=f"running mean ({k} blocks)"
        )
    ax.set_xlabel("trial")
    ax.set_ylabel(f"successes / {window}")
    ax.set_ylim(-1, window + 1)
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def locomotion(
    rollout: dict[str, Any],
    goal: tuple[float, float],
    goal_radius: float,
    link_length: float,
    control_dt: float,
    path: str | os.PathLike[str],
    title: str,
    outlines: int = 8,
) -> Path:
    """Head path with body outlines at intervals, and joint angles against time."""
    from matplotlib import colormaps
    from matplotlib.patches import Circle

    fig = _figure(11, 4.6)
    ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.3]})
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.11, top=0.92, wspace=0.18)
    poses, shapes = rollout["poses"], rollout["shapes"]
    xs, ys = [p[0] for p in poses], [p[1] for p in poses]
    ax.add_patch(Circle(goal, goal_radius, color="tab:green", alpha=0.25, label="goal"))
    ax.plot(*goal, "x", color="tab:green")
    picks = np.unique(np.linspace(0, len(poses) - 1, outlines).round().astype(int))
    cmap = colormaps["viridis"]
    for rank, i in enumerate(picks):
        pts = np.array(body_points(poses[i], shapes[i], link_length))
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            "-o",
            ms=2,
            lw=2,
            color=cmap(rank / max(len(picks) - 1, 1)),
            alpha=0.9,
        )
    ax.plot(xs, ys, "-", color="tab:red", lw=1, label="head path")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title}: {rollout['outcome']} in {rollout['steps']} steps")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    angles = np.array(shapes)
    t = np.arange(len(angles)) * control_dt
    for j in range(angles.shape[1]):
        bx.plot(t, angles[:, j] + 0 * j, lw=1.2, label=f"θ{j + 1}" if j < 10 else None)
    bx.set_xlabel("time [s]")
    bx.set_ylabel("joint angle [deg]")
    bx.set_title("joint angles: the head's motion travels down the body")
    bx.legend(ncol=5, fontsize=7, loc="upper right")
    bx.grid(alpha=0.3)
    return _save(fig, path)
