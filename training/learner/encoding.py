"""The paper's head-only state (§5) as one integer index.

State = (distance bin, goal-direction bin, head-angle bin, action history).
Edge convention (docs/physics.md#bin-edges-and-the-commanded-angle): bins are
``[e_i, e_{i+1})`` except the last, which is closed ``[e_{k-1}, e_k]``; anything
outside (or NaN) is the "else" region, the last index.  The head angle binned is
the *commanded* angle, which is exact on the 5° grid, so measured tracking noise
cannot flicker across an edge.

The history holds the last ``p`` action indices, newest first.  At the start of
a trial it is empty and grows to length ``p``; a history of length ``k < p`` is
its own code, distinct from every full one (``offset[k] + value``).  Padding
with a real action instead would alias the start-up states with real ones and
break the Markov condition of the paper exactly where it is claimed to hold.
There are ``sum_{k<=p} A^k`` history codes (``2^(p+1) - 1`` for two actions).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from training.learner.config import EncodingConfig
from training.learner.hypot import hypot


def bin_index(edges: Sequence[float], value: float) -> int:
    """Region of ``value`` under the edge convention above; ``len(edges)-1`` is "else"."""
    last = len(edges) - 1
    if not value >= edges[0] or value > edges[last]:  # also catches NaN
        return last
    i = bisect_right(edges, value) - 1
    return last - 1 if i == last else i


def bin_indices(edges: Sequence[float], values: np.ndarray) -> np.ndarray:
    """:func:`bin_index` of every value at once (int64), the same convention."""
    e = np.asarray(edges, dtype=np.float64)
    last = len(e) - 1
    v = np.asarray(values, dtype=np.float64)
    i = np.searchsorted(e, v, side="right") - 1
    i = np.where(i == last, last - 1, i)
    return np.where((v >= e[0]) & (v <= e[last]), i, last).astype(np.int64)


def angle_region_edges(width_deg: float, limit_deg: float, step_deg: float) -> tuple[float, ...]:
    """Edges of joint-angle regions ``width_deg`` wide over ``±limit_deg``, for :func:`bin_index`.

    Regions start at ``-limit``; the last one ends at the limit, closed (it is narrower
    when the width does not divide ``2·limit``).  A width at or below the action step
    ``step_deg`` means the *exact* angle: one region per grid angle, edges half a step
    either side of it (plain ``step``-wide edges would put the limit and its neighbour in
    the one closed last region).  On the 5° grid with ±25°, 10° regions are
    {-25,-20} {-15,-10} {-5,0} {5,10} {15,20,25}: the paper's bins, the config's
    ``encoding.angle_edges``.
    """
    if width_deg <= step_deg:
        cells = round(2 * limit_deg / step_deg) + 1
        return tuple(-limit_deg + (i - 0.5) * step_deg for i in range(cells + 1))
    count = max(1, math.ceil(2 * limit_deg / width_deg))
    return (*(float(-limit_deg + i * width_deg) for i in range(count)), float(limit_deg))


@dataclass(frozen=True)
class HistoryCodec:
    """Codes for action histories of length 0..p over ``actions`` symbols."""

    actions: int
    past: int

    @cached_property
    def offsets(self) -> tuple[int, ...]:
        return tuple((self.actions**k - 1) // (self.actions - 1) for k in range(self.past + 1))

    @property
    def size(self) -> int:
        return (self.actions ** (self.past + 1) - 1) // (self.actions - 1)

    def push(self, length: int, value: int, action: int) -> tuple[int, int]:
        """Append the newest action: returns the new ``(length, value)``."""
        if length < self.past:
            return length + 1, value * self.actions + action
        return length, (value * self.actions + action) % self.modulus

    def code(self, length: int, value: int) -> int:
        return self.offsets[length] + value

    @property
    def modulus(self) -> int:
        """``A^p``: a full history's value is taken modulo this when an action is pushed."""
        return self.actions**self.past

    def recent(self, length: int, value: int) -> tuple[int, ...]:
        """The history's actions newest first (the value's base-A digits, least first)."""
        digits = []
        for _ in range(length):
            value, digit = divmod(value, self.actions)
            digits.append(digit)
        return tuple(digits)

    def decode(self, code: int) -> tuple[int, ...]:
        """The history as action indices, oldest first (for tests and inspection)."""
        length = max(k for k, off in enumerate(self.offsets) if off <= code)
        return tuple(reversed(self.recent(length, code - self.offsets[length])))


class StateEncoder:
    """Maps head observations to a dense state index."""

    def __init__(self, config: EncodingConfig, n_actions: int) -> None:
        self.config = config
        self.distance_edges = tuple(config.distance_edges)
        self.direction_edges = tuple(config.direction_edges)
        self.angle_edges = tuple(config.angle_edges)
        self.history = HistoryCodec(n_actions, config.past)
        self.shape = (
            config.distance_regions,
            config.direction_regions,
            config.angle_regions,
            self.history.size,
        )

    @property
    def n_states(self) -> int:
        return math.prod(self.shape)

    def index(
        self, distance: float, direction_deg: float, angle_deg: float, history_code: int
    ) -> int:
        _, n_dir, n_ang, n_hist = self.shape
        d = bin_index(self.distance_edges, distance)
        r = bin_index(self.direction_edges, direction_deg)
        a = bin_index(self.angle_edges, angle_deg)
        return ((d * n_dir + r) * n_ang + a) * n_hist + history_code

    def unravel(self, state: int) -> tuple[int, int, int, int]:
        """``(distance bin, direction bin, angle bin, history code)`` of a state index."""
        out = []
        for size in reversed(self.shape):
            state, rem = divmod(state, size)
            out.append(rem)
        return tuple(reversed(out))  # type: ignore[return-value]


def goal_observation(
    x: float, y: float, yaw: float, goal: tuple[float, float]
) -> tuple[float, float]:
    """Distance to the goal and its direction relative to the heading, in (−180°, 180°]."""
    dx, dy = goal[0] - x, goal[1] - y
    relative = math.degrees(math.atan2(dy, dx) - yaw) % 360.0
    if relative > 180.0:
        relative -= 360.0
    return hypot(dx, dy), relative
