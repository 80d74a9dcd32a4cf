"""The trial loop of the paper's learner: Q-learning with propagation of motion.

Eq. (1) ``Q(s,a) += α (r + γ max_a' Q(s',a') − Q(s,a))`` with Boltzmann
selection eq. (12).  Terminal steps (goal, penalties) use ``r`` alone; the step
cap is a truncation, so the last update of a capped trial bootstraps normally.

The hot loop inlines :class:`training.task.ReachTask`'s rules and the state
encoding so that it runs on plain Python floats and ints: with a warm primitive
cache it is the bottleneck, and numpy scalars would cost several times more.
All randomness comes from one ``numpy.random.Generator``; uniforms are drawn in
blocks and the block is part of the checkpoint, so a resumed run is identical.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from snake_bullet.backends import Backend, make_backend
from snake_bullet.errors import CorruptFileError, expected
from training.config import TrainConfig
from training.encoding import StateEncoder, bin_index, goal_observation
from training.metrics import successes
from training.qtable import QTable
from training.task import (
    PENALTY_DIRECTION,
    PENALTY_JOINT,
    SUCCESS,
    TIMEOUT,
    ReachTask,
    make_graph,
)

_BLOCK = 1 << 16


@dataclass
class History:
    """One row per trial: outcome code, steps taken, return."""

    outcome: list[int] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.outcome)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "outcome": np.array(self.outcome, dtype=np.int8),
            "steps": np.array(self.steps, dtype=np.int32),
            "returns": np.array(self.returns, dtype=np.float64),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> History:
        return cls(
            arrays["outcome"].astype(int).tolist(),
            arrays["steps"].astype(int).tolist(),
            arrays["returns"].astype(float).tolist(),
        )

    def successes(self) -> np.ndarray:
        return successes(self.outcome)


class Trainer:
    """Owns the Q-table, the RNG, the propagation graph and a backend."""

    def __init__(
        self,
        config: TrainConfig,
        backend: Backend | None = None,
        cache_dir: str | None = None,
        notify: Callable[[str], None] | None = None,
    ) -> None:
        self.config = config
        self.graph = make_graph(config)
        self.encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
        self.qtable = QTable(
            self.encoder.n_states, len(config.task.actions_deg), config.learning.qtable_budget_mb
        )
        self.rng = np.random.Generator(np.random.PCG64(config.learning.seed))
        self._draws: list[float] = []
        self._draw_index = 0
        self.history = History()
        #: Set (e.g. by a SIGINT handler) to stop at the next trial boundary.
        self.stop_requested = False
        self.spec = config.robot.spec
        self.backend = (
            backend
            if backend is not None
            else make_backend(
                config.backend,
                self.spec,
                config.robot.units,
                config.physics,
                self.graph,
                config.task.start_pose,
                cache_dir,
                notify,
            )
        )

    def close(self) -> None:
        self.backend.close()

    def __enter__(self) -> Trainer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- learning -----------------------------------------------------------------
    def learn(
        self,
        trials: int | None = None,
        on_chunk: Callable[[Trainer, int], None] | None = None,
        chunk: int | None = None,
    ) -> Trainer:
        """Run up to ``trials`` in total (default: the config's), calling ``on_chunk``
        after every ``chunk`` trials (checkpoints, progress bars)."""
        total = self.config.learning.trials if trials is None else trials
        step = chunk or self.config.learning.checkpoint_every
        while len(self.history) < total and not self.stop_requested:
            n = min(step - len(self.history) % step, total - len(self.history))
            self.run_trials(n)
            if on_chunk is not None and not self.stop_requested:
                on_chunk(self, n)
        return self

    def run_trials(self, count: int) -> None:
        cfg, task, enc = self.config, self.config.task, self.encoder
        q = self.qtable.values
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
        graph = self.graph
        successors, nxt, states, root = graph.successors, graph.next, graph.states, graph.root
        transition, begin = self.backend.transition, self.backend.begin_trial
        # Backends that memoise expose their memo; others are asked on every step.
        memo = getattr(self.backend, "memo", None)
        if memo is None:
            memo = {}
        memo_get = memo.get
        cos, sin, atan2, hypot, exp, degrees = (
            math.cos,
            math.sin,
            math.atan2,
            math.hypot,
            math.exp,
            math.degrees,
        )
        angle_codes: list[int] = []  # per node: its head-angle bin times n_hist
        d_lo, d_hi, r_lo, r_hi = d_edges[0], d_edges[d_last], r_edges[0], r_edges[r_last]
        stride_d, stride_r = n_dir * n_ang * n_hist, n_ang * n_hist
        # Every trial starts in the same state; the readable encoder computes it once.
        s_start = enc.index(*goal_observation(x0, y0, yaw0, task.goal), states[root].angles[0], 0)
        draws, di = self._draws, self._draw_index
        hist = self.history
        out_o, out_s, out_r = hist.outcome.append, hist.steps.append, hist.returns.append

        for _ in range(count):
            if self.stop_requested:
                break
            begin()
            x, y, yaw, node, hl, hv = x0, y0, yaw0, root, 0, 0
            s, code = s_start, 0
            ret, outcome, steps = 0.0, TIMEOUT, 0
            while steps < max_steps:
                steps += 1
                if di >= len(draws):
                    draws = self.rng.random(_BLOCK).tolist()
                    di = 0
                u = draws[di]
                di += 1
                base = s * n_actions
                if n_actions == 2:
                    z = (q[base + 1] - q[base]) / temp
                    p0 = 1.0 / (1.0 + exp(z)) if z < 700.0 else 0.0
                    a = 0 if u < p0 else 1
                else:
                    row = [q[base + k] for k in range(n_actions)]
                    top = max(row)
                    weights = [exp((v - top) / temp) for v in row]
                    threshold, acc, a = u * sum(weights), 0.0, n_actions - 1
                    for k, w in enumerate(weights):
                        acc += w
                        if threshold < acc:
                            a = k
                            break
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
                    # -- encode the next state (same as above, kept inline for speed) --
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
        self._draws, self._draw_index = draws, di

    # -- evaluation ---------------------------------------------------------------
    def greedy_rollout(self, max_steps: int | None = None) -> dict[str, Any]:
        """Roll out argmax-Q from the start; returns the path, shapes and outcome."""
        task = ReachTask(self.config, self.backend, self.graph, self.encoder)
        limit = max_steps or self.config.task.max_steps
        poses, shapes, actions = [task.pose], [task.angles], []
        outcome = TIMEOUT
        for _ in range(limit):
            action = self.qtable.greedy(task.state())
            result = task.step(action)
            actions.append(action)
            poses.append(task.pose)
            shapes.append(task.angles)
            if result.outcome is not None:
                outcome = result.outcome
                break
        from training.task import OUTCOMES

        return {
            "outcome": OUTCOMES[outcome],
            "steps": len(actions),
            "poses": poses,
            "shapes": shapes,
            "actions": actions,
            "final_distance": goal_observation(*task.pose, self.config.task.goal)[0],
        }

    # -- checkpoint state ---------------------------------------------------------
    def state_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays = {f"q_{k}": v for k, v in self.qtable.to_arrays().items()}
        arrays.update({f"h_{k}": v for k, v in self.history.to_arrays().items()})
        arrays["draws"] = np.array(self._draws, dtype=np.float64)
        meta = {
            "draw_index": self._draw_index,
            "rng": self.rng.bit_generator.state,
            "trials_done": len(self.history),
            "config_digest": self.config.digest(exclude_trials=True),
        }
        return arrays, meta

    def load_state_arrays(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        if len(arrays.get("h_outcome", ())) != meta.get("trials_done"):
            raise CorruptFileError(
                expected(
                    "checkpoint history length",
                    str(meta.get("trials_done")),
                    len(arrays.get("h_outcome", ())),
                )
            )
        self.qtable.load_arrays({k[2:]: v for k, v in arrays.items() if k.startswith("q_")})
        self.history = History.from_arrays(
            {k[2:]: v for k, v in arrays.items() if k.startswith("h_")}
        )
        self._draws = arrays["draws"].tolist()
        self._draw_index = int(meta["draw_index"])
        self.rng.bit_generator.state = meta["rng"]
