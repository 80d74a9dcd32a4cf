"""Simulation backends behind one interface: ``full`` PyBullet and the ``cached`` memo.

The learner asks ``transition(node, action)`` for the head-frame displacement of
one control step from the propagation state ``node`` (a :class:`ShapeGraph`
id), and calls ``begin_trial()`` at every reset.  It never imports pybullet, so
both backends are interchangeable and training tests run on the memo.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from snake_bullet.errors import ConfigError, expected
from snake_bullet.physics import PhysicsConfig
from snake_bullet.poses import Pose, relative
from snake_bullet.primitives import Key, PrimitiveCache
from snake_bullet.propagation import ShapeGraph
from snake_bullet.unit import UnitSpec

BACKENDS = ("cached", "full")


class Backend(Protocol):
    name: str

    def begin_trial(self) -> None: ...

    def transition(self, node: int, action: int) -> Pose: ...

    def close(self) -> None: ...


class CachedBackend:
    """Displacements from the primitive memo, resolved once per (node, action)."""

    name = "cached"

    def __init__(self, cache: PrimitiveCache, graph: ShapeGraph) -> None:
        self.cache, self.graph = cache, graph
        #: (node * n_actions + action) -> displacement; the trainer reads it directly.
        self.memo: dict[int, Pose] = {}
        self._actions = len(graph.actions)

    def begin_trial(self) -> None:
        return None

    def transition(self, node: int, action: int) -> Pose:
        key = node * self._actions + action
        delta = self.memo.get(key)
        if delta is None:
            succ = self.graph.successors(node)[action]
            delta = self.cache.get(self.graph.states[node].angles, self.graph.states[succ].angles)
            self.memo[key] = delta
        return delta

    def close(self) -> None:
        self.cache.save()
        self.cache.close()


class FullBackend:
    """Continuous PyBullet simulation; one world, reset to the start at every trial."""

    name = "full"

    def __init__(
        self, spec: UnitSpec, units: int, physics: PhysicsConfig, graph: ShapeGraph, start: Pose
    ) -> None:
        from snake_bullet.world import World

        self.graph, self.start = graph, start
        self.world = World(units, spec, physics, start, graph.states[graph.root].angles)

    def begin_trial(self) -> None:
        self.world.reset(self.start, self.graph.states[self.graph.root].angles)

    def transition(self, node: int, action: int) -> Pose:
        succ = self.graph.successors(node)[action]
        before = self.world.head_pose()
        self.world.step(self.graph.states[succ].angles)
        return relative(before, self.world.head_pose())

    def close(self) -> None:
        self.world.close()


def reachable_pairs(graph: ShapeGraph) -> list[Key]:
    """Every in-limit (shape, target) step reachable from the graph's root, deduplicated."""
    graph.expand_all()
    pairs = {(graph.states[n].angles, graph.states[s].angles) for n, _, s in graph.edges()}
    return sorted(pairs)


def make_backend(
    name: str,
    spec: UnitSpec,
    units: int,
    physics: PhysicsConfig,
    graph: ShapeGraph,
    start: Pose,
    cache_dir: str | None = None,
    notify: Callable[[str], None] | None = None,
) -> Backend:
    if name == "cached":
        return CachedBackend(PrimitiveCache(spec, units, physics, cache_dir, notify=notify), graph)
    if name == "full":
        return FullBackend(spec, units, physics, graph, start)
    raise ConfigError(expected("backend", f"one of {BACKENDS}", name))
