"""Propagation's refusals and graph walks at their edges (snake_bullet/propagation.py):
each refusal's exact line, the action string at its length cap, the breadth-first closure
from a bent start under a node cap, the edges of a partly expanded graph, and the
closed-form pair count.  Written for the survivors of ``benchmarks/mutants.sh`` on the
module (docs/reliability.md#mutation-testing)."""

from __future__ import annotations

import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.propagation import (
    MAX_STEPS,
    PropagationState,
    ShapeGraph,
    count_reachable,
    parse_action_string,
    reachable_pair_count,
)


@pytest.mark.parametrize(
    ("make", "line"),
    [
        (
            lambda: PropagationState.initial([]),
            "initial shape: expected at least one joint angle, got ()",
        ),
        (
            lambda: ShapeGraph((30, 0, 0), (-5, 5), 25),
            "initial shape: expected angles within ±25°, got (30, 0, 0)",
        ),
        (
            lambda: parse_action_string("+-", (-5, 5, 10)),
            "action set for +/- strings: expected exactly two actions, got (-5, 5, 10)",
        ),
        (
            lambda: parse_action_string("+" * (MAX_STEPS + 1)),
            "action string: expected at most 100,000 actions, got 100001",
        ),
        (
            lambda: parse_action_string("+x-a+"),
            "action string: expected only '+' and '-' characters, got 'ax'",
        ),
        (  # an X: mutmut's string mutant turns "+-" into "XX+-XX"
            lambda: parse_action_string("+X-"),
            "action string: expected only '+' and '-' characters, got 'X'",
        ),
        (
            lambda: ShapeGraph((5, 0, 0), (-5, 5), 25).expand_all(max_nodes=3),
            "reachable shape count: expected at most 3, got 4",
        ),
    ],
    ids=["empty-shape", "bent-past-limit", "three-actions", "too-long", "bad-chars", "X", "cap"],
)
def test_each_refusal_is_its_exact_line(make, line):
    """Mutations killed: every message argument replaced, dropped or re-cased; from a bent
    start, the straight-start shortcut taken (``and`` as ``or``) or the node cap ignored
    (``max_nodes is not None`` as ``is None``)."""
    with pytest.raises(ConfigError) as info:
        make()
    assert str(info.value) == line


def test_an_action_string_at_its_cap_is_parsed():
    """Mutations killed: ``len(text) > MAX_STEPS`` as ``>=``, and the ``+`` / ``-`` map."""
    assert parse_action_string("+" * MAX_STEPS) == [1] * MAX_STEPS
    assert parse_action_string("+--+", (-5, 10)) == [1, 0, 0, 1]


def test_expand_all_without_a_cap_from_straight_is_the_closed_form():
    """Mutation killed: ``max_nodes is not None and ...`` as ``or`` (compares with None)."""
    graph = ShapeGraph((0, 0, 0), (-5, 5), 25)
    assert graph.expand_all(max_nodes=None) == count_reachable(3, (-5, 5), 25)[0] == len(graph)


def test_the_edges_of_a_partly_expanded_graph_skip_only_the_unexpanded_nodes():
    """Node 1 is interned but not expanded, node 2 is: its edges still count.  Mutation
    killed: ``continue`` past an unexpanded node as ``break``."""
    graph = ShapeGraph((0, 0, 0), (-5, 5), 25)
    first = graph.successors(0)
    assert first == [1, 2]
    second = graph.successors(2)
    assert graph.next[1] is None
    assert list(graph.edges()) == [(0, 0, 1), (0, 1, 2), *((2, a, s) for a, s in enumerate(second))]


@pytest.mark.parametrize(("units", "limit"), [(1, 25), (3, 25), (4, 10)])
def test_the_pair_count_from_straight_is_the_graphs_and_none_from_a_bent_start(units, limit):
    """Mutations killed: each part of ``not initial or any(a != 0 ...)`` changed, each
    argument of the closed form dropped or replaced, and ``[1]`` as ``[2]``."""
    graph = ShapeGraph((0,) * units, (-5, 5), limit)
    graph.expand_all()
    assert reachable_pair_count((0,) * units, (-5, 5), limit) == len(list(graph.edges()))
    assert reachable_pair_count((5,) + (0,) * (units - 1), (-5, 5), limit) is None
    assert reachable_pair_count((), (-5, 5), limit) is None
