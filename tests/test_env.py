"""``SnakeBullet/Reach-v0``: registration, spaces, the paper's rewards, and agreement
with the trainer's own task stepper.  N = 3 on the cached backend keeps it fast:
every primitive is simulated once into a per-module cache directory."""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker

import snake_bullet  # noqa: F401  (registers the envs)
from snake_bullet.backends import make_backend
from snake_bullet.envs import ENVS, TASK_ENVS, register_envs
from snake_bullet.errors import ConfigError
from snake_bullet.rollout import bouncing_gait
from training.envs.reach import ReachEnv
from training.learner.assembly import Episode, make_graph
from training.learner.config import TaskConfig, load_config
from training.learner.encoding import StateEncoder
from training.learner.task import ReachTask
from training.learner.trainer import Trainer

ENV_ID = "SnakeBullet/Reach-v0"
UNITS = 3
GAIT = [1 if c == "+" else 0 for c in bouncing_gait(24)]


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("primitives"))


def _env(cache_dir: str, **kwargs: object) -> ReachEnv:
    return ReachEnv(units=UNITS, cache_dir=cache_dir, **kwargs)  # type: ignore[arg-type]


# -- registration ------------------------------------------------------------------------
def test_registered_with_the_paper_step_cap():
    spec = gymnasium.spec(ENV_ID)
    assert spec.max_episode_steps == TaskConfig().max_steps == 400
    assert spec.entry_point == "training.envs.reach:ReachEnv"
    assert [e[0] for e in ENVS] == [ENV_ID]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a second registration must not warn 'overriding'
        register_envs()


def test_make_wraps_in_a_time_limit(cache_dir):
    env = gymnasium.make(ENV_ID, units=UNITS, cache_dir=cache_dir, max_episode_steps=3)
    try:
        env.reset(seed=1)
        ends = [env.step(a)[2:4] for a in (1, 0, 1)]
        assert ends == [(False, False), (False, False), (False, True)]  # truncated, not terminated
    finally:
        env.close()


def test_module_prefixed_id_imports_the_package(cache_dir):
    env = gymnasium.make(f"snake_bullet:{ENV_ID}", units=UNITS, cache_dir=cache_dir)
    try:
        assert isinstance(env.unwrapped, ReachEnv)
    finally:
        env.close()


# -- Gymnasium's checker -----------------------------------------------------------------
@pytest.mark.parametrize("obs_mode", ["paper", "continuous"])
def test_check_env(cache_dir, obs_mode):
    """Gymnasium's full check, render modes included: it makes the env once per mode in
    ``metadata["render_modes"]``, and ``human`` needs a display.  Without one the render
    check is the ``rgb_array`` env's alone (``tests/test_viewer.py`` has ``human``)."""
    from snake_bullet.render.viewer import display_problem

    env = gymnasium.make(
        ENV_ID,
        units=UNITS,
        cache_dir=cache_dir,
        obs_mode=obs_mode,
        render_mode="rgb_array",
        speed=math.inf,  # the human env that check_env makes does not wait
    )
    headless = display_problem() is not None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped, skip_render_check=headless)
            if headless:
                env_render_passive_checker(env.unwrapped)
        messages = [str(w.message) for w in caught]
        # The goal distance has no upper bound, so the continuous Box's is +inf.
        expected = ["maximum value is infinity"] if obs_mode == "continuous" else []
        assert len(messages) == len(expected)
        assert all(e in m for e, m in zip(expected, messages, strict=True))
    finally:
        env.close()


@pytest.mark.skipif(sys.platform != "linux", reason="an X11 display is Linux's")
def test_check_env_with_its_defaults_on_a_headless_machine(cache_dir, monkeypatch):
    """No ``DISPLAY`` and no Xvfb: ``check_env`` with its defaults passes for every
    registered id (it makes the env once per mode the instance lists, and ``human``
    is not listed here), while ``render_mode="human"`` is still refused in one line."""
    monkeypatch.delenv("DISPLAY", raising=False)
    ids = [e for e in gymnasium.registry if e.startswith("SnakeBullet/")]
    assert ids == [e[0] for e in ENVS + TASK_ENVS]
    for env_id in ids:
        env = gymnasium.make(env_id, units=UNITS, cache_dir=cache_dir)
        try:
            assert env.unwrapped.metadata["render_modes"] == ["rgb_array"]
            check_env(env.unwrapped)
        finally:
            env.close()
        with pytest.raises(ConfigError) as refused:
            gymnasium.make(env_id, units=UNITS, cache_dir=cache_dir, render_mode="human")
        assert str(refused.value) == (
            "no display for the PyBullet GUI window: DISPLAY is not set "
            "(run on a desktop, or under xvfb-run)"
        )
    assert ReachEnv.metadata["render_modes"] == ["human", "rgb_array"]  # make passes human on


# -- spaces ------------------------------------------------------------------------------
def test_spaces_follow_the_config(cache_dir):
    env = _env(cache_dir, past=4)
    try:
        assert env.action_space == gymnasium.spaces.Discrete(2)
        assert env.observation_space.nvec.tolist() == [6, 10, 6, 3, 3, 3, 3]
    finally:
        env.close()
    env = _env(cache_dir, obs_mode="continuous")
    try:
        assert env.observation_space.shape == (3 + UNITS,)
        assert env.observation_space.high[3:] == pytest.approx([math.radians(25)] * UNITS)
    finally:
        env.close()


def test_paper_observation_is_the_learner_state(cache_dir):
    """Bins match the encoder's index; history slots are its code, newest first."""
    env = _env(cache_dir, past=4)
    try:
        obs, info = env.reset(seed=0)
        assert obs[3:].tolist() == [0, 0, 0, 0]  # nothing taken yet: every slot "empty"
        taken: list[int] = []
        for action in GAIT[:8]:
            obs, _, terminated, _, info = env.step(action)
            assert not terminated
            taken.append(action)
            d, r, a, code = env.encoder.unravel(info["state"])
            assert obs[:3].tolist() == [d, r, a]
            newest_first = [x + 1 for x in reversed(taken[-4:])]
            assert obs[3:].tolist() == newest_first + [0] * (4 - len(newest_first))
            assert env.encoder.history.decode(code) == tuple(taken[-4:])
            assert env.observation_space.contains(obs)
    finally:
        env.close()


def test_continuous_observation(cache_dir):
    env = _env(cache_dir, obs_mode="continuous")
    try:
        obs, info = env.reset(seed=0)
        for action in GAIT[:6]:
            obs, _, _, _, info = env.step(action)
        assert obs[0] == info["distance"]
        assert math.degrees(math.atan2(obs[1], obs[2])) == pytest.approx(info["direction_deg"])
        assert obs[3:] == pytest.approx([math.radians(a) for a in info["angles"]])
    finally:
        env.close()


# -- rewards and episode end -------------------------------------------------------------
def _run(env: ReachEnv, actions: list[int]) -> list[tuple]:
    env.reset(seed=0)
    out = []
    for action in actions:
        step = env.step(action)
        out.append(step)
        if step[2] or step[3]:
            break
    return out


def _assert_terms_sum(steps: list[tuple]) -> None:
    for _, reward, _, _, info in steps:
        assert reward == info["reward_goal"] + info["reward_direction"] + info["reward_joint"]


def test_joint_penalty_ends_the_episode(cache_dir):
    env = _env(cache_dir)
    try:
        steps = _run(env, [0] * 10)  # the sixth −5° would take the head to −30°
        _assert_terms_sum(steps)
        assert len(steps) == 6
        _, reward, terminated, truncated, info = steps[-1]
        assert (reward, terminated, truncated) == (-50.0, True, False)
        assert info["outcome"] == "penalty_joint" and info["reward_joint"] == -50.0
        assert info["angles"][0] == -25  # the refused action did not move the snake
        with pytest.raises(ResetNeeded):
            env.step(0)
    finally:
        env.close()


def test_direction_penalty(cache_dir):
    # Start facing −x with the goal ~101° to the right; one step turns the head ~4°.
    env = _env(cache_dir, goal=(0.2, 1.0))
    try:
        steps = _run(env, [1])
        _assert_terms_sum(steps)
        _, reward, terminated, _, info = steps[0]
        assert (reward, terminated, info["outcome"]) == (-50.0, True, "penalty_direction")
        assert abs(info["direction_deg"]) > 90.0
    finally:
        env.close()


def test_success(cache_dir):
    # Put the goal just over its radius away, along the first step's displacement.
    probe = _env(cache_dir)
    try:
        probe.reset(seed=0)
        x1, y1, _ = probe.step(1)[4]["pose"]
    finally:
        probe.close()
    x0, y0, _ = TaskConfig().start_pose
    moved = math.hypot(x1 - x0, y1 - y0)
    assert moved > 1e-4
    reach = 0.5 + moved / 2
    goal = (x0 + (x1 - x0) / moved * reach, y0 + (y1 - y0) / moved * reach)
    env = _env(cache_dir, goal=goal)
    try:
        steps = _run(env, [1])
        _assert_terms_sum(steps)
        _, reward, terminated, _, info = steps[0]
        assert (reward, terminated, info["outcome"], info["is_success"]) == (
            100.0,
            True,
            "success",
            True,
        )
    finally:
        env.close()


def test_own_step_cap_truncates_with_timeout(cache_dir):
    env = _env(cache_dir, max_episode_steps=4)
    try:
        steps = _run(env, GAIT)
        assert len(steps) == 4
        assert steps[-1][2:4] == (False, True)
        assert steps[-1][4]["outcome"] == "timeout"
    finally:
        env.close()


def test_reset_is_deterministic_and_seeds_np_random(cache_dir):
    env = _env(cache_dir)
    try:
        first = [s[0].tolist() for s in _run(env, GAIT[:10])]
        obs, _ = env.reset(seed=7)
        a = env.np_random.random()
        second = [s[0].tolist() for s in _run(env, GAIT[:10])]
        env.reset(seed=7)
        assert env.np_random.random() == a
        assert first == second
        assert obs.tolist() == env.reset(seed=123)[0].tolist()  # the task ignores the seed
    finally:
        env.close()


# -- agreement with the trainer's path ---------------------------------------------------
def test_env_matches_reach_task_step_for_step(cache_dir):
    config = load_config(**{"robot.units": UNITS})
    graph = make_graph(config)
    encoder = StateEncoder(config.encoding, len(config.task.actions_deg))
    backend = make_backend(
        "cached", config.body, graph, config.task.start_pose, cache_dir=cache_dir
    )
    task = Episode(ReachTask(config.task), backend, graph, encoder)
    env = ReachEnv(config=config, cache_dir=cache_dir)
    try:
        _, info = env.reset(seed=3)
        assert info["state"] == task.reset()
        for action in GAIT:
            result = task.step(action)
            _, reward, terminated, _, info = env.step(action)
            assert info["pose"] == task.pose  # bit for bit
            assert info["angles"] == task.angles
            assert info["state"] == task.state()
            assert reward == result.reward
            assert terminated == (result.outcome is not None)
            if terminated:
                break
    finally:
        env.close()
        backend.close()


def test_env_replays_the_trainer_greedy_rollout(cache_dir):
    config = load_config(**{"robot.units": UNITS, "learning.trials": 40})
    with Trainer(config, cache_dir=cache_dir) as trainer:
        trainer.learn()
        rollout = trainer.greedy_rollout()
    assert rollout["steps"] >= 1
    assert any(Path(cache_dir).glob(f"primitives-N{UNITS}-*.sbc"))  # saved on close
    env = gymnasium.make(ENV_ID, config=config, cache_dir=cache_dir)
    try:
        _, info = env.reset(seed=0)
        poses, shapes = [info["pose"]], [info["angles"]]
        for action in rollout["actions"]:
            _, _, terminated, _, info = env.step(action)
            poses.append(info["pose"])
            shapes.append(info["angles"])
        assert poses == rollout["poses"]
        assert shapes == rollout["shapes"]
        if rollout["outcome"] != "timeout":
            assert terminated and info["outcome"] == rollout["outcome"]
        assert info["distance"] == rollout["final_distance"]
    finally:
        env.close()


def test_full_backend_agrees_with_the_cache(cache_dir):
    """The memo is exact up to the solver's rounding (docs/cache.md#why-it-is-exact): ~3e-7 m
    over 12 steps."""
    poses = {}
    for backend in ("cached", "full"):
        env = _env(cache_dir, backend=backend)
        try:
            poses[backend] = [s[4]["pose"] for s in _run(env, GAIT[:12])]
        finally:
            env.close()
    assert len(poses["full"]) == 12
    assert np.allclose(poses["cached"], poses["full"], rtol=0, atol=1e-5)


# -- rendering ---------------------------------------------------------------------------
@pytest.mark.parametrize(("backend", "camera"), [("cached", "overview"), ("continuous", "follow")])
def test_render_rgb_array(cache_dir, backend, camera):
    env = _env(cache_dir, backend=backend, camera=camera, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        for action in GAIT[:3]:
            env.step(action)
        frame = env.render()
        assert isinstance(frame, np.ndarray)
        assert frame.shape == (180, 240, 3) and frame.dtype == np.uint8
        assert frame.std() > 1.0  # not a blank image
        if camera == "overview":  # the goal disc is in view
            r, g, b = (frame[..., i].astype(int) for i in range(3))
            assert ((g > r + 60) & (g > b + 60)).sum() > 50
    finally:
        env.close()


def test_render_without_mode_returns_none(cache_dir):
    env = _env(cache_dir)
    try:
        env.reset(seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert env.render() is None
    finally:
        env.close()


def test_bad_arguments_fail_at_the_boundary(cache_dir):
    from snake_bullet.errors import ConfigError

    for kwargs in (
        {"obs_mode": "pixels"},
        {"render_mode": "pixels"},
        {"info": "none"},
        {"speed": 0},
        {"camera": "side"},
        {"max_episode_steps": 0},
        {"backend": "gpu"},
    ):
        with pytest.raises(ConfigError):
            _env(cache_dir, **kwargs)


def test_actions_outside_the_space_are_refused(cache_dir):
    """The integer fast path keeps Discrete's rule.  Mutation: accepting any index >= 0
    lets ``step(2)`` through (an IndexError deep in the task)."""
    from snake_bullet.errors import ConfigError

    env = _env(cache_dir)
    try:
        env.reset(seed=0)
        for bad in (2, -1, 1.0, "1", np.int64(2), np.array([1]), None):
            with pytest.raises(ConfigError, match="action"):
                env.step(bad)
        for good in (np.int64(1), np.array(0), 1):
            assert env.step(good)[4]["steps"] >= 1
    finally:
        env.close()


# -- close, then reset (Stable-Baselines3's checker closes before its NaN check) ---------
def test_reset_after_close_opens_what_close_released(cache_dir):
    """Mutation: without the re-open in ``reset`` the second reset raises AttributeError."""
    env = _env(cache_dir, render_mode="rgb_array")
    try:
        first = [s[0].tolist() for s in _run(env, GAIT[:6])]
        env.render()
        env.close()
        with pytest.raises(ResetNeeded):
            env.step(1)
        with pytest.raises(ResetNeeded):
            env.render()
        env.close()  # twice is fine
        assert [s[0].tolist() for s in _run(env, GAIT[:6])] == first  # same episode again
        assert env.render().shape == (180, 240, 3)
    finally:
        env.close()


@pytest.mark.parametrize("obs_mode", ["paper", "continuous"])
def test_stable_baselines3_check_env(cache_dir, obs_mode):
    """SB3's full checker, render check included (it renders, closes, then resets)."""
    sb3_checker = pytest.importorskip(
        "stable_baselines3.common.env_checker",
        reason="stable-baselines3 is not installed (it needs torch; not a test dependency)",
    )
    env = gymnasium.make(
        ENV_ID, units=UNITS, cache_dir=cache_dir, obs_mode=obs_mode, render_mode="rgb_array"
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the continuous Box's infinite bound
            sb3_checker.check_env(env.unwrapped, warn=True, skip_render_check=False)
    finally:
        env.close()


# -- info="minimal" and the vector path -------------------------------------------------
def test_minimal_info_keeps_outcome_and_terms_and_changes_nothing_else(cache_dir):
    """Mutation: returning the full dict in minimal mode fails the key sets."""
    steps = {}
    for mode in ("full", "minimal"):
        env = _env(cache_dir, info=mode)
        try:
            env.reset(seed=0)
            steps[mode] = _run(env, [0] * 10)  # ends on the joint penalty, step 6
        finally:
            env.close()
    full, minimal = steps["full"], steps["minimal"]
    for (o1, r1, te1, tr1, _), (o2, r2, te2, tr2, _) in zip(full, minimal, strict=True):
        assert (o1.tolist(), r1, te1, tr1) == (o2.tolist(), r2, te2, tr2)
    *running, last = minimal
    assert all(info == {"is_success": False} for *_, info in running)
    assert last[4] == {
        "is_success": False,
        "outcome": "penalty_joint",
        "reward_goal": 0.0,
        "reward_direction": 0.0,
        "reward_joint": -50.0,
    }
    assert {k: full[-1][4][k] for k in last[4]} == last[4]
    assert len({id(s[4]) for s in minimal}) == len(minimal)  # a new dict every step


def test_make_vec_sync(cache_dir):
    """``gymnasium.make_vec`` builds a SyncVectorEnv of registered envs with the kwargs;
    each sub-env is the single env, step for step."""
    vec = gymnasium.make_vec(
        ENV_ID,
        num_envs=3,
        vectorization_mode="sync",
        units=UNITS,
        cache_dir=cache_dir,
        info="minimal",
    )
    single = gymnasium.make(ENV_ID, units=UNITS, cache_dir=cache_dir)
    try:
        assert isinstance(vec, gymnasium.vector.SyncVectorEnv)
        obs, infos = vec.reset(seed=0)
        one, _ = single.reset(seed=0)
        assert obs.shape == (3, *single.observation_space.shape)
        for action in GAIT[:5]:
            obs, rewards, terminated, truncated, infos = vec.step(np.array([action, 1, 0]))
            one, reward, *_ = single.step(action)
            assert obs[0].tolist() == one.tolist() and rewards[0] == reward
            assert not (terminated.any() or truncated.any())
        assert infos["is_success"].tolist() == [False, False, False]
        assert "pose" not in infos
    finally:
        vec.close()
        single.close()
