"""The learner on fake kinematic backends (``tests/fakes.py``): no PyBullet, fast.

* hand-worked eq. (1) updates (terminal, bootstrapped, truncated, penalty);
* the task's rules through :class:`ReachTask`;
* the inlined hot loop against a readable replay (ReachTask + boltzmann_choice);
* determinism, learning, and checkpoint state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fakes import SteeringBackend, constant_backend, learner_config, steering_trainer

from snake_bullet.errors import CorruptFileError
from snake_bullet.poses import compose
from snake_bullet.storage import read_checked_arrays, write_checked_arrays
from training.learner.assembly import Episode, make_graph
from training.learner.encoding import StateEncoder, goal_observation
from training.learner.policy import boltzmann_choice
from training.learner.qtable import QTable
from training.learner.task import (
    OUTCOMES,
    PENALTY_DIRECTION,
    PENALTY_JOINT,
    SUCCESS,
    TIMEOUT,
    ReachTask,
)
from training.learner.trainer import Trainer

TINY_BUDGET = 1e-9
#: p = 0 and one angle bin [-30°, 30°]: the next state does not depend on the action.
ACTION_FREE = {
    "robot.units": 3,
    "encoding.past": 0,
    "encoding.angle_edges": (-30.0, 30.0),
    "encoding.angle_regions": 2,
}


def _table(trainer: Trainer) -> dict[int, float]:
    """Non-zero Q entries as ``{state * A + action: value}``."""
    arrays = trainer.qtable.to_arrays()
    if "dense" in arrays:
        dense = arrays["dense"]
        return {int(i): float(dense[i]) for i in np.flatnonzero(dense)}
    return {int(k): float(v) for k, v in zip(arrays["keys"], arrays["values"], strict=True) if v}


def _start_observation(config):
    x, y, yaw = config.task.start_pose
    return goal_observation(x, y, yaw, config.task.goal)


def _task(config, backend):
    graph = make_graph(config)
    encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
    return Episode(ReachTask(config.task), backend, graph, encoder)


# -- hand-worked updates -------------------------------------------------------------------
@pytest.mark.parametrize("budget", [256.0, TINY_BUDGET])
def test_q_update_by_hand_two_step_success(budget):
    """Start 3 m from the goal, 1.5 m per step straight at it: success on step 2.

    Trial 1: Q(s0,a) = 0.5·(0 + 0.9·0 − 0) = 0; Q(s1,b) = 0.5·(100 − 0) = 50.
    Trial 2: Q(s0,a') = 0.5·(0.9·50) = 22.5; Q(s1,b') = 75 if b' = b, else 50.
    """
    config = learner_config(
        **ACTION_FREE, **{"task.goal": (-3.0, 0.0), "learning.qtable_budget_mb": budget}
    )
    backend = constant_backend((1.5, 0.0, 0.0))
    trainer = Trainer(config, backend=backend)
    assert trainer.qtable.kind == ("dense" if budget > 1 else "sparse")
    enc = trainer.encoder
    s0 = enc.index(3.0, 0.0, 0.0, 0)
    s1 = enc.index(1.5, 0.0, 0.0, 0)
    assert s0 != s1

    trainer.run_trials(1)
    (_, _first), (_, b) = backend.calls  # Q(s0, _first) stays 0: not in the table
    assert backend.trials == 1
    assert (trainer.history.outcome, trainer.history.steps) == ([SUCCESS], [2])
    assert trainer.history.returns == [100.0]
    assert _table(trainer) == {s1 * 2 + b: 50.0}

    trainer.run_trials(1)
    (_, a2), (_, b2) = backend.calls[2:]
    expected = {s1 * 2 + b: 50.0, s0 * 2 + a2: 22.5}
    expected[s1 * 2 + b2] = 75.0 if b2 == b else 50.0
    assert _table(trainer) == expected
    assert trainer.history.steps == [2, 2]


def test_q_update_by_hand_truncated_step_bootstraps():
    """The step cap is a truncation: Q(s0,a) = 0.5·(0 + 0.9·max Q(s1)) with r = 0."""
    config = learner_config(**{"task.goal": (-0.6, 0.0), "task.max_steps": 1, "encoding.past": 1})
    backend = constant_backend((0.05, 0.0, 0.0))  # ends 0.55 m from the goal: not reached
    trainer = Trainer(config, backend=backend)
    enc, values = trainer.encoder, trainer.qtable.values
    s0 = enc.index(0.6, 0.0, 0.0, enc.history.code(0, 0))
    s1 = {a: enc.index(0.55, 0.0, (-5, 5)[a], enc.history.code(1, a)) for a in (0, 1)}
    for s in s1.values():  # preset the successor rows: max is 10 whichever action is taken
        values[s * 2], values[s * 2 + 1] = 10.0, 4.0
    trainer.run_trials(1)
    ((_, a),) = backend.calls
    assert trainer.history.outcome == [TIMEOUT]
    assert trainer.history.returns == [0.0]
    assert values[s0 * 2 + a] == pytest.approx(0.5 * 0.9 * 10.0, abs=1e-12)
    assert values[s0 * 2 + 1 - a] == 0.0
    assert _table(trainer) == {
        **{s * 2: 10.0 for s in s1.values()},
        **{s * 2 + 1: 4.0 for s in s1.values()},
        s0 * 2 + a: 4.5,
    }


def test_q_update_by_hand_joint_penalty_needs_no_physics():
    """Q(s0,+5) = 1000 forces +5 (p0 = 0 on the fast path), which breaks the 25° limit."""
    config = learner_config(**{"task.initial_shape": (25, 20, 15)})
    backend = constant_backend((0.1, 0.0, 0.0))
    trainer = Trainer(config, backend=backend)
    enc = trainer.encoder
    s0 = enc.index(*_start_observation(config), 25.0, 0)
    trainer.qtable.values[s0 * 2 + 1] = 1000.0
    trainer.run_trials(3)
    assert backend.calls == []  # no physics for a limit-breaking action
    assert backend.trials == 3
    assert trainer.history.outcome == [PENALTY_JOINT] * 3
    assert trainer.history.steps == [1, 1, 1]
    assert trainer.history.returns == [-50.0] * 3
    q = 1000.0
    for _ in range(3):
        q += 0.5 * (-50.0 - q)
    assert trainer.qtable.values[s0 * 2 + 1] == q  # 475, 212.5, 81.25
    assert _table(trainer) == {s0 * 2 + 1: 81.25}


# -- the task's rules (ReachTask) ---------------------------------------------------------------
def test_task_joint_limit_penalty_without_backend_call():
    config = learner_config(**{"task.initial_shape": (25, 20, 15)})
    backend = constant_backend((0.1, 0.0, 0.0))
    task = _task(config, backend)
    start_state, start_pose = task.state(), task.pose
    result = task.step(1)  # +5 on a head at 25°
    assert (result.reward, result.outcome) == (-50.0, PENALTY_JOINT)
    assert result.terms == {"goal": 0.0, "direction": 0.0, "joint": -50.0}
    assert backend.calls == []
    assert task.pose == start_pose and task.angles == (25, 20, 15)
    assert task.state() == start_state
    result = task.step(0)  # -5 is allowed
    assert result.outcome is None and backend.calls == [(task.graph.root, 0)]
    assert task.angles == (20, 20, 15)  # joints 2, 3 take the head's change later


def test_task_direction_penalty():
    config = learner_config()
    task = _task(config, constant_backend((0.1, 0.0, 1.7)))  # turns ~97° left per step
    result = task.step(0)
    # the goal was at −45°; after turning left by 1.7 rad it is at −45° − 97.4°
    assert task.observation()[1] == pytest.approx(-45.0 - math.degrees(1.7), abs=2.0)
    assert (result.reward, result.outcome) == (-50.0, PENALTY_DIRECTION)
    assert result.terms == {"goal": 0.0, "direction": -50.0, "joint": 0.0}


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_task_direction_limit_is_closed(side):
    """Exactly ±90° is still allowed; beyond it is penalised."""
    config = learner_config(**{"task.start": (0.0, 0.0, 0.0), "task.goal": (1.0, side)})
    task = _task(config, constant_backend((1.0, 0.0, 0.0)))
    result = task.step(0)
    assert task.observation() == (1.0, 90.0 * side)
    assert result.outcome is None and result.reward == 0.0
    result = task.step(1)  # now the goal is behind-left/right
    assert result.outcome == PENALTY_DIRECTION


def test_task_success_at_exactly_the_goal_radius():
    config = learner_config(**{"task.start": (0.0, 0.0, 0.0), "task.goal": (1.5, 0.0)})
    task = _task(config, constant_backend((1.0, 0.0, 0.0)))
    result = task.step(1)
    assert task.observation()[0] == 0.5
    assert (result.reward, result.outcome) == (100.0, SUCCESS)
    assert result.terms == {"goal": 100.0, "direction": 0.0, "joint": 0.0}


def test_task_success_beats_the_direction_penalty():
    """Inside the goal radius the direction does not matter (the goal is checked first)."""
    config = learner_config(**{"task.start": (0.0, 0.0, 0.0), "task.goal": (1.0, 0.0)})
    task = _task(config, constant_backend((1.3, 0.0, 0.0)))  # overshoot: goal 0.3 m behind
    result = task.step(0)
    assert task.observation()[1] == 180.0
    assert result.outcome == SUCCESS


def test_task_timeout_without_reward():
    config = learner_config(**{"task.max_steps": 3, "task.goal": (-0.8, 0.0)})
    task = _task(config, constant_backend((0.0, 0.0, 0.0)))
    results = [task.step(a) for a in (0, 1, 0)]
    assert [r.outcome for r in results] == [None, None, TIMEOUT]
    assert [r.reward for r in results] == [0.0, 0.0, 0.0]
    assert all(sum(r.terms.values()) == r.reward for r in results)


def test_task_reset_restores_the_start():
    config = learner_config(**{"task.initial_shape": (5, 0, -5)})
    backend = constant_backend((0.1, 0.02, 0.1))
    task = _task(config, backend)
    first = task.state()
    assert backend.trials == 1  # the constructor resets
    for a in (0, 0, 1, 0):
        task.step(a)
    assert task.pose != config.task.start_pose and task.steps == 4
    assert task.reset() == first
    assert backend.trials == 2
    assert task.pose == config.task.start_pose
    assert task.angles == (5, 0, -5)
    assert task.node == task.graph.root
    assert task.history == (0, 0)
    assert task.steps == 0


def test_task_pose_composes_head_frame_displacements():
    config = learner_config()
    task = _task(config, constant_backend((0.1, 0.05, 0.2)))
    pose = config.task.start_pose
    for a in (0, 1, 0, 1):
        task.step(a)
        pose = compose(pose, (0.1, 0.05, 0.2))
        assert task.pose == pytest.approx(pose, abs=1e-15)


#: Exactly ±90° continues and exactly 0.5 m succeeds: (goal, outcome, steps) from (0, 0, 0)
#: moving 1 m per step, shared by the readable and the compiled loop's boundary tests.
BOUNDARY_CASES = [
    ((1.0, 1.0), PENALTY_DIRECTION, 2),
    ((1.0, -1.0), PENALTY_DIRECTION, 2),
    ((1.5, 0.0), SUCCESS, 1),
    ((2.5, 0.0), SUCCESS, 2),
]


@pytest.mark.parametrize(("goal", "outcome", "steps"), BOUNDARY_CASES)
def test_hot_loop_boundaries_match_the_task(goal, outcome, steps):
    """Exactly ±90° continues and exactly 0.5 m succeeds, in the trainer as in ReachTask."""
    config = learner_config(**{"task.start": (0.0, 0.0, 0.0), "task.goal": goal})
    trainer = Trainer(config, backend=constant_backend((1.0, 0.0, 0.0)))
    trainer.run_trials(5)
    assert trainer.history.outcome == [outcome] * 5
    assert trainer.history.steps == [steps] * 5
    task = _task(config, constant_backend((1.0, 0.0, 0.0)))
    results = [task.step(0) for _ in range(steps)]
    assert [r.outcome for r in results] == [None] * (steps - 1) + [outcome]


@pytest.mark.parametrize(("goal", "outcome", "steps"), BOUNDARY_CASES)
def test_compiled_kernel_boundaries_match_the_task(goal, outcome, steps, monkeypatch):
    """The same boundaries in the compiled kernel: on a *pure* backend the trainer runs
    ``training/learner/kernel.py``, and every step lands exactly on 0.5 m or ±90°.

    The readable loop is made to fail, the trainer must have built its ``CompiledLoop``,
    and the backend must be asked each (node, action) once (the readable loop asks every
    step), so the test cannot pass on the readable path.

    Mutation: the kernel's goal test ``dist <= goal_r`` -> ``dist < goal_r`` fails this
    (the 0.5 m cases continue and end in a direction penalty). Mutation: its heading
    limit ``rel > dir_lim`` -> ``rel >= dir_lim`` fails this (the +90° case stops at
    step 1), and ``rel < -dir_lim`` -> ``rel <= -dir_lim`` too (the -90° case).
    """

    def no_readable_loop(self, count):
        raise AssertionError("the readable loop ran; the kernel was meant to")

    monkeypatch.setattr(Trainer, "_run_readable", no_readable_loop)
    config = learner_config(**{"task.start": (0.0, 0.0, 0.0), "task.goal": goal})
    backend = constant_backend((1.0, 0.0, 0.0), pure=True)
    trainer = Trainer(config, backend=backend)
    trainer.run_trials(5)
    assert trainer._loop is not None  # the compiled loop ran
    assert len(backend.calls) == len(set(backend.calls)) < sum(trainer.history.steps)
    assert trainer.history.outcome == [outcome] * 5
    assert trainer.history.steps == [steps] * 5
    task = _task(config, constant_backend((1.0, 0.0, 0.0)))
    results = [task.step(0) for _ in range(steps)]
    assert [r.outcome for r in results] == [None] * (steps - 1) + [outcome]


# -- the hot loop against the readable task ------------------------------------------------------
def _replay(config, trials: int):
    """ReachTask + boltzmann_choice + eq. (1), fed the trainer's uniforms."""
    graph = make_graph(config)
    backend = SteeringBackend(graph, config.task.actions_deg, gain=0.3)
    encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
    task = Episode(ReachTask(config.task), backend, graph, encoder)
    n_actions = len(config.task.actions_deg)
    q = QTable(encoder.n_states, n_actions, config.learning.qtable_budget_mb)
    lr = config.learning
    rng = np.random.Generator(np.random.PCG64(lr.seed))
    draws, di = rng.random(1 << 16).tolist(), 0
    history = {"outcome": [], "steps": [], "returns": []}
    for trial in range(trials):
        s = task.reset() if trial else task.state()
        ret, outcome = 0.0, None
        while outcome is None:
            if di == len(draws):
                draws, di = rng.random(1 << 16).tolist(), 0
            a = boltzmann_choice(q.row(s), lr.temperature, draws[di])
            di += 1
            result = task.step(a)
            outcome = result.outcome
            if outcome in (SUCCESS, PENALTY_DIRECTION, PENALTY_JOINT):
                target = result.reward
            else:  # continuing or truncated: bootstrap
                s2 = task.state()
                target = result.reward + lr.gamma * max(q.row(s2))
            i = s * n_actions + a
            q.values[i] += lr.alpha * (target - q.values[i])
            ret += result.reward
            if outcome is None:
                s = s2
        history["outcome"].append(outcome)
        history["steps"].append(task.steps)
        history["returns"].append(ret)
    return history, q


EQUIVALENCE = {
    "two-actions-dense": ({}, 3500),
    "two-actions-sparse": ({"learning.qtable_budget_mb": TINY_BUDGET}, 600),
    "three-actions": ({"task.actions_deg": (-5, 5, 10), "task.max_steps": 20}, 600),
    "t-half-p3": ({"learning.temperature": 0.5, "encoding.past": 3, "learning.seed": 9}, 600),
}


@pytest.mark.parametrize("case", sorted(EQUIVALENCE))
def test_hot_loop_matches_the_readable_task(case):
    overrides, trials = EQUIVALENCE[case]
    config = learner_config(**{"task.max_steps": 30, **overrides})  # 30: some timeouts
    trainer, _ = steering_trainer(config, gain=0.3)
    trainer.run_trials(trials)
    history, q = _replay(config, trials)
    h = trainer.history
    assert h.outcome == history["outcome"]
    assert h.steps == history["steps"]
    assert h.returns == history["returns"]
    assert trainer.qtable.kind == q.kind
    assert trainer.qtable.equals(q)
    assert set(h.outcome) == {SUCCESS, PENALTY_DIRECTION, PENALTY_JOINT, TIMEOUT}
    if case == "two-actions-dense":  # the run crosses a block of 65536 uniforms
        assert sum(h.steps) > 1 << 16


# -- determinism, learning, bookkeeping ---------------------------------------------------------
def test_same_seed_same_run_different_seed_different_run():
    config = learner_config(**{"learning.seed": 5})
    runs = []
    for seed in (5, 5, 6):
        trainer, _ = steering_trainer(config.replace(**{"learning.seed": seed}), gain=0.3)
        trainer.run_trials(300)
        runs.append(trainer)
    a, b, c = runs
    assert a.history == b.history
    assert a.qtable.equals(b.qtable)
    assert a.history.outcome != c.history.outcome or a.history.steps != c.history.steps
    assert not a.qtable.equals(c.qtable)


def test_dense_and_sparse_tables_learn_identically():
    dense, _ = steering_trainer(learner_config(), gain=0.3)
    sparse, _ = steering_trainer(
        learner_config(**{"learning.qtable_budget_mb": TINY_BUDGET}), gain=0.3
    )
    assert (dense.qtable.kind, sparse.qtable.kind) == ("dense", "sparse")
    dense.run_trials(300)
    sparse.run_trials(300)
    assert dense.history == sparse.history
    assert _table(dense) == _table(sparse)


def test_visited_states_does_not_depend_on_the_table_kind():
    dense, _ = steering_trainer(learner_config(), gain=0.3)
    sparse, _ = steering_trainer(
        learner_config(**{"learning.qtable_budget_mb": TINY_BUDGET}), gain=0.3
    )
    dense.run_trials(300)
    sparse.run_trials(300)
    assert dense.qtable.visited_states() == sparse.qtable.visited_states()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_learning_trend(seed):
    trainer, _ = steering_trainer(learner_config(**{"learning.seed": seed}), gain=0.3)
    trainer.run_trials(500)
    wins = trainer.history.successes()
    first, last = int(wins[:100].sum()), int(wins[-100:].sum())
    assert last >= 80
    assert last - first >= 40
    rollout = trainer.greedy_rollout()
    assert rollout["outcome"] == "success"
    assert rollout["final_distance"] <= 0.5
    assert len(rollout["poses"]) == len(rollout["shapes"]) == rollout["steps"] + 1
    assert rollout["poses"][0] == trainer.config.task.start_pose


def test_returns_are_the_terminal_reward():
    trainer, _ = steering_trainer(learner_config(**{"task.max_steps": 30}), gain=0.3)
    trainer.run_trials(400)
    reward = {SUCCESS: 100.0, PENALTY_DIRECTION: -50.0, PENALTY_JOINT: -50.0, TIMEOUT: 0.0}
    h = trainer.history
    assert [reward[o] for o in h.outcome] == h.returns
    assert all(s == 30 for o, s in zip(h.outcome, h.steps, strict=True) if o == TIMEOUT)
    assert all(1 <= s <= 30 for s in h.steps)
    assert len(OUTCOMES) == 4


def test_learn_in_chunks_equals_one_run():
    config = learner_config()
    whole, _ = steering_trainer(config, gain=0.3)
    whole.run_trials(250)
    chunked, _ = steering_trainer(config, gain=0.3)
    seen = []
    assert chunked.learn(250, on_chunk=lambda t, n: seen.append((len(t.history), n)), chunk=100)
    assert seen == [(100, 100), (200, 100), (250, 50)]
    chunked.learn(300, on_chunk=lambda t, n: seen.append((len(t.history), n)), chunk=100)
    assert seen[-1] == (300, 50)
    whole.run_trials(50)
    assert chunked.history == whole.history
    assert chunked.qtable.equals(whole.qtable)


def test_close_closes_the_backend():
    trainer, backend = steering_trainer(learner_config())
    with trainer:
        trainer.run_trials(2)
    assert backend.closed


# -- checkpoint state ------------------------------------------------------------------------------
def _round_trip_on_disk(tmp_path, arrays, meta):
    path = write_checked_arrays(
        tmp_path / "ckpt.sbc", arrays, kind="checkpoint", version=1, meta=meta
    )
    return read_checked_arrays(path, kind="checkpoint", version=1)


@pytest.mark.parametrize("budget", [256.0, TINY_BUDGET])
@pytest.mark.parametrize("first", [100, "near-block-end"])
def test_checkpoint_round_trip_mid_run(tmp_path, budget, first):
    config = learner_config(**{"learning.qtable_budget_mb": budget})
    trainer, _ = steering_trainer(config, gain=0.3)
    if first == "near-block-end":  # the continuation then draws a new block of uniforms
        while trainer.state_arrays()[1]["draw_index"] < (1 << 16) - 3000:
            trainer.run_trials(20)
    else:
        trainer.run_trials(first)
    done = len(trainer.history)
    arrays, meta = _round_trip_on_disk(tmp_path, *trainer.state_arrays())
    assert meta["trials_done"] == done
    trainer.run_trials(200)
    if first == "near-block-end":
        assert trainer.state_arrays()[1]["draw_index"] < meta["draw_index"]  # wrapped

    resumed, _ = steering_trainer(config, gain=0.3)
    resumed.load_state_arrays(arrays, meta)
    assert len(resumed.history) == done
    resumed.run_trials(200)
    assert resumed.history == trainer.history
    assert resumed.qtable.equals(trainer.qtable)
    assert resumed.state_arrays()[1]["rng"] == trainer.state_arrays()[1]["rng"]


@pytest.mark.parametrize(
    "budget",
    [
        256.0,
        TINY_BUDGET,
    ],
)
def test_checkpoint_snapshot_in_memory(budget):
    config = learner_config(**{"learning.qtable_budget_mb": budget})
    trainer, _ = steering_trainer(config, gain=0.3)
    trainer.run_trials(100)
    arrays, meta = trainer.state_arrays()
    trainer.run_trials(100)
    resumed, _ = steering_trainer(config, gain=0.3)
    resumed.load_state_arrays(arrays, meta)
    resumed.run_trials(100)
    assert resumed.history == trainer.history
    assert resumed.qtable.equals(trainer.qtable)


def test_checkpoint_with_a_wrong_history_length_is_refused():
    trainer, _ = steering_trainer(learner_config(), gain=0.3)
    trainer.run_trials(10)
    arrays, meta = trainer.state_arrays()
    meta = {**meta, "trials_done": 11}
    with pytest.raises(CorruptFileError, match="history length"):
        steering_trainer(learner_config(), gain=0.3)[0].load_state_arrays(arrays, meta)
