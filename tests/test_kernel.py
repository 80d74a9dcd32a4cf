"""The compiled trial loop (training/learner/kernel.py) against the readable learner,
float for float.

* the goal distance: the numba port of CPython 3.11's ``math.hypot`` equals
  ``math.hypot`` on millions of inputs and every edge case; the other float
  functions the kernel calls equal Python's;
* kernel vs readable trainer over N, p, action sets and table kinds: per-trial
  outcome, steps, return, and the Q-table's bytes;
* a replay: the head pose and the encoded state at every step;
* a primitive missing mid-run (fake and real PyBullet cache) gives the result of
  a pre-filled run; the hash table grows mid-trial; checkpoints resume exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fakes import (
    SteeringBackend,
    assert_same_run,
    constant_backend,
    learner_config,
    steering_trainer,
)
from numba import njit

from snake_bullet.errors import ConfigError
from training.learner.assembly import Episode
from training.learner.config import load_config
from training.learner.encoding import StateEncoder, bin_index
from training.learner.hypot import hypot, hypot_port
from training.learner.kernel import CompiledLoop, _distance_region, _hypot, _mod360, distance_keys
from training.learner.task import PENALTY_DIRECTION, ReachTask
from training.learner.trainer import Trainer

TINY_BUDGET = 1e-9


# -- float functions -------------------------------------------------------------------------
@njit  # not cached: numba's cache would keep a changed kernel function's old code
def _hypot_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = _hypot(a[i], b[i])
    return out


@njit(cache=True)
def _libm_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = math.hypot(a[i], b[i])
    return out


@njit(cache=True)
def _misc_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty((6, a.size))
    for i in range(a.size):
        out[0, i] = math.degrees(a[i])
        out[1, i] = (a[i] * 60.0) % 360.0
        out[2, i] = math.atan2(a[i], b[i])
        out[3, i] = math.cos(a[i])
        out[4, i] = math.sin(a[i])
        out[5, i] = math.exp(b[i] * 100.0)
    return out


def _bits(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).view(np.int64)


def _hypot_inputs(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Goal offsets as they occur (metres, mostly within ±10, some near 0), plus magnitudes
    spread over the whole exponent range and raw bit patterns."""
    rng = np.random.default_rng(seed)
    q = n // 4
    near = rng.uniform(-10.0, 10.0, (2, q))
    small = rng.uniform(-1.0, 1.0, (2, q)) * 10.0 ** rng.uniform(-8, 0, (2, q))
    wide = np.sign(rng.uniform(-1, 1, (2, q))) * 10.0 ** rng.uniform(-300, 300, (2, q))
    raw = rng.integers(0, 2**63 - 1, (2, n - 3 * q), dtype=np.int64).view(np.float64)
    a, b = np.concatenate([near, small, wide, raw], axis=1)
    return a, b


EDGE = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-310, 1e-320, 1.0, -1.0, 3.0,
        4.0, 0.5, 2.5, 1e-160, 1e160, 1.7976931348623157e308, -1.7976931348623157e308,
        math.inf, -math.inf, math.nan, 2.0**-1022, 2.0**-1023, 2.0**-1024, 2.0**-1074,
        0.1, 1e-17, 1e17]  # fmt: skip


def test_hypot_port_equals_cpython_on_edge_cases():
    """Every pair of special values (zeros, subnormals, the largest double, inf, nan).

    Mutation: ``max_e >= -1023`` -> ``max_e >= -1021`` fails on the subnormal pairs.
    """
    a = np.array([x for x in EDGE for _ in EDGE])
    b = np.array([y for _ in EDGE for y in EDGE])
    expected = [math.hypot(x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True)]
    assert np.array_equal(_bits(_hypot_many(a, b)), _bits(expected))
    python = [hypot_port(x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True)]
    assert np.array_equal(_bits(python), _bits(expected))


def test_hypot_port_equals_cpython_on_many_inputs():
    """2·10^6 pairs compiled, 10^5 in Python; numba's own hypot differs on some of them
    (the reason for the port; docs/speed.md measured ~0.6% on 10^7 offsets).

    Mutation: ``frac3 += lo * lo`` dropped fails; so does the 3.12 fma variant.
    """
    a, b = _hypot_inputs(2_000_000, seed=11)
    expected = _bits(list(map(math.hypot, a.tolist(), b.tolist())))
    assert np.array_equal(_bits(_hypot_many(a, b)), expected)
    assert np.count_nonzero(_bits(_libm_many(a, b)) != expected) > 1000
    k = 100_000
    python = list(map(hypot_port, a[:k].tolist(), b[:k].tolist()))
    assert np.array_equal(_bits(python), expected[:k])
    assert hypot(3.0, 4.0) == 5.0


def test_the_other_float_functions_match_python():
    """degrees, float %, atan2, cos, sin and exp: numba's equal CPython's bit for bit."""
    rng = np.random.default_rng(5)
    a, b = rng.uniform(-10, 10, 200_000), rng.uniform(-7, 7, 200_000)
    a[:4], b[:4] = [0.0, -0.0, -6.0, 6.0], [-0.0, 0.0, -1e-300, 7.0]
    got = _misc_many(a, b)
    la, lb = a.tolist(), b.tolist()
    expected = [
        [math.degrees(x) for x in la],
        [(x * 60.0) % 360.0 for x in la],
        [math.atan2(x, y) for x, y in zip(la, lb, strict=True)],
        [math.cos(x) for x in la],
        [math.sin(x) for x in la],
        [math.exp(y * 100.0) for y in lb],
    ]
    for row, ref in zip(got, expected, strict=True):
        assert np.array_equal(_bits(row), _bits(ref))


@njit  # not cached: numba's cache would keep a changed kernel function's old code
def _mod360_many(v: np.ndarray) -> np.ndarray:
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = _mod360(v[i])
    return out


def test_the_kernels_mod_360_is_pythons():
    """``_mod360`` skips ``fmod`` below 360 in magnitude: the same bits as ``v % 360.0``.

    Mutation: ``return 0.0 if v == 0.0 else v`` as ``return v`` fails (-0.0).
    """
    rng = np.random.default_rng(6)
    edge = [0.0, -0.0, 360.0, -360.0, 359.99999999999994, -359.99999999999994, -1e-20, 1e-300]
    edge += [180.0, -180.0, 720.0, -1e300, math.inf, -math.inf, math.nan, 5e-324, -5e-324]
    v = np.concatenate([edge, rng.uniform(-400, 400, 200_000), rng.uniform(-1e5, 1e5, 10_000)])
    assert np.array_equal(_bits(_mod360_many(v)), _bits([x % 360.0 for x in v.tolist()]))


@njit  # not cached: numba's cache would keep a changed kernel function's old code
def _region_many(x, y, edges, keys, bands, goal_r):
    out = np.empty((2, x.size), dtype=np.int64)
    for i in range(x.size):
        out[0, i], reached = _distance_region(x[i], y[i], edges, keys, bands, goal_r, goal_r**2)
        out[1, i] = reached
    return out


def _near_edges(edges, radius, seed):
    """Offsets at distances within a few ulps of every edge and of the radius, at random
    headings, and a spread of ordinary, tiny, huge and non-finite ones."""
    rng = np.random.default_rng(seed)
    radii = [c for c in (*edges, radius) if c > 0]
    r = np.concatenate(
        [
            np.array(radii)[rng.integers(0, len(radii), 200_000)]
            * (1 + rng.integers(-8, 9, 200_000) * 2.0**-53),
            rng.uniform(0, 4, 100_000),
            10.0 ** rng.uniform(-200, 200, 10_000),
        ]
    )
    t = rng.uniform(-math.pi, math.pi, r.size)
    x, y = r * np.cos(t), r * np.sin(t)
    x[:6], y[:6] = [0.0, -0.0, math.nan, math.inf, 1e-310, 3e155], [0.0, 0.0, 1.0, 1.0, 0.0, 3e155]
    return x, y


@pytest.mark.parametrize(
    ("edges", "radius"),
    [((0.0, 0.5, 1.0, 1.5, 2.0, 2.5), 0.5), ((-1.0, 0.0, 0.3, 0.7), 0.3), ((0.1, 1e160), 0.2)],
)
def test_the_distance_region_is_the_exact_hypots(edges, radius):
    """The squared-distance shortcut gives the bin and the goal test of CPython's
    ``math.hypot`` on offsets within ulps of every edge and of the radius.

    Mutation: ``BAND`` narrowed to ``2.0**-52`` (one ulp) fails.
    """
    x, y = _near_edges(edges, radius, seed=7)
    keys, bands = distance_keys(edges, radius)
    got = _region_many(x, y, np.array(edges), keys, bands, radius)
    dist = [math.hypot(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)]
    assert got[0].tolist() == [bin_index(edges, d) for d in dist]
    assert got[1].tolist() == [int(d <= radius) for d in dist]


# -- the kernel against the readable loop ------------------------------------------------------
class _Slipping(SteeringBackend):
    """The steering snake with a lateral slip, so every term of the pose update counts.

    The slip depends on the shape, not on the node's number: the compiled loop expands
    nodes ahead of need, so it numbers them in another order than the readable loop.
    """

    def _move(self, node: int, action: int):
        dx, _, dyaw = super()._move(node, action)
        assert self.graph is not None
        return dx, 0.37 * dx * dyaw + 1e-3 * (sum(self.graph.states[node].angles) % 7), dyaw


def _trainer(config, pure: bool, gain: float = 0.3) -> Trainer:
    backend = _Slipping(None, config.task.actions_deg, 0.1, gain, pure)
    trainer = Trainer(config, backend=backend)
    backend.graph = trainer.graph
    return trainer


def _pair(config, gain=0.3):
    return _trainer(config, True, gain), _trainer(config, False, gain)


CASES = {
    # name: (overrides, trials)
    "N2-p0": ({"robot.units": 2, "encoding.past": 0, "task.goal": (-1.0, 1.0)}, 400),
    "N3-p2": ({}, 600),
    "N3-p2-sparse": ({"learning.qtable_budget_mb": TINY_BUDGET}, 400),
    "N5-p4": ({"robot.units": 5, "encoding.past": 4}, 400),
    "N5-p6-sparse": (
        {"robot.units": 5, "encoding.past": 6, "learning.qtable_budget_mb": 0.01},
        300,
    ),
    "N4-p3-three-actions": (
        {"robot.units": 4, "encoding.past": 3, "task.actions_deg": (-5, 5, 10)},
        300,
    ),
    "N3-p1-t-half": ({"encoding.past": 1, "learning.temperature": 0.5, "learning.seed": 9}, 400),
    "N7-p16-sparse": ({"robot.units": 7, "encoding.past": 16}, 200),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_kernel_matches_the_readable_loop(case):
    """Same history, same Q-table bytes, same place in the uniform stream.

    Mutations tried: the kernel's ``steps >= max_steps`` as ``>`` fails four cases (timeouts
    one step longer).  Its goal distance through numba's ``math.hypot`` passes here (a
    1-ulp difference rarely flips a bin on these small runs):
    ``test_kernel_goal_distance_is_cpythons_at_the_radius`` catches that one.
    """
    overrides, trials = CASES[case]
    config = learner_config(**{"task.max_steps": 40, **overrides})
    compiled, readable = _pair(config)
    compiled.run_trials(trials // 2)
    readable.run_trials(trials // 2)
    compiled.run_trials(trials - trials // 2)  # a second call continues the same state
    readable.run_trials(trials - trials // 2)
    assert_same_run(compiled, readable)
    assert len(set(compiled.history.outcome)) >= 3  # goals, penalties and timeouts occur
    if "sparse" in case:
        assert compiled.qtable.kind == "sparse"
    assert compiled._loop is not None and readable._loop is None


#: Goal offsets whose CPython distance is 0.5000000000000001 (outside the 0.5 m goal
#: radius) while the C library's ``hypot`` (numba's ``math.hypot``) gives exactly 0.5.
ULP_GOALS = [
    (-0.25214924789333104, 0.43176470071883777),
    (-0.46984027578308485, 0.17102665070706036),
    (-0.15141739037291932, 0.4765215356021751),
]


@pytest.mark.parametrize("goal", ULP_GOALS)
def test_kernel_goal_distance_is_cpythons_at_the_radius(goal):
    """A head that does not move, a goal one ulp outside the radius by CPython's hypot
    (and behind the head): a direction penalty on both loops, not a success.

    Mutation: the kernel's ``_hypot`` replaced by ``math.hypot`` fails this (success);
    the paper's 2,000-trial check in ``benchmarks/train_speed.py`` does not notice it.
    """
    assert math.hypot(*goal) > 0.5 >= float(_libm_many(np.array([goal[0]]), np.array([goal[1]]))[0])
    config = learner_config(**{"task.start": (0.0, 0.0, 0.0), "task.goal": goal})
    results = []
    for pure in (True, False):
        trainer = Trainer(config, backend=constant_backend((0.0, 0.0, 0.0), pure=pure))
        trainer.run_trials(3)
        results.append(trainer)
    assert results[0].history.outcome == [PENALTY_DIRECTION] * 3
    assert_same_run(*results)


def test_kernel_crosses_uniform_blocks_mid_trial():
    """Over 65,536 steps: a block boundary falls inside a trial and the run stays equal."""
    compiled, readable = _pair(learner_config())
    compiled.run_trials(4000)
    readable.run_trials(4000)
    ends = np.cumsum(compiled.history.steps)
    assert ends[-1] > 1 << 16 and (1 << 16) not in ends  # mid-trial
    assert compiled.state_arrays()[1]["draw_index"] == ends[-1] - (1 << 16)
    assert_same_run(compiled, readable)


@pytest.mark.parametrize("units", [3, 5])
def test_replay_pose_and_state_at_every_step(units):
    """The kernel's trace replayed through ReachTask: at every step the encoded state before
    the action and the head pose after it are equal.

    Mutation: ``x + c * dx - sn * dy`` as ``x - sn * dy + c * dx`` fails on the pose.
    """
    config = learner_config(**{"robot.units": units, "encoding.past": 3, "task.max_steps": 60})
    trainer = _trainer(config, pure=True)
    trainer.run_trials(50)  # learn a little first, so the traced trials differ
    loop = trainer._loop
    assert loop is not None
    n = 3000
    trace = (np.zeros((n, 3)), np.full((n, 2), -1, dtype=np.int64))
    _, steps, _, _, _ = loop.run(
        40, trainer.qtable, trainer._draws, trainer._draw_index, trainer._new_block, trace
    )
    total = min(int(steps.sum()), n)
    assert total > 500
    poses, states = trace
    backend = _Slipping(trainer.graph, config.task.actions_deg, 0.1, 0.3, pure=False)
    task = Episode(ReachTask(config.task), backend, trainer.graph, trainer.encoder)
    k = 0
    for trial_steps in steps.tolist():
        task.reset()
        for _ in range(trial_steps):
            if k == total:
                break
            assert task.state() == states[k, 0]
            task.step(int(states[k, 1]))
            assert task.pose == tuple(poses[k].tolist())
            k += 1
    assert k == total


# -- misses, growth and resumes ------------------------------------------------------------------
class _Counting(SteeringBackend):
    """Counts how often each pair is asked (the compiled loop asks once)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.asked: dict[tuple[int, int], int] = {}

    def transition(self, node, action):
        self.asked[(node, action)] = self.asked.get((node, action), 0) + 1
        return super().transition(node, action)


def test_lazy_misses_equal_a_prefilled_table():
    """A run that stops for every new node and displacement equals one on tables filled
    before the first step (the whole graph expanded, every pair asked)."""
    config = learner_config(**{"robot.units": 4, "encoding.past": 3, "task.max_steps": 60})
    lazy_backend = _Counting(None, config.task.actions_deg, 0.1, 0.3)
    lazy = Trainer(config, backend=lazy_backend)
    lazy_backend.graph = lazy.graph
    lazy.run_trials(300)
    assert lazy._loop is not None and lazy._loop.stops > 100
    assert set(lazy_backend.asked.values()) == {1}

    full_backend = _Counting(None, config.task.actions_deg, 0.1, 0.3)
    full = Trainer(config, backend=full_backend)
    full_backend.graph = full.graph
    full.graph.expand_all()
    for node, action, _ in list(full.graph.edges()):
        full_backend.transition(node, action)
    loop = CompiledLoop(full.config, full.graph, full.encoder, full_backend)
    loop.load_all_pairs()
    full._loop = loop
    full.run_trials(300)
    assert loop.stops <= 3  # only new uniform blocks
    assert_same_run(lazy, full)


def test_real_cache_miss_mid_run_equals_prefilled(tmp_path):
    """N = 2 on real PyBullet primitives: a cold cache filled as the kernel meets each miss
    gives the history of a run on a cache pre-filled before training."""
    config = load_config(
        **{
            "robot.units": 2,
            "encoding.past": 2,
            "task.goal": (-1.0, 1.0),
            "task.max_steps": 60,
            "learning.trials": 150,
        }
    )
    from training.run import prefill_cache

    with Trainer(config, cache_dir=str(tmp_path / "cold")) as cold:
        cold.learn()
        assert cold.backend.primitives_simulated > 5
        assert cold._loop is not None and cold._loop.batch > 1
        simulated = list(cold.backend.cache.entries)  # type: ignore[attr-defined]
    with Trainer(config, cache_dir=str(tmp_path / "one")) as one:  # no look-ahead at all
        one._loop = CompiledLoop(one.config, one.graph, one.encoder, one.backend)
        one._loop.batch = 1
        one.backend.known = lambda node, action: None  # type: ignore[method-assign]
        one.learn()
        # Expanding ahead simulates nothing more, nothing sooner.
        assert list(one.backend.cache.entries) == simulated  # type: ignore[attr-defined]
    assert_same_run(cold, one)
    with Trainer(config, cache_dir=str(tmp_path / "warm")) as warm:
        prefill_cache(warm, jobs=1)
        assert warm.backend.primitives_simulated == 0
        warm.learn()
        assert warm.backend.primitives_simulated == 0
    assert_same_run(cold, warm)


def test_hash_table_grows_mid_trial_and_keeps_its_entries():
    config = learner_config(**{"encoding.past": 6, "learning.qtable_budget_mb": TINY_BUDGET})
    compiled, readable = _pair(config)
    compiled.run_trials(200)
    readable.run_trials(200)
    assert compiled.qtable.hash.keys.size >= 2 * len(compiled.qtable.hash) > 1000
    assert_same_run(compiled, readable)


@pytest.mark.parametrize("budget", [256.0, TINY_BUDGET])
def test_compiled_checkpoint_resume_is_exact(budget):
    config = learner_config(**{"learning.qtable_budget_mb": budget})
    whole, _ = steering_trainer(config, gain=0.3)
    whole.run_trials(500)
    first, _ = steering_trainer(config, gain=0.3)
    first.run_trials(230)
    arrays, meta = first.state_arrays()
    resumed, _ = steering_trainer(config, gain=0.3)
    resumed.load_state_arrays(arrays, meta)
    resumed.run_trials(270)
    assert_same_run(whole, resumed)


def test_a_checkpoint_in_the_older_format_resumes_exactly():
    """Checkpoints used to hold the dense table whole and the uniform block itself; one
    resumed from such a file, checkpointed again before a new block and resumed again
    continues the run exactly.

    Mutation: dropping the ``draws`` fallback in ``Trainer.state_arrays`` fails this (the
    second resume draws a fresh block at the old index).
    """
    config = learner_config()
    whole, _ = steering_trainer(config, gain=0.3)
    whole.run_trials(500)
    first, _ = steering_trainer(config, gain=0.3)
    first.run_trials(230)
    arrays, meta = first.state_arrays()
    old = {k: v for k, v in arrays.items() if not k.startswith("q_")}
    old["q_dense"] = first.qtable.to_arrays()["dense"]
    old["draws"] = first._draws.copy()
    old_meta = {k: v for k, v in meta.items() if k != "block_rng"}
    second, _ = steering_trainer(config, gain=0.3)
    second.load_state_arrays(old, old_meta)
    second.run_trials(5)  # not a new block: the draws come from the loaded one
    assert second._block_state is None
    arrays, meta = second.state_arrays()
    third, _ = steering_trainer(config, gain=0.3)
    third.load_state_arrays(arrays, meta)
    third.run_trials(265)
    assert_same_run(whole, third)


def test_stop_request_is_honoured_between_slices():
    trainer, _ = steering_trainer(learner_config(), gain=0.3)
    trainer.stop_requested = True
    trainer.run_trials(1000)
    assert len(trainer.history) == 0


# -- the state index must fit int64 -------------------------------------------------------------
@pytest.mark.parametrize(("past", "ok"), [(16, True), (52, True), (53, False), (64, False)])
def test_state_index_must_fit_int64(past, ok):
    """360 x (2^(p+1) - 1) x 2 entries: p = 52 fits int64, p = 53 does not."""
    if ok:
        config = load_config(**{"encoding.past": past})
        enc = StateEncoder(config.encoding, 2)
        assert enc.n_states * 2 < 2**63
    else:
        with pytest.raises(ConfigError, match="int64"):
            load_config(**{"encoding.past": past})


class _ImpureView:
    """A real cached backend that calls itself impure, so the trainer runs the readable
    loop (``ReachTask`` + ``select_action`` + eq. 1) on exactly the same primitives."""

    pure = False

    def __init__(self, backend) -> None:
        self._backend = backend
        self.name = backend.name

    def __getattr__(self, name: str):
        return getattr(self._backend, name)


@pytest.mark.parametrize(
    ("units", "past"),
    [(5, 4), (6, 5)],
)
def test_kernel_matches_the_readable_loop_on_a_real_cache(tmp_path, units, past):
    """The compiled loop against the readable loop on real PyBullet primitives.

    The kernel-vs-readable cases above run on kinematic fakes; this one reads the real
    memo (shapes, mirror couples, the exact floats PyBullet gave).  Mutation tried: the
    kernel reading the other action's displacement (``displacement[pair ^ 1]`` in
    ``training/learner/kernel.py``) fails it, as does swapping ``dx``/``dy`` in its pose update.
    """
    config = load_config(
        **{
            "robot.units": units,
            "encoding.past": past,
            "task.goal": (-0.8, 0.4),
            "task.max_steps": 80,
            "learning.trials": 300,
        }
    )
    cache_dir = str(tmp_path / "cache")
    with Trainer(config, cache_dir=cache_dir) as compiled:
        compiled.learn()
    with Trainer(config, cache_dir=cache_dir) as reference:
        reference.backend = _ImpureView(reference.backend)
        reference.learn()
        assert reference._loop is None and compiled._loop is not None
        assert reference.backend.primitives_simulated == 0  # all read from the same file
    assert_same_run(compiled, reference)
    # Direction penalties occur (only the integrated head pose can cause them), and so do
    # joint penalties and timeouts; a random-ish N <= 5 gait rarely reaches a goal here.
    assert {PENALTY_DIRECTION, 2, 3} <= set(compiled.history.outcome)
