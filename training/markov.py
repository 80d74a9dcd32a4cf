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

Result (tests/test_markov.py): from a straight start the claim holds exactly when
the head angle is observed exactly; with 5° regions under the closed-last-region
convention (the encoder's) 20° and 25° share a region and it fails for every P.
"""

from __future__ import annotations

import math
import sys
from collections import Counter, deque
from collections.abc import Iterable, Sequence
from itertools import product

import numpy as np

from snake_bullet.errors import ConfigError, expected
from snake_bullet.propagation import PropagationState, ShapeGraph
from training.config import TaskConfig
from training.encoding import HistoryCodec, angle_region_edges, bin_index, bin_indices

#: The paper task's head actions and joint limit (``TaskConfig``'s defaults): the
#: claim under test is about that task.
ACTIONS: tuple[int, ...] = TaskConfig.actions_deg
LIMIT_DEG: int = TaskConfig.joint_limit_deg
#: Enumerate every in-limit grid start up to this many shapes, sample above it.
MAX_EXHAUSTIVE_STARTS = 20_000
DEFAULT_SAMPLES = 1024


def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ConfigError(expected(name, f"an integer >= {minimum}", value))
    return int(value)


def angle_bin(theta_deg: float, bin_deg: float, limit_deg: float = LIMIT_DEG) -> int:
    """Index of the angle region holding ``theta_deg``: the encoder's :func:`bin_index`
    over :func:`~training.encoding.angle_region_edges`.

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
    modulus A^P (:class:`~training.encoding.HistoryCodec`'s, as the enumeration uses them)."""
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
    shape = (0,) * units if initial is None else tuple(initial)
    if len(shape) != units:
        raise ConfigError(expected("initial shape length", f"{units} angles", shape))
    graph = ShapeGraph(shape, actions, limit_deg)
    n_actions = len(graph.actions)
    return [
        (graph.states[s], _decode(k, v, n_actions))
        for s, k, v in sorted(_reach(graph, [graph.root], past))
    ]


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


def _sorted_unique(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted distinct values and one index of each (sort-based: numpy's hash path is slow)."""
    order = np.argsort(values, kind="stable")
    ordered = values[order]
    keep = np.ones(len(ordered), dtype=bool)
    keep[1:] = ordered[1:] != ordered[:-1]
    return ordered[keep], order[keep]


def _digits(columns: np.ndarray, base: int) -> np.ndarray:
    """Pack small non-negative integer columns into one int64 (column 0 least significant)."""
    code = np.zeros(len(columns), dtype=np.int64)
    for j in range(columns.shape[1] - 1, -1, -1):
        code = code * base + columns[:, j].astype(np.int64)
    return code


def _count_numpy(
    starts: Sequence[Sequence[int]], past: int, bin_deg: float
) -> tuple[np.ndarray, np.ndarray, int] | None:
    """Layered, vectorised version of :func:`_count_python` (None if keys overflow int64).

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
    older = max(0, units - 1 - past)
    offsets, full = _history_codes(past, n_actions)
    codes = offsets[-1] + full
    n_bins = (
        2 * LIMIT_DEG + 1
        if bin_deg <= math.gcd(*ACTIONS)
        else max(1, math.ceil(2 * LIMIT_DEG / bin_deg))
    )
    if (base**units * pend_base**older * full) >= 2**62 or n_bins * codes * base**units >= 2**62:
        return None
    deltas = np.array(ACTIONS, dtype=np.int8)
    ang = np.array(sorted(set(map(tuple, starts))), dtype=np.int8).reshape(-1, units)
    pend = np.zeros((len(ang), units - 1), dtype=np.int8)
    hist = np.zeros(len(ang), dtype=np.int64)
    states = np.zeros(n_bins * codes, dtype=np.int64)
    shapes = np.zeros_like(states)
    seen = np.empty(0, dtype=np.int64)
    seen_pairs = np.empty(0, dtype=np.int64)
    nodes = 0
    k = 0
    while len(ang):
        obs = _bins(ang[:, 0].astype(np.int64), bin_deg, LIMIT_DEG) * codes + offsets[k] + hist
        if k == past:
            shape_code = _digits((ang - lo) // step, base)
            tail = (pend[:, past:] + step * (pend_base // 2)) // step
            key = (shape_code * pend_base**older + _digits(tail, pend_base)) * full + hist
            key, first = _sorted_unique(key)
            fresh = ~np.isin(key, seen, assume_unique=True)
            first = first[fresh]
            ang, pend, hist, obs = ang[first], pend[first], hist[first], obs[first]
            pair = obs * base**units + shape_code[first]
            seen = np.sort(np.concatenate([seen, key[fresh]]))
            pair = np.sort(pair)
            keep = np.ones(len(pair), dtype=bool)
            keep[1:] = pair[1:] != pair[:-1]
            pair = pair[keep]
            pair = pair[~np.isin(pair, seen_pairs, assume_unique=True)]
            seen_pairs = np.sort(np.concatenate([seen_pairs, pair]))
            shapes += np.bincount(pair // base**units, minlength=len(shapes))
        else:  # distinct starts + equal history give distinct angles: no duplicates here
            shapes += np.bincount(obs, minlength=len(shapes))
        nodes += len(ang)
        states += np.bincount(obs, minlength=len(states))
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
    hit = states > 0
    return states[hit], shapes[hit], nodes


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
    samples = _check_int("samples", samples, 1)
    angle_bin(0, angle_bin_deg, LIMIT_DEG)  # validates the width
    starts = _starts(units, initial, rng, samples, LIMIT_DEG)
    counted = _count_numpy(starts, past, angle_bin_deg)
    if counted is None:
        counted = _count_python(starts, past, angle_bin_deg)
    states, shapes, nodes = counted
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


def _table(title: str, units: Sequence[int], pasts: Sequence[int], **kwargs: object) -> list[str]:
    lines = [f"### {title}", "", "| N \\ P | " + " | ".join(str(p) for p in pasts) + " |"]
    lines.append("|---|" + "---|" * len(pasts))
    for n in units:
        results = [markov_check(n, p, **kwargs) for p in pasts]  # type: ignore[arg-type]
        cells = [f"{r['aliased_observations']}/{r['observations']}" for r in results]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def tables_markdown() -> str:
    """The aliasing tables in docs/markov_tables.md (``python -m training.markov``)."""
    units, pasts = range(2, 10), range(11)
    out = [
        "# Markov (aliasing) check tables",
        "",
        "Regenerate: `PYTHONPATH=. python -m training.markov > docs/markov_tables.md`",
        "",
        "Cells: `aliased_observations/observations`.  An observation is (head-angle",
        "region, last min(t, P) actions); it is aliased when more than one full",
        "propagation state (angles + pending changes) can produce it.  0 = Markov.",
        "Joint limit ±25°, actions ±5°.  A region width at or below the 5° action step",
        "(5° and 1° alike) is the exact head angle; wider regions follow the learner's",
        "numpy.histogram convention (last region closed).  Random starts: all 11^N grid",
        f"shapes for N <= 4, else {DEFAULT_SAMPLES} shapes drawn with default_rng(0) (a",
        "lower bound: with all starts every observation is aliased for N >= 2 and",
        "P <= N + 8, because the tail joint moves less than 50° within the history, so",
        "its start angle can be shifted by 5° without changing the observation).",
        "",
    ]
    out += _table("Exact head angle (1° regions), straight start", units, pasts, angle_bin_deg=1)
    out += _table("5° regions, straight start", units, pasts, angle_bin_deg=5)
    out += _table("10° regions, straight start", units, pasts, angle_bin_deg=10)
    out += _table("5° regions, random start", units, pasts, angle_bin_deg=5, initial="random")
    out += _table(
        "Exact head angle (1° regions), random start",
        units,
        pasts,
        angle_bin_deg=1,
        initial="random",
    )
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(tables_markdown())
