"""The trial loop of the paper's learner: Q-learning with propagation of motion.

Eq. (1) ``Q(s,a) += α (r + γ max_a' Q(s',a') − Q(s,a))`` with Boltzmann
selection eq. (12).  Terminal steps (goal, penalties) use ``r`` alone; the step
cap is a truncation, so the last update of a capped trial bootstraps normally.

Two loops, one learner.  On a *pure* backend (the primitive memo) trials run
in the compiled kernel of :mod:`training.learner.kernel`; on continuous physics they
run the readable :class:`training.learner.assembly.Episode` loop of the config's task.
Both compute the same floats in the same order, so a seed gives one history whichever runs it
(``tests/test_kernel.py``).  All randomness comes from one
``numpy.random.Generator``; uniforms are drawn in blocks and the block is part
of the checkpoint, so a resumed run is identical.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from snake_bullet.backends import Backend
from snake_bullet.errors import CorruptFileError, expected
from training.learner.assembly import Episode, assemble
from training.learner.config import TrainConfig
from training.learner.kernel import BLOCK, SLICE, CompiledLoop
from training.learner.metrics import History
from training.learner.policy import select_action
from training.learner.qtable import QTable
from training.learner.task import COMPILED_TASKS, OUTCOMES, TERMINAL, TIMEOUT


def task_generator(seed: int) -> np.random.Generator:
    """The generator of a task's random starts for run seed ``seed`` (its own stream)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, 27])))


class Trainer:
    """Owns the Q-table, the RNG, the propagation graph and a backend."""

    def __init__(
        self,
        config: TrainConfig,
        backend: Backend | None = None,
        cache_dir: str | None = None,
        notify: Callable[[str], None] | None = None,
        jobs: int = 1,
        progress: bool = True,
    ) -> None:
        """``jobs`` worker processes simulate missing primitives on demand (cached backend)."""
        self.config = config
        self.parts = assemble(
            config,
            backend=backend,
            cache_dir=cache_dir,
            notify=notify,
            jobs=jobs,
            progress=progress,
        )
        self.graph, self.encoder = self.parts.graph, self.parts.encoder
        self.backend, self.task = self.parts.backend, self.parts.task
        self.qtable = QTable(
            self.encoder.n_states, len(config.task.actions_deg), config.learning.qtable_budget_mb
        )
        self.rng = np.random.Generator(np.random.PCG64(config.learning.seed))
        #: A task's random starts (random waypoints): a stream of its own, so the learner's
        #: uniforms, and with them every reach history, are untouched by it.
        self.task_rng = task_generator(config.learning.seed)
        self._draws = np.zeros(0, dtype=np.float64)
        self._draw_index = 0
        #: The generator's state just before it drew ``_draws`` (the checkpoint keeps
        #: this rather than the 512 KiB block, and draws the block again on load).
        self._block_state: dict[str, Any] | None = None
        self._loop: CompiledLoop | None = None
        self._episode: Episode | None = None
        self.history = History()
        #: Set (e.g. by a SIGINT handler) to stop at the next trial boundary.
        self.stop_requested = False
        self.spec = config.robot.spec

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
        until: Callable[[History], bool] | None = None,
    ) -> Trainer:
        """Run up to ``trials`` in total (default: the config's), calling ``on_chunk``
        after every ``chunk`` trials (checkpoints, progress bars); ``until(history)``, asked
        after every chunk too, ends the run early (a sweep's plateau rule)."""
        total = self.config.learning.trials if trials is None else trials
        step = chunk or self.config.learning.checkpoint_every
        while len(self.history) < total and not self.stop_requested:
            n = min(step - len(self.history) % step, total - len(self.history))
            self.run_trials(n)
            if on_chunk is not None and not self.stop_requested:
                on_chunk(self, n)
            if until is not None and until(self.history):
                break
        return self

    def run_trials(self, count: int) -> None:
        """Run ``count`` trials (fewer if ``stop_requested`` is set meanwhile).

        A pure backend (the primitive memo) runs compiled when the kernel carries the
        task's rules (:data:`~training.learner.task.COMPILED_TASKS`); anything else
        (continuous physics, another task) runs the readable :class:`Episode` loop.  Both
        give the same floats.
        """
        if self.backend.pure and self.task.name in COMPILED_TASKS:
            self._run_compiled(count)
        else:
            self._run_readable(count)

    def _run_compiled(self, count: int) -> None:
        if self._loop is None:
            self._loop = CompiledLoop(self.config, self.graph, self.encoder, self.backend)
        hist = self.history
        while count > 0 and not self.stop_requested:
            n = min(count, SLICE)
            outcome, steps, returns, self._draws, self._draw_index = self._loop.run(
                n, self.qtable, self._draws, self._draw_index, self._new_block
            )
            hist.outcome.extend(outcome.tolist())
            hist.steps.extend(steps.tolist())
            hist.returns.extend(returns.tolist())
            count -= n

    def _new_block(self) -> np.ndarray:
        """The next block of uniforms (both loops draw through here)."""
        self._block_state = dict(self.rng.bit_generator.state)
        return self.rng.random(BLOCK)

    def _run_readable(self, count: int) -> None:
        """:class:`Episode` + :func:`select_action` + eq. (1): the reference learner."""
        learning = self.config.learning
        alpha, gamma, temperature = learning.alpha, learning.gamma, learning.temperature
        q, n_actions = self.qtable, len(self.config.task.actions_deg)
        draws, di = self._draws, self._draw_index
        for _ in range(count):
            if self.stop_requested:
                break
            if self._episode is None:  # the constructor resets: it begins the first trial
                self._episode = task = self.parts.episode(rng=self.task_rng)
                s = task.state()
            else:
                task = self._episode
                s = task.reset()
            ret = 0.0
            while True:
                if di >= len(draws):
                    draws, di = self._new_block(), 0
                a = select_action(q.row(s), temperature, float(draws[di]))
                di += 1
                result = task.step(a)
                if result.outcome in TERMINAL:
                    target = result.reward  # terminal
                else:  # continuing, or truncated by the step cap: bootstrap
                    s2 = task.state()
                    target = result.reward + gamma * max(q.row(s2))
                i = s * n_actions + a
                q.values[i] += alpha * (target - q.values[i])
                ret += result.reward
                if result.outcome is not None:
                    break
                s = s2
            self.history.outcome.append(result.outcome)
            self.history.steps.append(task.steps)
            self.history.returns.append(ret)
        self._draws, self._draw_index = draws, di

    # -- evaluation ---------------------------------------------------------------
    def greedy_rollout(self, max_steps: int | None = None) -> dict[str, Any]:
        """Roll out argmax-Q from the start; returns the path, shapes and outcome."""
        task = self.parts.episode(rng=task_generator(self.config.learning.seed))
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
        return {
            "outcome": OUTCOMES[outcome],
            "steps": len(actions),
            "poses": poses,
            "shapes": shapes,
            "actions": actions,
            "final_distance": task.observation()[0],
        }

    # -- checkpoint state ---------------------------------------------------------
    def state_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays = {f"q_{k}": v for k, v in self.qtable.to_arrays(compact=True).items()}
        arrays.update({f"h_{k}": v for k, v in self.history.to_arrays().items()})
        if self._block_state is None and len(self._draws):  # loaded from an older checkpoint
            arrays["draws"] = np.asarray(self._draws, dtype=np.float64)
        meta = {
            "block_rng": self._block_state,
            "draw_index": self._draw_index,
            "rng": self.rng.bit_generator.state,
            "task_rng": self.task_rng.bit_generator.state,
            "trials_done": len(self.history),
            "config_digest": self.config.digest(exclude_trials=True),
            # What the digest covers, so a mismatch can name its keys (training/run.py).
            "config": self.config.to_dict(),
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
        if "draws" in arrays:  # written before checkpoints kept the block's generator state
            self._draws, self._block_state = np.array(arrays["draws"], dtype=np.float64), None
        elif meta.get("block_rng") is None:  # nothing drawn yet
            self._draws, self._block_state = np.zeros(0, dtype=np.float64), None
        else:
            self.rng.bit_generator.state = meta["block_rng"]
            self._draws = self._new_block()
            if self.rng.bit_generator.state != meta["rng"]:
                raise CorruptFileError(
                    "checkpoint: the uniform block does not lead to the saved generator state"
                )
        self._draw_index = int(meta["draw_index"])
        self.rng.bit_generator.state = meta["rng"]
        if meta.get("task_rng") is not None:  # absent from checkpoints before the family
            self.task_rng.bit_generator.state = meta["task_rng"]
