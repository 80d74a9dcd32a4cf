"""One assembly of a run's parts: the propagation graph, the encoder, the backend and the task.

Every user of a task (the trainer, the Gymnasium env, the baselines, the designed gait,
transfer, the gait speeds) builds the same four things from a config, and steps the
body the same way; :func:`assemble` and :class:`Episode` are that one way.  Node ids are
per graph, so the backend and the episode built here always share the graph.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from snake_bullet.backends import Backend, make_backend
from snake_bullet.errors import ConfigError
from snake_bullet.poses import compose
from snake_bullet.propagation import ShapeGraph
from snake_bullet.sim.lifecycle import ClosesOnExit
from training.learner.config import TrainConfig
from training.learner.encoding import StateEncoder
from training.learner.task import StepResult, Task, make_task, timed_out


def make_graph(config: TrainConfig) -> ShapeGraph:
    task = config.task
    return ShapeGraph(config.start_shape, task.actions_deg, task.joint_limit_deg)


def backend_for(
    config: TrainConfig,
    graph: ShapeGraph,
    cache_dir: str | None = None,
    *,
    name: str | None = None,
    task: Task | None = None,
    notify: Callable[[str], None] | None = None,
    jobs: int = 1,
    progress: bool = True,
) -> Backend:
    """The config's backend (or ``name``) on ``graph``, holding ``task``'s scene.  A task
    that is not pure is refused on the cached backend, in one line, before any work.
    ``jobs`` workers simulate missing primitives on demand (cached backend)."""
    task = task if task is not None else make_task(config)
    name = name or config.backend
    if name == "cached" and not task.pure:
        raise ConfigError(
            f"task {task.name!r} is not pure (it needs the simulated scene, not cached "
            "steps on flat ground); use --backend continuous"
        )
    return make_backend(
        name,
        config.body,
        graph,
        task.reset(),
        task.scene,
        cache_dir=cache_dir,
        notify=notify,
        jobs=jobs,
        progress=progress,
    )


#: Fill an N's cache completely before learning when it has at most this many reachable
#: pairs (N <= 11 from a straight start).  A 20,000-trial paper-like run reaches 97.9%
#: of them at N = 9 and 85.7% at N = 11, which is 97% of the simulations a prefill
#: makes (mirror couples count once), so there a parallel prefill, which never makes
#: the learner wait, is the cheaper way (docs/cache.md).  Larger N fill on demand.
PREFILL_MAX_PAIRS = 20_000


def should_prefill(config: TrainConfig) -> bool:
    """Whether a cached-backend ``config`` fills its whole cache before learning: its
    reachable pair count (:func:`snake_bullet.propagation.reachable_pair_count`) is
    known and at most :data:`PREFILL_MAX_PAIRS`."""
    if config.backend != "cached":
        return False
    pairs = config.reachable_pairs
    return pairs is not None and pairs <= PREFILL_MAX_PAIRS


class Episode:
    """One trial at a time of any task: ``reset()``, then ``step(action)`` until an outcome.

    The readable, stepwise form used by the trainer's reference loop, the greedy rollout,
    the Gymnasium env and the baselines.
    """

    def __init__(
        self,
        task: Task,
        backend: Backend,
        graph: ShapeGraph,
        encoder: StateEncoder,
        max_steps: int | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """``max_steps`` replaces the task's step cap (the env passes ``sys.maxsize``: its
        truncation is the TimeLimit wrapper's); ``rng`` draws a task's random starts."""
        self.task, self.backend, self.graph, self.encoder = task, backend, graph, encoder
        self.max_steps = task.max_steps if max_steps is None else max_steps
        self.rng = rng
        self.reset()

    def reset(self) -> int:
        self.backend.begin_trial()
        self.pose = self.task.reset(self.rng)
        self.node = self.graph.root
        self.history = (0, 0)  # (length, value) of the action memory
        self.steps = 0
        return self.state()

    @property
    def angles(self) -> tuple[int, ...]:
        return self.graph.states[self.node].angles

    def observation(self) -> tuple[float, float]:
        return self.task.observe(self.pose)

    def state(self) -> int:
        distance, direction = self.observation()
        return self.encoder.index(
            distance, direction, self.angles[0], self.encoder.history.code(*self.history)
        )

    def step(self, action: int) -> StepResult:
        """Apply one head action; the caller resets after any outcome."""
        self.steps += 1
        succ = self.graph.successors(self.node)[action]
        if succ < 0:
            return self.task.blocked()
        before = self.pose
        self.pose = compose(before, self.backend.transition(self.node, action))
        self.node = succ
        self.history = self.encoder.history.push(*self.history, action)
        result = self.task.judge(before, self.pose)
        if result.outcome is None and self.steps >= self.max_steps:
            return timed_out(result)
        return result


@dataclass
class Assembly(ClosesOnExit):
    """The parts of a run that share one graph; closing it (or leaving ``with``) closes
    the backend."""

    config: TrainConfig
    graph: ShapeGraph
    encoder: StateEncoder
    backend: Backend
    task: Task

    def episode(
        self, max_steps: int | None = None, rng: np.random.Generator | None = None
    ) -> Episode:
        return Episode(self.task, self.backend, self.graph, self.encoder, max_steps, rng)

    def close(self) -> None:
        self.backend.close()


def assemble(
    config: TrainConfig,
    *,
    backend: Backend | None = None,
    graph: ShapeGraph | None = None,
    backend_name: str | None = None,
    cache_dir: str | None = None,
    notify: Callable[[str], None] | None = None,
    jobs: int = 1,
    progress: bool = True,
) -> Assembly:
    """Graph, encoder, task and backend of ``config``.  A ``backend`` may be given (a fake
    in a test, or one kept open across calls) with the ``graph`` it was built on; without
    one the config's graph is built, whose node ids are the same for the same config."""
    task = make_task(config)
    graph = graph if graph is not None else make_graph(config)
    encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
    if backend is None:
        backend = backend_for(
            config,
            graph,
            cache_dir,
            name=backend_name,
            task=task,
            notify=notify,
            jobs=jobs,
            progress=progress,
        )
    return Assembly(config, graph, encoder, backend, task)
