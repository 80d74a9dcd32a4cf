"""PPO (Stable-Baselines3) on ``SnakeBullet/Reach-v0`` beside the paper's learner.

What a user would try instead of the paper's Q-learning with propagation of motion: PPO
from Stable-Baselines3 on the Gymnasium env.  This script trains both on the same task
and counts the same thing for both, *agent steps* (one 0.5 s head action of one env), so
that the curves and the "steps to X%" can be compared:

- ``paper``: :class:`training.learner.trainer.Trainer` (the compiled trial loop), one run
  per seed, timed per chunk of trials;
- ``random``: uniform head actions, for the exploration question (how close does
  undirected exploration come to the goal?);
- ``untrained``: PPO's freshly initialised policy, sampled and never updated: the
  exploration PPO starts from;
- PPO variants (:data:`VARIANTS`): SB3's defaults, then what a user could reasonably
  tune (entropy, a vector env, the observation), and one labelled **shaped** that adds a
  progress-toward-the-goal term to the paper's rewards.  Every other row is trained and
  scored on the paper's rewards alone.

Every episode of every run is recorded (outcome, length, closest approach to the goal
centre, unshaped return, agent step and wall time at its end) in ``episodes.csv``;
SB3's logger writes the policy entropy per update to ``progress.csv``.  A run that has a
``result.json`` is skipped, so an interrupted study resumes run by run.  Usage::

    nice -n 10 python benchmarks/ppo_baseline.py --out runs/ppo --units 9 \
        --variants default,tuned --obs-modes paper,continuous --seeds 0,1,2 --steps 200000

Without stable-baselines3 a PPO variant prints one line naming the extra
(``pip install 'snake-bullet[ppo]'``) and exits 2.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import _cli  # benchmarks/_cli.py: the one argparse and error shell
import numpy as np

from snake_bullet.errors import ConfigError
from training.cli._types import directory, int_range, positive_int, trial_count, unit_counts
from training.learners.ppo import make_env

#: One line for a missing extra; the script exits 2 after it.
MISSING_SB3 = (
    "PPO needs the optional dependency stable-baselines3: "
    "pip install torch==2.13.0 && pip install 'snake-bullet[ppo]' (CPU torch first; "
    "see the README)"
)
#: Rolling window (episodes) of the success curves and of "steps to X%", for every method.
WINDOW = 100
OUTCOME_NAMES = ("success", "penalty_direction", "penalty_joint", "timeout")


@dataclass(frozen=True)
class Variant:
    """A PPO configuration: SB3 keyword arguments plus how the env is built."""

    name: str
    about: str
    n_envs: int = 1
    ppo: dict[str, Any] = field(default_factory=dict)
    #: Progress shaping: this many reward units per metre the head gets closer to the
    #: goal centre (0: the paper's rewards only).
    shaping: float = 0.0
    #: Observation overrides (``encoding.*``) for the paper observation mode.
    encoding: dict[str, Any] = field(default_factory=dict)


_TUNED = {"n_steps": 256, "batch_size": 256, "ent_coef": 0.05, "gamma": 0.99}
#: The PPO rows.  ``default`` is SB3's PPO("MlpPolicy") untouched; the others change only
#: what their ``about`` says.
VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("default", "SB3 defaults: MlpPolicy, 1 env, n_steps 2048, ent_coef 0"),
        Variant(
            "tuned",
            "8 envs x 256 steps per update, batch 256, ent_coef 0.05",
            n_envs=8,
            ppo=_TUNED,
        ),
        Variant(
            "tuned_exact_p12",
            "tuned, paper observation with the exact head angle (11 regions) and p = 12",
            n_envs=8,
            ppo=_TUNED,
            encoding={
                "encoding.angle_edges": tuple(-27.5 + 5.0 * i for i in range(12)),
                "encoding.angle_regions": 12,
                "encoding.past": 12,
            },
        ),
        Variant(
            "shaped",
            "SHAPED reward: tuned + 10 per metre of progress toward the goal centre",
            n_envs=8,
            ppo=_TUNED,
            shaping=10.0,
        ),
    )
}


# -- configuration --------------------------------------------------------------------
def train_config(units: int, engine: str, seed: int, extra: dict[str, Any] | None = None) -> Any:
    """The paper's task at ``units`` on ``engine`` (the cached backend either way)."""
    from training.learner.config import TrainConfig

    overrides: dict[str, Any] = {
        "robot.units": units,
        "physics.engine": engine,
        "learning.seed": seed,
    }
    overrides.update(extra or {})
    return TrainConfig().replace(**overrides)


def default_engine(units: int) -> str:
    """PyBullet where its primitive memo is cheap to have (N <= 11), else reduced."""
    return "pybullet" if units <= 11 else "reduced"


# -- metrics ---------------------------------------------------------------------------
def rolling_success(success: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Success fraction of the last ``min(window, k)`` episodes after each episode k."""
    s = np.asarray(success, dtype=np.float64)
    if len(s) == 0:
        return s
    c = np.concatenate([[0.0], np.cumsum(s)])
    k = np.arange(1, len(s) + 1)
    lo = np.maximum(0, k - window)
    return (c[k] - c[lo]) / (k - lo)


def steps_to(success: np.ndarray, steps_at: np.ndarray, level: float) -> int | None:
    """Agent steps at the first episode end where the rolling success (full windows
    only) reaches ``level``; ``None`` if it never does."""
    rate = rolling_success(success)
    ok = np.nonzero((rate >= level) & (np.arange(len(rate)) >= WINDOW - 1))[0]
    return int(steps_at[ok[0]]) if len(ok) else None


def summarise(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Headline numbers of one run from its episode records."""
    success = np.array([e["outcome"] == "success" for e in episodes], dtype=bool)
    steps_at = np.array([e["agent_steps"] for e in episodes], dtype=np.int64)
    wall_at = np.array([e["wall_s"] for e in episodes], dtype=np.float64)
    tail = max(1, math.ceil(len(episodes) * 0.1))
    last = episodes[-tail:]
    out: dict[str, Any] = {
        "episodes": len(episodes),
        "agent_steps": int(steps_at[-1]) if len(steps_at) else 0,
        "successes": int(success.sum()),
        "first_success_steps": int(steps_at[success][0]) if success.any() else None,
        "success_last10": float(success[-tail:].mean()) if len(success) else 0.0,
        "closest_m": min((e["closest_m"] for e in episodes), default=math.nan),
        "closest_last10_median_m": float(np.median([e["closest_m"] for e in last])),
        "length_last10_mean": float(np.mean([e["length"] for e in last])),
    }
    for name in OUTCOME_NAMES:
        out[f"frac_{name}_all"] = float(np.mean([e["outcome"] == name for e in episodes]))
        out[f"frac_{name}_last10"] = float(np.mean([e["outcome"] == name for e in last]))
    for level in (0.5, 0.9):
        at = steps_to(success, steps_at, level)
        out[f"steps_to_{int(level * 100)}"] = at
        out[f"wall_to_{int(level * 100)}_s"] = (
            None if at is None else float(wall_at[np.searchsorted(steps_at, at)])
        )
    return out


# -- the env: training/learners/ppo.py (the one home of PPO) --------------------------
# -- runs ----------------------------------------------------------------------------------
def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("")
        return
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def finish(run_dir: Path, meta: dict[str, Any], episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Write the episodes and ``result.json`` (last: its presence marks the run done)."""
    write_csv(run_dir / "episodes.csv", episodes)
    result = {**meta, **summarise(episodes), "load_after": list(os.getloadavg())}
    tmp = run_dir / "result.json.tmp"
    tmp.write_text(json.dumps(result, indent=1))
    tmp.replace(run_dir / "result.json")
    return result


def run_paper(run_dir: Path, units: int, engine: str, seed: int, trials: int, cache: Any) -> dict:
    """The paper's learner, timed every 100 trials (the first chunk includes loading the
    memo and the compiled loop)."""
    from training.learner.task import OUTCOMES
    from training.learner.trainer import Trainer

    config = train_config(units, engine, seed, {"learning.trials": trials})
    started, cpu0 = time.perf_counter(), time.process_time()
    episodes: list[dict[str, Any]] = []
    with Trainer(config, cache_dir=cache, progress=False) as trainer:
        total = 0
        while len(trainer.history) < trials:
            first = len(trainer.history)
            trainer.run_trials(min(100, trials - first))
            wall = time.perf_counter() - started
            h = trainer.history
            for i in range(first, len(h)):
                total += h.steps[i]
                episodes.append(
                    {
                        "episode": i + 1,
                        "outcome": OUTCOMES[h.outcome[i]],
                        "length": h.steps[i],
                        "closest_m": math.nan,  # the compiled loop does not report it
                        "return": h.returns[i],
                        "agent_steps": total,
                        "wall_s": round(wall, 3),
                    }
                )
        greedy = trainer.greedy_rollout()
    meta = {
        "method": "paper",
        "variant": "paper",
        "units": units,
        "engine": engine,
        "obs_mode": "paper",
        "seed": seed,
        "budget": f"{trials} trials",
        "wall_s": time.perf_counter() - started,
        "cpu_s": time.process_time() - cpu0,
        "greedy_outcome": greedy["outcome"],
        "greedy_steps": greedy["steps"],
    }
    return finish(run_dir, meta, episodes)


def sample_episodes(
    run_dir: Path,
    env: Any,
    choose: Any,
    method: str,
    meta: dict[str, Any],
    seed: int,
    episodes_n: int,
) -> dict:
    """``episodes_n`` episodes of ``choose(obs) -> action`` (never updated), recorded as a
    run of ``method`` (the random and untrained-PPO baselines)."""
    started, cpu0, total = time.perf_counter(), time.process_time(), 0
    episodes: list[dict[str, Any]] = []
    try:
        for k in range(episodes_n):
            obs, _ = env.reset(seed=seed + k)
            while True:
                obs, _, terminated, truncated, info = env.step(choose(obs))
                total += 1
                if terminated or truncated:
                    stats = info["episode_stats"]
                    break
            episodes.append(
                {
                    "episode": k + 1,
                    **stats,
                    "agent_steps": total,
                    "wall_s": round(time.perf_counter() - started, 3),
                }
            )
    finally:
        env.close()
    meta = {
        "method": method,
        "variant": method,
        **meta,
        "seed": seed,
        "budget": f"{episodes_n} episodes",
        "wall_s": time.perf_counter() - started,
        "cpu_s": time.process_time() - cpu0,
        "greedy_outcome": None,
        "greedy_steps": None,
    }
    return finish(run_dir, meta, episodes)


def run_random(
    run_dir: Path, units: int, engine: str, seed: int, episodes_n: int, obs_mode: str, cache: Any
) -> dict:
    """Uniform head actions from a seeded Generator: how close undirected search gets."""
    env = make_env(train_config(units, engine, seed), obs_mode, 0.0, cache)
    rng = np.random.default_rng(seed)
    meta = {"units": units, "engine": engine, "obs_mode": obs_mode}
    return sample_episodes(
        run_dir, env, lambda _: int(rng.integers(2)), "random", meta, seed, episodes_n
    )


def require_sb3() -> None:
    """One line and exit 2 when the ``ppo`` extra is missing (no traceback)."""
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise ConfigError(MISSING_SB3) from None


def run_ppo(
    run_dir: Path,
    units: int,
    engine: str,
    seed: int,
    steps: int,
    obs_mode: str,
    variant: Variant,
    cache: Any,
) -> dict:
    """Train one PPO run for ``steps`` agent steps; record every episode and the policy
    entropy per update; then one greedy (deterministic) rollout from the fixed start."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import configure

    from training.learners.ppo import PPOLearner

    extra = variant.encoding if obs_mode == "paper" else {}
    config = train_config(units, engine, seed, extra)
    started, cpu0 = time.perf_counter(), time.process_time()
    episodes: list[dict[str, Any]] = []

    class Record(BaseCallback):  # type: ignore[misc]
        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                stats = info.get("episode_stats")
                if stats is not None:
                    episodes.append(
                        {
                            "episode": len(episodes) + 1,
                            **stats,
                            "agent_steps": self.num_timesteps,
                            "wall_s": round(time.perf_counter() - started, 3),
                        }
                    )
            return True

    learner = PPOLearner(
        config,
        cache,
        obs_mode=obs_mode,
        n_envs=variant.n_envs,
        ppo=variant.ppo,
        shaping=variant.shaping,
    )
    try:
        learner.model.set_logger(configure(str(run_dir), ["csv"]))
        learner.fit(steps, callback=Record())
        model = learner.model
        # SB3 writes an update's values at the next rollout: write the last one too.
        model.logger.record("time/total_timesteps", model.num_timesteps)
        model.logger.dump(model.num_timesteps)
        model.save(run_dir / "model.zip")
        train_wall = time.perf_counter() - started
        greedy = learner.greedy_rollout()
    finally:
        learner.close()
    entropy = entropy_curve(run_dir / "progress.csv")
    meta = {
        "method": "ppo",
        "variant": variant.name,
        "about": variant.about,
        "units": units,
        "engine": engine,
        "obs_mode": obs_mode,
        "seed": seed,
        "budget": f"{steps} agent steps",
        "wall_s": train_wall,
        "cpu_s": time.process_time() - cpu0,
        "steps_per_s": steps / train_wall,
        "greedy_outcome": greedy["outcome"],
        "greedy_steps": greedy["length"],
        "greedy_closest_m": greedy["closest_m"],
        "greedy_final_m": greedy["final_m"],
        "greedy_actions": greedy["actions"],
        "entropy_first": entropy[0][1] if entropy else None,
        "entropy_last": entropy[-1][1] if entropy else None,
    }
    return finish(run_dir, meta, episodes)


def greedy_rollout(model: Any, config: Any, obs_mode: str, seed: int, cache: Any) -> dict:
    """The deterministic policy from the fixed start: its episode stats and its head
    actions as a ``+``/``-`` string (a wiggle in place shows as ``+-+-...``)."""
    env = make_env(config, obs_mode, 0.0, cache)
    actions = []
    try:
        obs, _ = env.reset(seed=seed)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            actions.append("+" if int(action) == 1 else "-")
            obs, _, terminated, truncated, info = env.step(int(action))
            if terminated or truncated:
                return {**info["episode_stats"], "actions": "".join(actions)}
    finally:
        env.close()


def backfill_greedy(result: dict[str, Any], run_dir: Path, cache: Any) -> None:
    """Runs saved before ``greedy_actions`` existed: roll their saved model out again."""
    if result.get("method") != "ppo" or "greedy_actions" in result:
        return
    if not (run_dir / "model.zip").exists():
        return
    try:
        from stable_baselines3 import PPO
    except ImportError:
        return
    model = PPO.load(run_dir / "model.zip", device="cpu")
    variant = VARIANTS[result["variant"]]
    extra = variant.encoding if result["obs_mode"] == "paper" else {}
    config = train_config(result["units"], result["engine"], result["seed"], extra)
    greedy = greedy_rollout(model, config, result["obs_mode"], result["seed"], cache)
    result["greedy_final_m"], result["greedy_actions"] = greedy["final_m"], greedy["actions"]
    (run_dir / "result.json").write_text(json.dumps(result, indent=1))


def run_untrained(
    run_dir: Path, units: int, engine: str, seed: int, episodes_n: int, obs_mode: str, cache: Any
) -> dict:
    """PPO's freshly initialised policy (SB3 defaults, ``seed``), sampled, never
    updated: the exploration PPO starts from, against uniform random actions."""
    from stable_baselines3 import PPO

    env = make_env(train_config(units, engine, seed), obs_mode, 0.0, cache)
    try:
        model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    except BaseException:
        env.close()
        raise

    def choose(obs: Any) -> int:
        return int(model.predict(obs, deterministic=False)[0])

    meta = {"units": units, "engine": engine, "obs_mode": obs_mode}
    return sample_episodes(run_dir, env, choose, "untrained", meta, seed, episodes_n)


def entropy_curve(progress: Path) -> list[tuple[int, float]]:
    """(agent steps, mean policy entropy in nats) per PPO update, from SB3's logger."""
    if not progress.exists():
        return []
    out = []
    with progress.open() as f:
        for row in csv.DictReader(f):
            if row.get("train/entropy_loss"):
                out.append((int(row["time/total_timesteps"]), -float(row["train/entropy_loss"])))
    return out


# -- report ----------------------------------------------------------------------------------
def read_episodes(run_dir: Path) -> list[dict[str, Any]]:
    """A run's ``episodes.csv`` with its numbers typed again."""
    with (run_dir / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["agent_steps"], r["length"] = int(r["agent_steps"]), int(r["length"])
        r["wall_s"], r["closest_m"] = float(r["wall_s"]), float(r["closest_m"])
    return rows


def load_episodes(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    rows = read_episodes(run_dir)
    success = np.array([r["outcome"] == "success" for r in rows], dtype=bool)
    steps = np.array([r["agent_steps"] for r in rows], dtype=np.int64)
    return success, steps


def rolling_median(values: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Median of the last ``min(window, k)`` values after each k (NaN-free input)."""
    return np.array([np.median(values[max(0, k - window + 1) : k + 1]) for k in range(len(values))])


def plot(out: Path, results: list[dict[str, Any]]) -> Path:
    """Per N (columns): success over the last WINDOW episodes, the median closest
    approach to the goal centre over the same window, and the PPO policy entropy per
    update, all against agent steps (log scale); matplotlib's object API on Agg."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    units = sorted({r["units"] for r in results})
    fig = Figure(figsize=(6.5 * len(units), 10.0))
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, len(units), squeeze=False, sharex="col")
    styles: dict[str, str] = {}
    cycle = ["C0", "C1", "C2", "C3", "C4", "C5", "C6", "C8", "C9"]
    for col, n in enumerate(units):
        ax, ax_d, ax_e = axes[0][col], axes[1][col], axes[2][col]
        ppo_max = max(
            (r["agent_steps"] for r in results if r["units"] == n and r["method"] == "ppo"),
            default=0,
        )
        for r in sorted(results, key=lambda r: (r["method"], r["variant"], r["obs_mode"])):
            if r["units"] != n or r["method"] == "untrained":
                continue
            label = {"paper": "paper learner", "random": "uniform random"}.get(r["method"], "")
            if r["method"] == "ppo":
                budget = _steps(int(r["budget"].split()[0]))
                label = f"PPO {r['variant']} ({r['obs_mode']}, {budget})"
                if VARIANTS[r["variant"]].shaping:
                    label += ": SHAPED reward"
            color = styles.setdefault(label, cycle[len(styles) % len(cycle)])
            run_dir = Path(r["run_dir"])
            rows = read_episodes(run_dir)
            steps = np.array([e["agent_steps"] for e in rows])
            first = label not in {line.get_label() for line in ax_d.get_lines() + ax.get_lines()}
            kw = {"color": color, "label": label if first else "_"}
            dashed = r["method"] != "ppo"
            if r["method"] != "random":
                success = np.array([e["outcome"] == "success" for e in rows])
                rate = 100 * rolling_success(success)
                ax.plot(steps, rate, lw=1.0, ls="--" if dashed else "-", **kw)
            closest = np.array([e["closest_m"] for e in rows])
            if not np.isnan(closest).any():
                ax_d.plot(steps, rolling_median(closest), lw=0.8, ls="--" if dashed else "-", **kw)
            curve = entropy_curve(run_dir / "progress.csv")
            if curve:
                xs, ys = zip(*curve, strict=True)
                ax_e.plot(xs, ys, lw=0.8, **kw)
        for a in (ax, ax_d, ax_e):
            a.set_xscale("log")
            a.grid(alpha=0.3)
            if ppo_max:
                a.axvline(ppo_max, color="0.5", lw=0.6, ls=":")
        ax.set_xlim(1e3, None)
        ax.set_title(f"N = {n} (dotted vertical: the PPO budget)")
        ax.set_ylabel(f"success, last {WINDOW} episodes (%)")
        ax.set_ylim(-2, 102)
        ax.legend(fontsize=7, loc="upper left")
        ax_d.set_ylabel(f"closest approach (m), median of {WINDOW}")
        ax_d.axhline(0.5, color="0.5", lw=0.6, ls=":")
        ax_d.legend(fontsize=7, loc="lower left")
        ax_e.axhline(math.log(2), color="0.5", lw=0.6, ls=":")
        ax_e.set_ylabel("PPO policy entropy (nats; ln 2 dotted)")
        ax_e.set_xlabel("agent steps (head actions, all envs; log)")
    fig.tight_layout()
    path = out / "ppo_success_vs_steps.png"
    fig.savefig(path, dpi=100)
    return path


SUMMARY_KEYS = (
    "method", "variant", "units", "engine", "obs_mode", "seed", "budget", "episodes",
    "agent_steps", "successes", "first_success_steps", "steps_to_50", "wall_to_50_s",
    "steps_to_90", "wall_to_90_s",
    "success_last10", "greedy_outcome", "greedy_steps", "greedy_final_m", "greedy_actions",
    "closest_m", "closest_last10_median_m",
    "frac_penalty_direction_last10", "frac_penalty_joint_last10", "frac_timeout_last10",
    "length_last10_mean", "entropy_first", "entropy_last", "wall_s", "cpu_s", "load_after",
)  # fmt: skip


def _steps(value: Any) -> str:
    if value is None:
        return "none"
    return f"{value / 1e3:,.0f}k" if value < 1e6 else f"{value / 1e6:.2f}M"


def _greedy(r: dict[str, Any]) -> str:
    return "–" if r["greedy_outcome"] is None else f"{r['greedy_outcome']} {r['greedy_steps']}"


def _ends(r: dict[str, Any]) -> str:
    penalty = r["frac_penalty_direction_last10"] + r["frac_penalty_joint_last10"]
    return f"{100 * r['frac_timeout_last10']:.0f}/{100 * penalty:.0f}%"


def _entropy(r: dict[str, Any]) -> str:
    if r.get("entropy_first") is None:
        return "–"
    return f"{r['entropy_first']:.2f}→{r['entropy_last']:.2f}"


def half_period(actions: str | None, skip: int = 20) -> str:
    """The greedy gait's median run of equal head actions after its first ``skip``
    steps (runs of k ±5° actions swing the head joint by up to 5k°): a short-stroke
    wiggle shows as 1–2, the travelling waves PPO finds at N = 9 as 6–8."""
    if not actions:
        return "–"
    runs, tail = [], actions[skip:] or actions
    count = 1
    for a, b in itertools.pairwise(tail):
        if a == b:
            count += 1
        else:
            runs.append(count)
            count = 1
    runs.append(count)
    return f"{float(np.median(runs)):g}"


Column = tuple[str, Callable[[dict[str, Any]], str]]
#: The results table's columns after the run's identity, one value per seed.
RESULT_COLUMNS: tuple[Column, ...] = (
    ("steps to 50%", lambda r: _steps(r["steps_to_50"])),
    ("steps to 90%", lambda r: _steps(r["steps_to_90"])),
    ("wall to 90% (s)", lambda r: "–" if r["wall_to_90_s"] is None else f"{r['wall_to_90_s']:.0f}"),
    ("success, last 10%", lambda r: f"{100 * r['success_last10']:.0f}%"),
    ("greedy", _greedy),
    ("wall (s)", lambda r: f"{r['wall_s']:.0f}"),
    ("CPU (s)", lambda r: f"{r['cpu_s']:.0f}"),
    ("load after", lambda r: f"{r['load_after'][0]:.1f}"),
)
#: The diagnostics table's: why a run learns or not.
DIAGNOSTIC_COLUMNS: tuple[Column, ...] = (
    ("first success", lambda r: _steps(r["first_success_steps"])),
    ("closest (m)", lambda r: "–" if math.isnan(r["closest_m"]) else f"{r['closest_m']:.2f}"),
    ("last 10%: timeout/penalty", _ends),
    ("entropy first→last", _entropy),
    ("greedy run length", lambda r: half_period(r.get("greedy_actions"))),
)


def markdown(results: list[dict[str, Any]], columns: Sequence[Column]) -> str:
    """One row per (N, engine, method, variant, observation, budget), the seeds' values
    joined by " / " in seed order; "none" = not reached within the run's budget."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in results:
        key = (r["units"], r["engine"], r["method"], r["variant"], r["obs_mode"], r["budget"])
        groups.setdefault(key, []).append(r)
    names = ["N", "engine", "method", "obs", "seeds", "budget"] + [c for c, _ in columns]
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    order = ("paper", "ppo", "untrained", "random")
    for key in sorted(groups, key=lambda k: (k[0], order.index(k[2]), k[3], k[4], k[5])):
        rs = sorted(groups[key], key=lambda r: r["seed"])
        n, engine, method, variant, obs, budget = key
        name = {"paper": "paper learner", "ppo": f"PPO {variant}"}.get(method, variant)
        cells = [str(n), engine, name, obs, ",".join(str(r["seed"]) for r in rs), budget]
        cells += [" / ".join(f(r) for r in rs) for _, f in columns]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# -- command line -------------------------------------------------------------------------
def _seed_list(text: str) -> list[int]:
    values = int_range(text)
    if any(seed < 0 for seed in values):
        raise argparse.ArgumentTypeError(f"expected seeds >= 0, got {text!r}")
    return values


def build_parser() -> argparse.ArgumentParser:
    from snake_bullet.sim.engines import ENGINES

    known = ("paper", "random", "untrained", *VARIANTS)
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--out", type=directory, required=True, help="study directory")
    parser.add_argument("--units", type=unit_counts, default=[9])
    parser.add_argument(
        "--variants",
        type=_cli.name_list(known, "variants"),
        default=["paper", "random", "default"],
        help=f"paper, random, untrained (PPO's initial policy) and PPO variants: "
        f"{', '.join(VARIANTS)}",
    )
    parser.add_argument(
        "--obs-modes", type=_cli.name_list(("paper", "continuous"), "modes"), default=["paper"]
    )
    parser.add_argument("--seeds", type=_seed_list, default=[0])
    parser.add_argument("--steps", type=positive_int, default=200_000, help="PPO steps per run")
    parser.add_argument("--paper-trials", type=trial_count, default=20_000)
    parser.add_argument("--random-episodes", type=trial_count, default=5_000)
    parser.add_argument(
        "--engine",
        choices=tuple(ENGINES),
        default=None,
        help="default: pybullet to N=11, else reduced",
    )
    parser.add_argument("--cache-dir", type=directory, default=None)
    parser.add_argument("--threads", type=positive_int, default=1, help="torch threads")
    parser.add_argument("--tag", default="", help="suffix of the run names (a second budget)")
    parser.add_argument("--report-only", action="store_true", help="table and figure only")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


def _body(args: argparse.Namespace) -> int:
    if not args.report_only and any(v in (*VARIANTS, "untrained") for v in args.variants):
        require_sb3()
        import torch

        torch.set_num_threads(args.threads)
    args.out = Path(args.out)
    args.out.mkdir(parents=True, exist_ok=True)  # resumable: a finished run is skipped
    if not args.report_only:
        for n in args.units:
            engine = args.engine or default_engine(n)
            for variant in args.variants:
                modes = ["paper"] if variant == "paper" else args.obs_modes
                for mode in modes:
                    for seed in args.seeds:
                        run_one(args, n, engine, variant, mode, seed)
    results = []
    for path in sorted(args.out.glob("*/result.json")):
        result = json.loads(path.read_text())
        if not args.report_only:
            backfill_greedy(result, path.parent, args.cache_dir)
        result.update(summarise(read_episodes(path.parent)))  # the metrics as defined now
        result["run_dir"] = str(path.parent)
        results.append(result)
    write_csv(args.out / "summary.csv", [{k: r.get(k) for k in SUMMARY_KEYS} for r in results])
    (args.out / "summary.json").write_text(json.dumps(results, indent=1))
    tables = markdown(results, RESULT_COLUMNS) + "\n" + markdown(results, DIAGNOSTIC_COLUMNS)
    (args.out / "summary.md").write_text(tables)
    if results:
        print(f"figure: {plot(args.out, results)}")
    for r in results:
        print(
            f"{r['method']:6} {r['variant']:16} N={r['units']:<3} {r['engine']:9} "
            f"{r['obs_mode']:10} seed={r['seed']} steps={r['agent_steps']:>8} "
            f"to50={r['steps_to_50']} to90={r['steps_to_90']} "
            f"last10={100 * r['success_last10']:.1f}% greedy={r['greedy_outcome']}"
            f"/{r['greedy_steps']} closest={r['closest_m']:.2f} wall={r['wall_s']:.0f}s"
        )
    return 0


def run_one(args: argparse.Namespace, n: int, engine: str, variant: str, mode: str, seed: int):
    name = f"N{n}_{engine}_{variant}_{mode}_s{seed}" + (f"_{args.tag}" if args.tag else "")
    run_dir = args.out / name
    if (run_dir / "result.json").exists():
        print(f"{name}: done before, skipped", flush=True)
        return
    run_dir.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()
    print(f"{name}: start (load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})", flush=True)
    if variant == "paper":
        r = run_paper(run_dir, n, engine, seed, args.paper_trials, args.cache_dir)
    elif variant == "random":
        r = run_random(run_dir, n, engine, seed, args.random_episodes, mode, args.cache_dir)
    elif variant == "untrained":
        r = run_untrained(run_dir, n, engine, seed, args.random_episodes, mode, args.cache_dir)
    else:
        r = run_ppo(run_dir, n, engine, seed, args.steps, mode, VARIANTS[variant], args.cache_dir)
    print(
        f"{name}: {r['agent_steps']} steps, {r['successes']} successes, "
        f"{r['wall_s']:.0f} s wall, {r['cpu_s']:.0f} s CPU",
        flush=True,
    )


if __name__ == "__main__":
    sys.exit(main())
