"""Propagation of motion, eqs. (3)–(6): the shift register and its shape graph."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.propagation import (
    MAX_STATES,
    Propagation,
    PropagationState,
    ShapeGraph,
    count_reachable,
    parse_action_string,
    propagate,
    reachable_pairs,
    within_limit,
)

ACTIONS = (-5, 5)
LIMIT = 25


def _random_walk(units: int, steps: int, seed: int, initial=None, head_limit: int = LIMIT):
    """Head changes chosen at random among the in-limit actions; returns (deltas, shapes).

    ``head_limit`` keeps the head within a narrower band, so that a bent start
    (whose joints keep their offsets to the head) never reaches a dead end.
    """
    rng = np.random.Generator(np.random.PCG64(seed))
    prop = Propagation(initial if initial is not None else (0,) * units)
    deltas, shapes = [], [prop.angles]
    for _ in range(steps):
        options = [
            d
            for d in ACTIONS
            if within_limit(propagate(prop.state, d).angles, LIMIT)
            and abs(prop.angles[0] + d) <= head_limit
        ]
        delta = int(options[rng.integers(len(options))])
        deltas.append(delta)
        shapes.append(prop.step(delta))
    return deltas, shapes


@pytest.mark.parametrize("units", [1, 2, 3, 9])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eq6_joint_n_is_the_head_angle_n_minus_1_steps_earlier(units, seed):
    _, shapes = _random_walk(units, 200, seed)
    head = [shape[0] for shape in shapes]
    for t, shape in enumerate(shapes):
        for n in range(1, units + 1):
            earlier = t - (n - 1)
            assert shape[n - 1] == (head[earlier] if earlier >= 0 else 0), (t, n)
        assert within_limit(shape, LIMIT)


@pytest.mark.parametrize("units", [1, 2, 3, 9])
@pytest.mark.parametrize("seed", [0, 3])
def test_eq5_from_a_bent_start_joint_n_repeats_the_head_change(units, seed):
    """Δθn(t) = Δθ1(t−n+1), 0 before the start; eq. (6) does *not* hold here."""
    initial = tuple([5, 0, -5, 0, 5, 10, -5, 0, 5][:units])  # offsets to the head <= 10
    deltas, shapes = _random_walk(units, 150, seed, initial, head_limit=15)
    assert shapes[0] == initial
    for t in range(1, len(shapes)):
        for n in range(1, units + 1):
            earlier = t - (n - 1)  # the step index of the head change joint n repeats
            expected = deltas[earlier - 1] if earlier >= 1 else 0
            assert shapes[t][n - 1] - shapes[t - 1][n - 1] == expected, (t, n)
    if units > 1:  # the bent start keeps its offsets: θn ≠ θ1 delayed in general
        t = len(shapes) - 1
        assert shapes[t][1] - shapes[t - 1][0] == initial[1] - initial[0]


def test_propagate_shifts_pending_changes():
    state = PropagationState.initial((0, 0, 0))
    assert state.pending == (0, 0)
    state = propagate(state, 5)
    assert state == PropagationState((5, 0, 0), (5, 0))
    state = propagate(state, -5)
    assert state == PropagationState((0, 5, 0), (-5, 5))
    state = propagate(state, -5)
    assert state == PropagationState((-5, 0, 5), (-5, -5))


def test_propagation_reset_and_empty_shape():
    prop = Propagation((5, 0))
    assert prop.step(5) == (10, 0)  # joint 2 takes the head's change one step later
    assert prop.step(5) == (15, 5)
    assert prop.reset() == PropagationState((5, 0), (0,))
    with pytest.raises(ConfigError):
        PropagationState.initial(())


def test_within_limit_is_closed():
    assert within_limit((25, -25, 0), 25)
    assert not within_limit((26, 0), 25)
    assert not within_limit((0, -30), 25)


# -- ShapeGraph ---------------------------------------------------------------------------
@pytest.mark.parametrize("units", [1, 2, 3, 5])
@pytest.mark.parametrize("initial", ["straight", "bent"])
def test_graph_marks_limit_breaking_actions(units, initial):
    shape = (0,) * units if initial == "straight" else tuple([20, 25, -10, 0, 5][:units])
    graph = ShapeGraph(shape, ACTIONS, LIMIT)
    graph.expand_all()
    broken = 0
    for node, state in enumerate(graph.states):
        for action, succ in enumerate(graph.successors(node)):
            after = propagate(state, ACTIONS[action])
            if within_limit(after.angles, LIMIT):
                assert succ >= 0 and graph.states[succ] == after
            else:
                assert succ == -1
                broken += 1
    assert broken > 0  # every walk eventually meets a limit
    assert graph.index == {s: i for i, s in enumerate(graph.states)}  # interned, dense ids


def test_graph_ids_are_stable_and_root_is_zero():
    a, b = ShapeGraph((0, 0, 0), ACTIONS, LIMIT), ShapeGraph((0, 0, 0), ACTIONS, LIMIT)
    assert a.root == 0
    a.expand_all()
    b.expand_all()
    assert a.states == b.states
    assert sorted(a.edges()) == sorted(b.edges())


def _independent_count(units: int, step: int = 5, limit: int = LIMIT) -> int:
    """Reachable states from straight, counted without the register.

    A state is the window of the last N head angles (newest first).  Either the
    whole window is after the start (any ±step walk within the limits), or the
    walk of the last j < N−1 steps starts at 0 and the rest of the window is the
    zeros before the start.
    """
    k = limit // step
    grid = range(-k, k + 1)

    def walks(length: int, start=None) -> int:  # walks of ``length`` steps
        counts = {g: (1 if start is None or g == start else 0) for g in grid}
        for _ in range(length):
            counts = {g: counts.get(g - 1, 0) + counts.get(g + 1, 0) for g in grid}
        return sum(counts.values())

    return walks(units - 1) + sum(walks(j, start=0) for j in range(units - 1))


@pytest.mark.parametrize("units", range(1, 10))
def test_reachable_counts_match_an_independent_count(units):
    graph = ShapeGraph((0,) * units, ACTIONS, LIMIT)
    assert graph.expand_all() == _independent_count(units) == len(graph)


@pytest.mark.parametrize(("units", "count"), [(1, 11), (2, 21), (3, 41), (5, 153), (9, 2131)])
def test_reachable_counts_regression(units, count):
    assert ShapeGraph((0,) * units, ACTIONS, LIMIT).expand_all() == count


@pytest.mark.parametrize("units", [3, 5, 9])
def test_reachable_shapes_are_smooth(units):
    """From straight, every reachable shape is within ±25° and consecutive joints differ by ≤ 5°."""
    graph = ShapeGraph((0,) * units, ACTIONS, LIMIT)
    graph.expand_all()
    for state in graph.states:
        assert within_limit(state.angles, LIMIT)
        assert all(abs(a - b) <= 5 for a, b in itertools.pairwise(state.angles))
        assert all(a % 5 == 0 for a in state.angles)
        assert all(abs(c) in (0, 5) for c in state.pending)


def test_expand_all_max_nodes():
    graph = ShapeGraph((0,) * 5, ACTIONS, LIMIT)
    with pytest.raises(ConfigError, match="at most 100"):
        graph.expand_all(max_nodes=100)
    assert ShapeGraph((0,) * 5, ACTIONS, LIMIT).expand_all(max_nodes=153) == 153


@pytest.mark.parametrize("actions", [(-5, 5), (-5, 0, 5), (-10, -5, 5, 10), (5,), (-10, 5)])
@pytest.mark.parametrize("limit", [25, 15])
@pytest.mark.parametrize("units", [1, 2, 3, 6])
def test_count_reachable_matches_the_expansion(actions, limit, units):
    graph = ShapeGraph((0,) * units, actions, limit)
    states = graph.expand_all()
    assert count_reachable(units, actions, limit) == (states, len(reachable_pairs(graph)))


@pytest.mark.parametrize(
    ("units", "pairs"),
    [(9, 4108), (11, 15334), (13, 57230), (15, 213588), (17, 797124)],
)
def test_count_reachable_regression(units, pairs):
    """The pair counts that `reachable_pairs` gave for these N (issue 10's table)."""
    assert count_reachable(units, ACTIONS, LIMIT)[1] == pairs


def test_an_unexpandable_graph_is_refused_at_once():
    """N = 100 has ~2e29 states: refused before a single expansion (it looped forever)."""
    graph = ShapeGraph((0,) * 100, ACTIONS, LIMIT)
    with pytest.raises(ConfigError, match=r"100 units has .* reachable states"):
        graph.expand_all()
    assert len(graph) == 1 and graph.next == [None]
    with pytest.raises(ConfigError, match="at most 1,000,000"):
        reachable_pairs(ShapeGraph((0,) * 19, ACTIONS, LIMIT))
    assert count_reachable(18, ACTIONS, LIMIT)[0] <= MAX_STATES


def test_graph_refuses_an_out_of_limit_start():
    with pytest.raises(ConfigError):
        ShapeGraph((30, 0), ACTIONS, LIMIT)


# -- action strings -----------------------------------------------------------------------
def test_parse_action_string():
    assert parse_action_string("+-+") == [1, 0, 1]
    assert parse_action_string("") == []
    assert parse_action_string("----") == [0, 0, 0, 0]


@pytest.mark.parametrize("text", ["+x-", "+ -", "0", "++*", "+-\n"])
def test_parse_action_string_rejects_other_characters(text):
    with pytest.raises(ConfigError, match="only"):
        parse_action_string(text)


def test_parse_action_string_needs_two_actions():
    with pytest.raises(ConfigError):
        parse_action_string("+-", actions=(-5, 0, 5))
