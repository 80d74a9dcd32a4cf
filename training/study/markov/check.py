"""Exact aliasing check: does the learner's observation determine the dynamical state?

The proposed learner observes only the head-angle bin and its last ``P`` actions.
The paper argues that with propagation of motion this is Markov once ``P >= N-1``:
the last ``N-1`` head actions *are* the pending register, and from a straight
start they also fix every joint angle.  This module checks that claim by exhaustive
enumeration, with no physics.

The "state" whose uniqueness we test is the full :class:`PropagationState`
(angles *and* pending changes): two states with equal angles but different
pending changes diverge at the next step, so an observation that cannot tell
them apart is not Markov.  :func:`markov_details` also reports the weaker
angles-only count.

The history at trial start is empty and grows to length ``P``; a history of
length ``k < P`` is its own observation (the encoder's sentinel code
``sum_{j<k} A^j + value``), so early steps are never confused with later ones.
Because observations depend on the history, not only the state, the search runs
over ``(state, last min(t, P) actions)`` pairs; truncation to ``P`` keeps it finite.

The tables of docs/markov_tables.md are :mod:`training.study.markov.tables`; the exact
row keys of the enumeration are :mod:`training.study.markov.packed_keys`.

Result (tests/test_markov.py): from a straight start the claim holds exactly when
the head angle is observed exactly; with 5° regions under the closed-last-region
convention (the encoder's) 20° and 25° share a region and it fails for every P.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Iterable, Sequence
from itertools import product

import numpy as np

from snake_bullet.errors import ConfigError, expected
from snake_bullet.propagation import PropagationState, ShapeGraph
from training.learner.config import TaskConfig
from training.learner.encoding import HistoryCodec, angle_region_edges, bin_index, bin_indices
from training.study.markov.packed_keys import add_new, pack, sorted_unique

#: The paper task's head actions and joint limit (``TaskConfig``'s defaults): the
#: claim under test is about that task.
ACTIONS: tuple[int, ...] = TaskConfig.actions_deg
LIMIT_DEG: int = TaskConfig.joint_limit_deg
#: Enumerate every in-limit grid start up to this many shapes, sample above it.
MAX_EXHAUSTIVE_STARTS = 20_000
#: docs/markov_tables.md covers N = 2..this, with P up to N + 1.
TABLE_MAX_UNITS = 15
DEFAULT_SAMPLES = 1024


def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ConfigError(expected(name, f"an integer >= {minimum}", value))
    return int(value)


def angle_bin(theta_deg: float, bin_deg: float, limit_deg: float = LIMIT_DEG) -> int:
    """Index of the angle region holding ``theta_deg``: the encoder's :func:`bin_index`
    over :func:`~training.learner.encoding.angle_region_edges`.

    A width at or below the action step (5°) means the *exact* head angle: every grid
    angle is its own region, as the paper's "p >= N-1" statement assumes.  Wider
    regions start at ``-limit``, each half-open ``[lo, hi)`` except the last, which is
    closed ``[lo, limit]`` (the learner's edge convention).  On the 5° grid with ±25°,
    10° regions are {-25,-20} {-15,-10} {-5,0} {5,10} {15,20,25}: the paper's bins.
    """
    if isinstance(bin_deg, bool) or not isinstance(bin_deg, int | float) or not bin_deg > 0:
        raise ConfigError(expected("angle bin width (deg)", "a number > 0", bin_deg))
    if not -limit_deg <= theta_deg <= limit_deg:
        raise ConfigError(expected("joint angle (deg)", f"within ±{limit_deg}", theta_deg))
    return bin_index(_angle_edges(bin_deg, limit_deg), theta_deg)


def _angle_edges(bin_deg: float, limit_deg: float) -> tuple[float, ...]:
    return angle_region_edges(bin_deg, limit_deg, math.gcd(*ACTIONS))


def _history_codes(past: int, n_actions: int) -> tuple[list[int], int]:
    """The encoder's sentinel offsets ``sum_{j<k} A^j`` for k = 0..P, and the full-history
    modulus A^P (:class:`~training.learner.encoding.HistoryCodec`'s, as the enumeration
    uses them)."""
    codec = HistoryCodec(n_actions, past)
    return list(codec.offsets), codec.modulus


def _reach(graph: ShapeGraph, roots: Iterable[int], past: int) -> set[tuple[int, int, int]]:
    """Every reachable ``(state id, history length k, history value)``, breadth-first.

    The value packs the last ``k`` action indices newest first as base-``A``
    digits (digit 0 = newest), so appending an action and dropping the oldest is
    one multiply-add and a modulo.
    """
    n_actions = len(graph.actions)
    _, full = _history_codes(past, n_actions)
    seen: set[tuple[int, int, int]] = set()
    frontier: deque[tuple[int, int, int]] = deque()
    for root in roots:
        node = (root, 0, 0)
        if node not in seen:
            seen.add(node)
            frontier.append(node)
    while frontier:
        state, k, value = frontier.popleft()
        row = graph.successors(state)
        grow = k < past
        nk = k + 1 if grow else k
        for action, succ in enumerate(row):
            if succ < 0:
                continue
            nv = action + n_actions * value
            if not grow:
                nv %= full
            node = (succ, nk, nv)
            if node not in seen:
                seen.add(node)
                frontier.append(node)
    return seen


def _decode(k: int, value: int, n_actions: int) -> tuple[int, ...]:
    """The history's actions newest first (the codec's :meth:`HistoryCodec.recent`)."""
    return HistoryCodec(n_actions, k).recent(k, value)


def enumerate_histories(
    units: int,
    past: int,
    actions: Sequence[int] = ACTIONS,
    limit_deg: int = LIMIT_DEG,
    initial: Sequence[int] | None = None,
) -> list[tuple[PropagationState, tuple[int, ...]]]:
    """Every reachable ``(state, history)``; the history is action indices, newest first.

    The observation of a pair is ``(angle_bin(state.angles[0]), history)``.
    """
    units = _check_int("units", units, 1)
    past = _check_int("past", past, 0)
    check_memory(units, past)
    shape = (0,) * units if initial is None else tuple(initial)
    if len(shape) != units:
        raise ConfigError(expected("initial shape length", f"{units} angles", shape))
    if tuple(actions) == ACTIONS and limit_deg == LIMIT_DEG:
        check_size(units, past, [shape], "given")
    graph = ShapeGraph(shape, actions, limit_deg)
    n_actions = len(graph.actions)
    return [
        (graph.states[s], _decode(k, v, n_actions))
        for s, k, v in sorted(_reach(graph, [graph.root], past))
    ]


#: Refuse checks estimated above this many (state, history) pairs: about 100 bytes
#: each at the peak, so ~2 GB, and about a minute on one core.
MAX_ENUMERATED_PAIRS = 20_000_000
#: Most steps of memory, ``max(P, N - 1)``, the size estimate is asked about: a straight
#: start then has about 2^64 pairs, far over :data:`MAX_ENUMERATED_PAIRS`, and the estimate (a
#: product per lag for every trial length) still takes milliseconds; ``--past 10**9``
#: used to allocate its lag masks for minutes.
MAX_MEMORY = 64


def _lag_masks(
    starts: Sequence[Sequence[int]], memory: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per start: the head cell (on the grid, 0..2g), the joints' offsets from the head
    and, per lag 0..memory, the head cells that keep every joint the head's change of
    that lag has reached within the limits."""
    step = math.gcd(*ACTIONS)
    top = 2 * (LIMIT_DEG // step)
    cells = np.array([[a // step for a in s] for s in starts], dtype=np.int64) + top // 2
    offsets = cells - cells[:, :1]
    lags = np.minimum(np.arange(memory + 1), cells.shape[1] - 1)  # joints 1..lag+1
    low = -np.minimum.accumulate(offsets, axis=1)[:, lags]  # (starts, lags)
    high = top - np.maximum.accumulate(offsets, axis=1)[:, lags]
    grid = np.arange(top + 1)
    masks = (grid >= low[..., None]) & (grid <= high[..., None])  # (starts, lags, cells)
    return cells[:, 0], offsets, masks.astype(np.float64)


def estimated_pairs(
    units: int, past: int, starts: Sequence[Sequence[int]], cap: float = 1e18
) -> float:
    """How many ``(state, history)`` pairs the check enumerates, without enumerating.

    Under propagation joint ``i`` at step ``t`` is its start angle plus the head's
    total change up to step ``t-i+1``, so a trial is a ±1 walk of the head on the 5°
    grid where the position ``l`` steps back must keep joints ``1..l+1`` in limits.
    A trial of ``t < M = max(P, N-1)`` steps is its own pair (short histories, or a
    pending register still holding the start); from ``t = M`` on a pair is fixed by
    the start's joint offsets and the last ``M+1`` head positions.  So the count is
    the valid walks of every length ``< M`` from each start, plus, once per offset
    pattern, the valid ``M``-step windows: transfer-matrix products, float, saturating
    at ``cap``.  tests/test_markov.py checks it against the enumerated count.
    """
    memory = max(past, units - 1)
    heads, offsets, masks = _lag_masks(starts, memory)
    width = masks.shape[2]
    move = np.zeros((width, width))
    move[np.arange(width - 1), np.arange(1, width)] = 1.0
    move += move.T
    total = 0.0
    for length in range(memory):  # trials shorter than M: per start, all distinct
        walk = np.eye(width)[heads]
        for lag in range(length - 1, -1, -1):  # the oldest step first
            walk = np.minimum((walk @ move) * masks[:, lag], cap)
        count = float(walk.sum())
        total += count
        if count == 0 or total >= cap:
            break
    _, first = np.unique(offsets, axis=0, return_index=True)  # once per offset pattern
    window = masks[first, memory]
    for lag in range(memory - 1, -1, -1):
        window = np.minimum((window @ move) * masks[first, lag], cap)
    return min(total + float(window.sum()), cap)


def check_memory(units: int, past: int) -> None:
    """Refuse ``max(P, N - 1)`` over :data:`MAX_MEMORY` before any start is built."""
    if max(past, units - 1) > MAX_MEMORY:
        raise ConfigError(
            f"markov check N={units} P={past}: expected max(P, N - 1) <= {MAX_MEMORY} (a "
            f"straight start has about 2^{MAX_MEMORY} (state, history) pairs there, far more "
            f"than the {MAX_ENUMERATED_PAIRS:,} it can hold), got {max(past, units - 1):,}"
        )


def check_size(units: int, past: int, starts: Sequence[Sequence[int]], initial: str) -> float:
    """Refuse, before any enumeration, a check estimated above
    :data:`MAX_ENUMERATED_PAIRS` pairs."""
    check_memory(units, past)
    size = estimated_pairs(units, past, starts, cap=1e300)
    if size > MAX_ENUMERATED_PAIRS:
        raise ConfigError(
            f"markov check N={units} P={past} ({initial} start) would enumerate about "
            f"{size:.2g} (state, history) pairs, more than the {MAX_ENUMERATED_PAIRS:,} it can "
            "hold in memory; reduce N or P (a straight start needs about 2^max(P, N-1))"
        )
    return size


def _starts(
    units: int, initial: str, rng: np.random.Generator | None, samples: int, limit_deg: int
) -> list[tuple[int, ...]]:
    if initial == "straight":
        return [(0,) * units]
    if initial != "random":
        raise ConfigError(expected("initial shape", "'straight' or 'random'", initial))
    step = math.gcd(*ACTIONS)
    grid = list(range(-(limit_deg // step) * step, limit_deg + 1, step))
    if len(grid) ** units <= MAX_EXHAUSTIVE_STARTS:
        return list(product(grid, repeat=units))
    gen = rng if rng is not None else np.random.default_rng(0)
    picks = gen.integers(0, len(grid), size=(samples, units))
    return sorted({tuple(grid[i] for i in row) for row in picks})


def _bins(theta: np.ndarray, bin_deg: float, limit_deg: int) -> np.ndarray:
    """Vectorised :func:`angle_bin` (inputs already within the limit)."""
    return bin_indices(_angle_edges(bin_deg, limit_deg), theta)


def _count_python(
    starts: Sequence[Sequence[int]], past: int, bin_deg: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Reference engine: per-observation state and angle-shape counts via :func:`_reach`."""
    graph = ShapeGraph(starts[0], ACTIONS, LIMIT_DEG)
    roots = [graph.intern(PropagationState.initial(s)) for s in starts]
    nodes = _reach(graph, roots, past)
    offsets, full = _history_codes(past, len(ACTIONS))
    codes = offsets[-1] + full
    states: Counter[int] = Counter()
    shapes: dict[int, set[tuple[int, ...]]] = {}
    for s, k, v in nodes:
        angles = graph.states[s].angles
        obs = angle_bin(angles[0], bin_deg, LIMIT_DEG) * codes + offsets[k] + v
        states[obs] += 1  # nodes are distinct (state, history) pairs
        shapes.setdefault(obs, set()).add(angles)
    keys = sorted(states)
    return (
        np.array([states[o] for o in keys], dtype=np.int64),
        np.array([len(shapes[o]) for o in keys], dtype=np.int64),
        len(nodes),
    )


def _count_numpy(
    starts: Sequence[Sequence[int]], past: int, bin_deg: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Layered, vectorised version of :func:`_count_python`.

    Layers ``t < P`` need no de-duplication: their history is the whole trial, so
    equal histories from distinct starts end in distinct states.  From ``t = P``
    on, nodes are keyed ``(angles, pending entries older than P, history)`` -- the
    newer pending entries equal the history -- and de-duplicated against all
    earlier full-history nodes until no new one appears.
    """
    units = len(starts[0])
    n_actions = len(ACTIONS)
    step = math.gcd(*ACTIONS, *(a for s in starts for a in s))
    lo = -(LIMIT_DEG // step) * step
    base = 2 * (LIMIT_DEG // step) + 1
    pend_base = 2 * max(abs(a) for a in ACTIONS) // step + 1
    offsets, full = _history_codes(past, n_actions)
    codes = offsets[-1] + full
    n_bins = (
        2 * LIMIT_DEG + 1
        if bin_deg <= math.gcd(*ACTIONS)
        else max(1, math.ceil(2 * LIMIT_DEG / bin_deg))
    )
    deltas = np.array(ACTIONS, dtype=np.int8)
    ang = np.array(sorted(set(map(tuple, starts))), dtype=np.int8).reshape(-1, units)
    pend = np.zeros((len(ang), units - 1), dtype=np.int8)
    hist = np.zeros(len(ang), dtype=np.int64)
    # Observation of every node, and of every new (observation, angles) pair, per layer;
    # counted once at the end (a bincount per layer over all codes cost most of the time).
    node_obs: list[np.ndarray] = []
    pair_obs: list[np.ndarray] = []
    seen = seen_pairs = None
    k = 0
    while len(ang):
        obs = _bins(ang[:, 0].astype(np.int64), bin_deg, LIMIT_DEG) * codes + offsets[k] + hist
        if k == past:
            shape_cols = [((ang[:, j] - lo) // step, base) for j in range(units)]
            tail = (pend[:, past:] + step * (pend_base // 2)) // step
            tail_cols = [(tail[:, j], pend_base) for j in range(tail.shape[1])]
            key = pack([*shape_cols, *tail_cols, (hist, full)])
            seen, first = add_new(seen, *sorted_unique(key))
            ang, pend, hist, obs = ang[first], pend[first], hist[first], obs[first]
            shape_cols = [(c[first], r) for c, r in shape_cols]
            pair = pack([(obs, n_bins * codes), *shape_cols])
            seen_pairs, one = add_new(seen_pairs, *sorted_unique(pair))
            pair_obs.append(obs[one])
        else:  # distinct starts + equal history give distinct angles: no duplicates here
            pair_obs.append(obs)
        node_obs.append(obs)
        next_ang, next_pend, next_hist = [], [], []
        for index, delta in enumerate(deltas):
            changes = np.concatenate([np.full((len(ang), 1), delta, dtype=np.int8), pend], axis=1)
            after = ang + changes
            ok = np.all(np.abs(after) <= LIMIT_DEG, axis=1)
            next_ang.append(after[ok])
            next_pend.append(changes[ok, :-1])
            h = index + n_actions * hist[ok]
            next_hist.append(h % full if k == past else h)
        ang = np.concatenate(next_ang)
        pend = np.concatenate(next_pend)
        hist = np.concatenate(next_hist)
        k = min(k + 1, past)
    # Both come out sorted by observation code, and every observed code has a shape.
    _, states = np.unique(np.concatenate(node_obs), return_counts=True)
    _, shapes = np.unique(np.concatenate(pair_obs), return_counts=True)
    return states, shapes, int(sum(map(len, node_obs)))


def markov_details(
    units: int,
    past: int,
    angle_bin_deg: float = 10,
    initial: str = "straight",
    rng: np.random.Generator | None = None,
    samples: int = DEFAULT_SAMPLES,
) -> dict[str, int | float]:
    """:func:`markov_check` plus the counts behind it (angles-only aliasing, sizes)."""
    units = _check_int("units", units, 1)
    past = _check_int("past", past, 0)
    check_memory(units, past)
    samples = _check_int("samples", samples, 1)
    angle_bin(0, angle_bin_deg, LIMIT_DEG)  # validates the width
    if samples > MAX_ENUMERATED_PAIRS:  # each start is a pair: refuse before drawing them
        raise ConfigError(
            expected("samples", f"at most {MAX_ENUMERATED_PAIRS:,} random starts", samples)
        )
    starts = _starts(units, initial, rng, samples, LIMIT_DEG)
    check_size(units, past, starts, initial)
    states, shapes, nodes = _count_numpy(starts, past, angle_bin_deg)
    return {
        "units": units,
        "past": past,
        "angle_bin_deg": angle_bin_deg,
        "observations": len(states),
        "aliased_observations": int(np.count_nonzero(states > 1)),
        "max_shapes_per_observation": int(states.max()),
        "angle_aliased_observations": int(np.count_nonzero(shapes > 1)),
        "max_angle_shapes_per_observation": int(shapes.max()),
        "state_history_pairs": nodes,
        "initial_shapes": len(starts),
    }


def markov_check(
    units: int,
    past: int,
    angle_bin_deg: float = 10,
    initial: str = "straight",
    rng: np.random.Generator | None = None,
    samples: int = DEFAULT_SAMPLES,
) -> dict[str, int | float]:
    """Count observations that more than one full propagation state can produce.

    ``initial="straight"`` starts every trial from the zero shape.  The paper
    requires a fixed start; ``"random"`` models dropping that requirement as the
    union over starts: every in-limit shape on the 5° grid (pending register
    empty) when there are at most 20 000 of them (N <= 4), else ``samples``
    shapes drawn uniformly from that grid with ``rng`` (``default_rng(0)`` when
    None, never the global RNG; duplicates dropped).  A sample reaches a subset
    of the union, so above N = 4 every count is a lower bound.
    """
    d = markov_details(units, past, angle_bin_deg, initial, rng, samples)
    keys = (
        "units",
        "past",
        "angle_bin_deg",
        "observations",
        "aliased_observations",
        "max_shapes_per_observation",
    )
    return {k: d[k] for k in keys}
