"""Propagation of motion, eqs. (3)–(5) of the paper.

Only the head joint is driven: each control step its target changes by an
action Δθ1.  Joint ``n`` then takes the change that joint ``n-1`` made one step
earlier, ``Δθn(ti) = Δθn−1(ti−1)``.  The register therefore holds the commanded
joint angles *and* the last ``N-1`` head changes that are still travelling down
the body.  From a straight start this reduces to eq. (6), ``θn(ti) =
θ1(ti−n+1)``; from any other start the two differ, which is why the pending
changes are part of the state.

Angles are integers in degrees.  With integer actions every commanded angle is
exactly on the action grid, so shapes can be used as exact dictionary keys (the
primitive cache, the Markov check) and binned without tracking noise.

Feasibility: :func:`count_reachable` gives the number of states and of distinct
``(shape, target)`` pairs a straight start reaches, in closed form (walk counts on the
head-angle grid), without expanding the graph; N = 15 has 213,588 pairs, N = 100 about
4e29.  :meth:`ShapeGraph.expand_all` uses it to refuse at once a graph that cannot be
held in memory (more than :data:`MAX_STATES` states) instead of expanding forever.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from snake_bullet.errors import ConfigError, expected

#: Largest graph :meth:`ShapeGraph.expand_all` builds by default: from straight, N = 18
#: has 797,125 states and N = 19 1,542,841 (:func:`count_reachable`); a state costs
#: about half a kilobyte.
MAX_STATES = 1_000_000
#: Most control steps (0.5 s each) of one trial or rollout: ``task.max_steps``, the env's
#: ``max_episode_steps`` and a rollout's action string.  250 times the paper task's cap
#: of 400; a 100,000-step trial is under a second compiled, minutes of full physics.
MAX_STEPS = 100_000


@dataclass(frozen=True, slots=True)
class PropagationState:
    """Commanded joint angles (joint 1 first) and the head changes still in flight.

    ``pending[k]`` is the change joint ``k+2`` takes at the next step; it was
    the head's change ``k+1`` steps ago (0 before the start).
    """

    angles: tuple[int, ...]
    pending: tuple[int, ...]

    @classmethod
    def initial(cls, angles: Sequence[int]) -> PropagationState:
        """The state at the start of a trial: a given shape with nothing in flight."""
        shape = tuple(int(a) for a in angles)
        if not shape:
            raise ConfigError(expected("initial shape", "at least one joint angle", shape))
        return cls(shape, (0,) * (len(shape) - 1))

    @property
    def units(self) -> int:
        return len(self.angles)


def propagate(state: PropagationState, delta: int) -> PropagationState:
    """Apply one head action; every joint takes its predecessor's previous change."""
    changes = (int(delta), *state.pending)
    angles = tuple(a + c for a, c in zip(state.angles, changes, strict=True))
    return PropagationState(angles, changes[:-1])


def within_limit(angles: Sequence[int], limit_deg: int) -> bool:
    """True when every commanded angle lies in the closed interval ±limit."""
    return all(-limit_deg <= a <= limit_deg for a in angles)


def count_reachable(units: int, actions: Sequence[int], limit_deg: int) -> tuple[int, int]:
    """``(states, pairs)`` that a straight start reaches, without expanding the graph.

    From straight, a state is the window of the last ``units`` head angles (newest
    first) and is determined by its angles.  Either the whole window lies after the
    start (any walk of ``units − 1`` in-limit steps: all head angles reachable from 0
    can start one), or the last ``j < units − 1`` steps are a walk from 0 and the rest
    of the window is the zeros before the start; with a 0 action those are walks too.
    Each state has one pair per in-limit action, i.e. per walk one step longer.  Cost:
    O(units × grid × actions) big-integer additions.
    """
    steps = sorted({int(a) for a in actions})
    limit = int(limit_deg)
    levels, frontier = {0}, [0]
    while frontier:
        value = frontier.pop()
        for delta in steps:
            after = value + delta
            if -limit <= after <= limit and after not in levels:
                levels.add(after)
                frontier.append(after)
    grid = sorted(levels)

    def walks(length: int, start: int | None = None) -> int:
        counts = {g: 1 if start is None or g == start else 0 for g in grid}
        for _ in range(length):
            counts = {g: sum(counts.get(g - d, 0) for d in steps) for g in grid}
        return sum(counts.values())

    states, pairs = walks(units - 1), walks(units)
    if 0 not in steps:
        states += sum(walks(j, start=0) for j in range(units - 1))
        pairs += sum(walks(j + 1, start=0) for j in range(units - 1))
    return states, pairs


class Propagation:
    """The shift register as a small mutable controller (rollouts, the env)."""

    def __init__(self, initial_angles: Sequence[int]) -> None:
        self._initial = PropagationState.initial(initial_angles)
        self.state = self._initial

    def reset(self) -> PropagationState:
        self.state = self._initial
        return self.state

    def step(self, delta: int) -> tuple[int, ...]:
        """Advance one control step and return the new joint targets (degrees)."""
        self.state = propagate(self.state, delta)
        return self.state.angles

    @property
    def angles(self) -> tuple[int, ...]:
        return self.state.angles


class ShapeGraph:
    """Interned propagation states with their action transitions.

    Node ids are dense integers in first-visit order, so the learner's hot loop
    and the primitive cache index plain lists instead of hashing tuples.  A
    transition that would take any joint outside ``±limit_deg`` is recorded as
    ``-1``: it ends the trial and needs no physics.
    """

    def __init__(
        self, initial_angles: Sequence[int], actions: Sequence[int], limit_deg: int
    ) -> None:
        self.actions = tuple(int(a) for a in actions)
        self.limit_deg = int(limit_deg)
        initial = PropagationState.initial(initial_angles)
        if not within_limit(initial.angles, self.limit_deg):
            raise ConfigError(
                expected("initial shape", f"angles within ±{self.limit_deg}°", initial.angles)
            )
        self.states: list[PropagationState] = []
        self.index: dict[PropagationState, int] = {}
        self.next: list[list[int] | None] = []
        self.root = self.intern(initial)

    def __len__(self) -> int:
        return len(self.states)

    def intern(self, state: PropagationState) -> int:
        node = self.index.get(state)
        if node is None:
            node = len(self.states)
            self.index[state] = node
            self.states.append(state)
            self.next.append(None)
        return node

    def successors(self, node: int) -> list[int]:
        """Successor ids per action (``-1`` where the limit breaks), computed once."""
        row = self.next[node]
        if row is None:
            row = []
            for delta in self.actions:
                after = propagate(self.states[node], delta)
                row.append(self.intern(after) if within_limit(after.angles, self.limit_deg) else -1)
            self.next[node] = row
        return row

    def expand_all(self, max_nodes: int | None = MAX_STATES) -> int:
        """Breadth-first closure of every state reachable within the limits.

        More than ``max_nodes`` states (``None``: no limit) is refused; from a straight
        start the refusal comes at once, from :func:`count_reachable`.
        """
        root = self.states[self.root]
        if max_nodes is not None and not any(root.angles) and not any(root.pending):
            count = count_reachable(root.units, self.actions, self.limit_deg)[0]
            if count > max_nodes:
                raise ConfigError(
                    f"the propagation graph for {root.units} units has {count:,} reachable "
                    f"states (at most {max_nodes:,} can be expanded); use fewer units"
                )
        frontier = deque([self.root])
        seen = {self.root}
        while frontier:
            node = frontier.popleft()
            for succ in self.successors(node):
                if succ >= 0 and succ not in seen:
                    seen.add(succ)
                    frontier.append(succ)
                    if max_nodes is not None and len(seen) > max_nodes:
                        raise ConfigError(
                            expected("reachable shape count", f"at most {max_nodes}", len(seen))
                        )
        return len(seen)

    def edges(self) -> Iterator[tuple[int, int, int]]:
        """``(node, action_index, successor)`` for every expanded in-limit transition."""
        for node, row in enumerate(self.next):
            if row is None:
                continue
            for action, succ in enumerate(row):
                if succ >= 0:
                    yield node, action, succ


def reachable_pair_count(
    initial: Sequence[int], actions: Sequence[int], limit_deg: int
) -> int | None:
    """The number of distinct in-limit ``(shape, target)`` steps reachable from
    ``initial``: the primitives a cache of this body and task can ever need.

    Exact and in closed form from a straight start (:func:`count_reachable`), in
    milliseconds for any N; ``None`` from any other start, whose count needs the graph
    (:func:`reachable_pairs`, bounded by ``ShapeGraph.expand_all``'s state limit).

    Not the Markov check's pair count (``training.study.markov.check.estimated_pairs``): that
    counts ``(propagation state, action history)`` pairs, which grow with the memory p
    as well as with N, and says how big the aliasing enumeration is, not how much
    physics there is to simulate.
    """
    if not initial or any(a != 0 for a in initial):
        return None
    return count_reachable(len(initial), actions, limit_deg)[1]


def reachable_pairs(graph: ShapeGraph) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """Every in-limit ``(shape, target)`` step reachable from the graph's root, sorted:
    the pairs that :func:`reachable_pair_count` counts, enumerated."""
    graph.expand_all()
    pairs = {(graph.states[n].angles, graph.states[s].angles) for n, _, s in graph.edges()}
    return sorted(pairs)


def parse_action_string(text: str, actions: Sequence[int] = (-5, 5)) -> list[int]:
    """Map a ``+``/``-`` string to action indices (``-`` is index 0, ``+`` index 1)."""
    if len(actions) != 2:
        raise ConfigError(expected("action set for +/- strings", "exactly two actions", actions))
    if len(text) > MAX_STEPS:
        raise ConfigError(expected("action string", f"at most {MAX_STEPS:,} actions", len(text)))
    bad = sorted({ch for ch in text if ch not in "+-"})
    if bad:
        raise ConfigError(expected("action string", "only '+' and '-' characters", "".join(bad)))
    return [1 if ch == "+" else 0 for ch in text]
