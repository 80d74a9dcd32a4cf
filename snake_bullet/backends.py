"""Simulation backends behind one interface: ``continuous`` physics and the ``cached`` memo.

The learner asks ``transition(node, action)`` for the head-frame displacement of
one control step from the propagation state ``node`` (a :class:`ShapeGraph`
id), and calls ``begin_trial()`` at every reset.  It never imports pybullet, so
both backends are interchangeable and training tests run on the memo.

``pure`` is the one thing a learner may assume beyond that: when it is true the
displacement depends on ``(node, action)`` alone, so the learner may ask once
per pair and keep the answer in its own table (the compiled trial loop does,
and then skips ``begin_trial``, which must do nothing).  "Depends on ``node``" means
on the propagation state the id names, never on the number itself: the compiled loop
expands the graph ahead of need, so its ids come in another order than the readable
loop's.  Continuous physics is
not pure: a step starts from wherever the last one left the body.

:class:`Backend` names everything a user of a backend may call; nothing probes
for attributes of one implementation (its cache, its world).  :func:`choose_backend`
is the one place that decides which backend a friction model gets.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from snake_bullet.cache.cost import primitive_ms
from snake_bullet.cache.fill import OnDemand
from snake_bullet.cache.memo import CACHE_FRICTION, PrimitiveCache
from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose, relative
from snake_bullet.propagation import ShapeGraph
from snake_bullet.sim.body import Body
from snake_bullet.sim.scene import FLAT, Scene

BACKENDS = ("cached", "continuous")
#: Older names still accepted: ``full`` was "continuous on the chosen engine" all along.
BACKEND_ALIASES = {"full": "continuous"}
#: Below this estimated cost per primitive (ms, :func:`snake_bullet.cache.cost.primitive_ms`)
#: on-demand misses are simulated in process rather than by worker processes.
IN_PROCESS_MS = 5.0


class Backend(Protocol):
    name: str
    #: ``transition`` depends on ``(node, action)`` alone and ``begin_trial`` does nothing.
    pure: bool

    def begin_trial(self) -> None:
        """A trial starts: put the body back at the start (where there is a body)."""

    def transition(self, node: int, action: int) -> Pose:
        """Head-frame displacement of one control step from ``node`` under ``action``."""

    def known(self, node: int, action: int) -> Pose | None:
        """What ``transition`` would return, where that needs no simulation (a pure
        backend's cache hit); ``None`` otherwise.  Never simulates, so a learner may ask
        ahead of need (the compiled loop does, for the pairs of nodes it expands)."""

    @property
    def primitives_simulated(self) -> int:
        """Primitives simulated (not found in a cache) since this backend was made."""

    def measured_body(self) -> tuple[Pose, list[float]] | None:
        """The simulated body's measured head pose and joint angles (degrees), for
        drawing it as it is; ``None`` where no body is simulated between steps."""

    def save(self) -> None:
        """Persist what was learned about the physics (new primitives); may do nothing."""

    def close(self) -> None:
        """Save, then release the simulation."""


def canonical_backend(name: str) -> str:
    """``name`` with an alias resolved; an unknown name is one line listing the known ones."""
    name = BACKEND_ALIASES.get(name, name) if isinstance(name, str) else name
    if name not in BACKENDS:
        aliases = [f"{a!r} (= {b!r})" for a, b in BACKEND_ALIASES.items()]
        known = ", ".join([*map(repr, BACKENDS), *aliases])
        raise ConfigError(expected("backend", f"one of {known}", name))
    return name


def choose_backend(
    requested: str | None, friction: str, default: str = "cached"
) -> tuple[str, str | None]:
    """The backend for a run, and a note to print when the default had to give way.

    An explicit request is kept (the cache refuses a friction it cannot represent,
    with its own message).  Without one, ``default`` (a config's ``backend``) is
    used, except that ``cached`` with heading-dependent friction becomes ``full``.
    """
    default = canonical_backend(default)
    if requested is not None:
        return canonical_backend(requested), None
    if default == "cached" and friction != CACHE_FRICTION:
        return "continuous", (
            f"note: friction {friction!r} is heading dependent; using the continuous backend "
            f"(the primitive cache needs {CACHE_FRICTION!r})"
        )
    return default, None


class CachedBackend:
    """Displacements from the primitive memo, resolved once per (node, action).

    A pair missing from the cache is simulated on demand: by ``ondemand`` (a
    :class:`snake_bullet.cache.fill.OnDemand`, parallel, with look-ahead) when given, else
    in this process by the cache itself.
    """

    name = "cached"
    pure = True

    def __init__(
        self, cache: PrimitiveCache, graph: ShapeGraph, ondemand: OnDemand | None = None
    ) -> None:
        self.cache, self.graph, self.ondemand = cache, graph, ondemand
        #: (node * n_actions + action) -> displacement, resolved once per pair for the
        #: readable path's repeats (the cache itself keys by shapes, not graph nodes).
        self.resolved: dict[int, Pose] = {}
        self._actions = len(graph.actions)

    def begin_trial(self) -> None:
        return None

    def transition(self, node: int, action: int) -> Pose:
        key = node * self._actions + action
        delta = self.resolved.get(key)
        if delta is None:
            succ = self.graph.successors(node)[action]
            state = self.graph.states[node]
            pair = (state.angles, self.graph.states[succ].angles)
            if self.ondemand is not None:
                self.ondemand.ensure(state, pair)
            delta = self.cache.get(*pair)
            self.resolved[key] = delta
        return delta

    def known(self, node: int, action: int) -> Pose | None:
        key = node * self._actions + action
        delta = self.resolved.get(key)
        if delta is None:
            state, succ = self.graph.states[node], self.graph.successors(node)[action]
            delta = self.cache.peek(state.angles, self.graph.states[succ].angles)
            if delta is not None:
                self.resolved[key] = delta
        return delta

    @property
    def primitives_simulated(self) -> int:
        return self.cache.misses + (self.ondemand.simulated if self.ondemand is not None else 0)

    def measured_body(self) -> None:
        return None

    def save(self) -> None:
        """Journal what is new (one fsync): crash-safe already.  Folding the journal into
        the base rewrites the whole file, so it is left to :meth:`close`."""
        self.cache.flush()

    def close(self) -> None:
        try:
            if self.ondemand is not None:
                self.ondemand.close()
        finally:
            self.cache.save()
            self.cache.close()


class ContinuousBackend:
    """Continuous simulation on the body's engine; one world, reset to the start at every
    trial.  The only backend that can take a scene other than flat ground."""

    name = "continuous"
    pure = False

    def __init__(self, body: Body, graph: ShapeGraph, start: Pose, scene: Scene = FLAT) -> None:
        from snake_bullet.sim.engines import make_world

        self.graph, self.start = graph, start
        self.world = make_world(body, scene, start, graph.states[graph.root].angles)

    def begin_trial(self) -> None:
        self.world.reset(self.start, self.graph.states[self.graph.root].angles)

    def transition(self, node: int, action: int) -> Pose:
        succ = self.graph.successors(node)[action]
        before = self.world.head_pose()
        self.world.step(self.graph.states[succ].angles)
        return relative(before, self.world.head_pose())

    def known(self, node: int, action: int) -> None:
        """Every step is simulated from where the last one left the body."""
        return None

    #: Every step is simulated; nothing is kept.
    primitives_simulated = 0

    def measured_body(self) -> tuple[Pose, list[float]]:
        return self.world.head_pose(), self.world.joint_angles_deg()

    def save(self) -> None:
        return None

    def close(self) -> None:
        self.world.close()


def make_backend(
    name: str,
    body: Body,
    graph: ShapeGraph,
    start: Pose,
    scene: Scene = FLAT,
    cache_dir: str | None = None,
    notify: Callable[[str], None] | None = None,
    jobs: int = 1,
    progress: bool = True,
) -> Backend:
    """``jobs`` workers simulate missing primitives on demand (cached backend only).

    An engine whose primitive costs less than :data:`IN_PROCESS_MS` simulates its misses
    in this process whatever ``jobs`` says: a worker round trip costs more than the
    primitive (N = 21 on the reduced engine, 1,000 trials: 18.5 s in process, 80.9 s
    with two workers)."""
    name = canonical_backend(name)
    if name == "cached":
        if not scene.flat:
            raise ConfigError(
                f"the cached backend stores steps on flat ground only, and this task has "
                f"{scene.describe()}; use --backend continuous"
            )
        cache = PrimitiveCache(body, cache_dir, notify=notify)
        if primitive_ms(body.units, body.physics) < IN_PROCESS_MS:
            jobs = 1
        ondemand = OnDemand(cache, graph, jobs=jobs, progress=progress)
        return CachedBackend(cache, graph, ondemand)
    return ContinuousBackend(body, graph, start, scene)
