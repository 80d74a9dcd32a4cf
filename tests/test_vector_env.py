"""The batched vector env: B envs in one compiled call, bit for bit B single envs.

Each id's ``make_vec`` env is compared with B single envs (``gymnasium.make``, the
TimeLimit wrapper included) under the same random actions, with Gymnasium 1.x's
NEXT_STEP autoreset applied to the singles by hand: obs, rewards, terminated and
truncated identical on every step.  N = 3 and a short cap make episodes end often."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import snake_bullet  # noqa: F401  (registers the envs)
from snake_bullet.errors import ConfigError
from training.envs.vector import TaskVectorEnv
from training.learner.config import CONFIG_DIR, load_config

B, STEPS, CAP = 6, 120, 25


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("primitives"))


def _singles_run(env_id, cache_dir, actions, **kwargs):
    envs = [
        gymnasium.make(env_id, units=3, cache_dir=cache_dir, max_episode_steps=CAP, **kwargs)
        for _ in range(B)
    ]
    obs = np.stack([e.reset(seed=i)[0] for i, e in enumerate(envs)])
    rows = [(obs, None, None, None)]
    done = [False] * B
    for t in range(len(actions)):
        out = []
        for i, env in enumerate(envs):
            if done[i]:  # NEXT_STEP: this step resets
                out.append((env.reset()[0], 0.0, False, False))
                done[i] = False
                continue
            o, r, term, trunc, _ = env.step(int(actions[t, i]))
            done[i] = term or trunc
            out.append((o, r, term, trunc))
        rows.append(tuple(np.array(col) for col in zip(*out, strict=True)))
    for env in envs:
        env.close()
    return rows


def _make_vec(env_id, cache_dir, **kwargs):
    return gymnasium.make_vec(
        env_id, num_envs=B, vectorization_mode="vector_entry_point", units=3,
        cache_dir=cache_dir, **kwargs,
    )  # fmt: skip


@pytest.mark.parametrize(
    "env_id", ["SnakeBullet/Reach-v0", "SnakeBullet/Forward-v0", "SnakeBullet/Waypoints-v0"]
)
def test_vector_env_equals_single_envs_bit_for_bit(cache_dir, env_id):
    """Mutation caught: the pose composed as ``x + (c dx - s dy)`` (Forward's rewards
    change in the last bits).  Not caught: truncation only when not terminated (the
    two rarely meet in 120 steps).  Smoke test (seconds)."""
    kwargs = {}
    if env_id.endswith("Waypoints-v0"):  # close waypoints, so N = 3 reaches some
        kwargs["config"] = load_config(
            CONFIG_DIR / "waypoints.toml",
            **{"task.waypoints": [[-0.102, 0.0], [-0.104, 0.0]], "task.goal_radius": 0.1},
        )
    actions = np.random.default_rng(3).integers(0, 2, size=(STEPS, B))
    singles = _singles_run(env_id, cache_dir, actions, **kwargs)
    venv = _make_vec(env_id, cache_dir, max_episode_steps=CAP, **kwargs)
    assert isinstance(venv, TaskVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=0)
    assert info == {} and obs.tobytes() == singles[0][0].tobytes()
    ends = rewarded = 0
    for t in range(STEPS):
        o, r, term, trunc, info = venv.step(actions[t])
        so, sr, sterm, strunc = singles[t + 1]
        assert o.tobytes() == so.astype(np.int64).tobytes(), t
        assert r.tobytes() == sr.astype(np.float64).tobytes(), t
        assert (term == sterm).all() and (trunc == strunc).all(), t
        ends += int(term.sum() + trunc.sum())
        rewarded += int((r != 0).sum())
        assert venv.observation_space.contains(o)
    assert ends > B and rewarded > 0  # episodes ended and were reset; rewards were paid
    venv.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"obs_mode": "continuous"}, "obs_mode"),
        ({"backend": "continuous"}, "backend"),
        ({"waypoints_random": True}, "fixed waypoints only"),
    ],
)
def test_the_vector_env_refuses_what_it_cannot_batch(cache_dir, kwargs, message):
    env_id = "SnakeBullet/Reach-v0"
    if kwargs.pop("waypoints_random", False):
        env_id = "SnakeBullet/Waypoints-v0"
        kwargs["config"] = load_config(CONFIG_DIR / "waypoints_random.toml")
    with pytest.raises(ConfigError, match=message):
        _make_vec(env_id, cache_dir, **kwargs)
