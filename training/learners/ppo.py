"""PPO from Stable-Baselines3 on ``SnakeBullet/Reach-v0``: the optional deep-RL baseline.

The one home of PPO in the package: the env it trains on (the registered env with the
paper's step cap, wrapped to record each episode and, where asked, to add a progress
term to the reward), the model's settings, training, the greedy rollout, save and load.
``benchmarks/ppo_baseline.py`` runs the study on top of this module.  It needs the
``ppo`` extra (stable-baselines3, after a CPU build of torch: README); without it,
:func:`training.learners.base.make_learner` refuses ``ppo`` in one line naming the extra.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium

from snake_bullet.sim.lifecycle import ClosesOnExit
from snake_bullet.storage import atomic_write_text
from training.learner.config import TrainConfig
from training.learner.metrics import History

ENV_ID = "SnakeBullet/Reach-v0"
MODEL_FILE, SETTINGS_FILE = "model.zip", "ppo.json"
#: Agent steps of :meth:`PPOLearner.fit` when no budget is given.
DEFAULT_STEPS = 100_000


def make_env(config: Any, obs_mode: str, shaping: float, cache_dir: str | None) -> Any:
    """One ``SnakeBullet/Reach-v0`` with the paper's 400-step cap, wrapped to record
    each episode and (``shaping > 0``) to add the progress term to the reward."""
    import snake_bullet  # noqa: F401  (registers the env)

    env = gymnasium.make(ENV_ID, config=config, obs_mode=obs_mode, cache_dir=cache_dir)
    return EpisodeRecorder(env, shaping)


class EpisodeRecorder(gymnasium.Wrapper):
    """Tracks the head's closest approach to the goal centre and the unshaped return,
    puts them into the last step's ``info["episode_stats"]``, and passes on a small
    info (SB3's DummyVecEnv deep-copies every step's infos)."""

    def __init__(self, env: Any, shaping: float) -> None:
        super().__init__(env)
        self.shaping = shaping

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last = self._closest = info["distance"]
        self._return, self._length = 0.0, 0
        return obs, {"is_success": False}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        distance = info["distance"]
        self._closest = min(self._closest, distance)
        self._return += float(reward)
        self._length += 1
        shaped = float(reward) + self.shaping * (self._last - distance)
        self._last = distance
        small: dict[str, Any] = {"is_success": info["is_success"]}
        if terminated or truncated:
            outcome = info["outcome"] or "timeout"  # TimeLimit truncates outside the env
            small["episode_stats"] = {
                "outcome": outcome,
                "length": self._length,
                "closest_m": self._closest,
                "final_m": distance,
                "return": self._return,
            }
        return obs, shaped, terminated, truncated, small


class PPOLearner(ClosesOnExit):
    """SB3's ``PPO("MlpPolicy")`` on ``n_envs`` copies of the env, seeded by the config."""

    name = "ppo"
    qtable = None

    def __init__(
        self,
        config: TrainConfig,
        cache_dir: str | None = None,
        obs_mode: str = "paper",
        n_envs: int = 1,
        ppo: dict[str, Any] | None = None,
        shaping: float = 0.0,
    ) -> None:
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv

        self.config, self.cache_dir = config, cache_dir
        self.obs_mode, self.n_envs, self.shaping = obs_mode, n_envs, shaping
        self.ppo_kwargs = dict(ppo or {})
        self.history = History()  # PPO's episodes are the env's, recorded by a callback
        self.vec = DummyVecEnv([self._factory() for _ in range(n_envs)])
        seed = config.learning.seed
        self.model = PPO(
            "MlpPolicy", self.vec, seed=seed, device="cpu", verbose=0, **self.ppo_kwargs
        )

    def _factory(self) -> Callable[[], Any]:
        return lambda: make_env(self.config, self.obs_mode, self.shaping, self.cache_dir)

    def fit(self, budget: int | None = None, callback: Any = None) -> PPOLearner:
        """``budget`` agent steps (default :data:`DEFAULT_STEPS`)."""
        steps = DEFAULT_STEPS if budget is None else budget
        self.model.learn(total_timesteps=steps, callback=callback)
        return self

    def act(self, observation: Any) -> int:
        action, _ = self.model.predict(observation, deterministic=True)
        return int(action)

    def greedy_rollout(self) -> dict[str, Any]:
        """The deterministic policy from the fixed start: its episode stats and its head
        actions as a ``+``/``-`` string (a wiggle in place shows as ``+-+-...``)."""
        env = make_env(self.config, self.obs_mode, 0.0, self.cache_dir)
        actions = []
        try:
            obs, _ = env.reset(seed=self.config.learning.seed)
            while True:
                action = self.act(obs)
                actions.append("+" if action == 1 else "-")
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    stats = info["episode_stats"]
                    return {
                        **stats,
                        "steps": stats["length"],
                        "actions": "".join(actions),
                    }
        finally:
            env.close()

    @property
    def primitives_simulated(self) -> int:
        return 0  # the envs' caches are their own

    def save(self, directory: Path) -> None:
        self.model.save(Path(directory) / MODEL_FILE)
        settings = {
            "obs_mode": self.obs_mode,
            "n_envs": self.n_envs,
            "ppo": self.ppo_kwargs,
            "shaping": self.shaping,
        }
        atomic_write_text(Path(directory) / SETTINGS_FILE, json.dumps(settings) + "\n")

    @classmethod
    def load(cls, directory: Path, config: TrainConfig, cache_dir: str | None = None) -> Any:
        from stable_baselines3 import PPO

        settings = json.loads((Path(directory) / SETTINGS_FILE).read_text(encoding="utf-8"))
        learner = cls(config, cache_dir, **settings)
        learner.model = PPO.load(Path(directory) / MODEL_FILE, env=learner.vec, device="cpu")
        return learner

    def close(self) -> None:
        self.vec.close()
