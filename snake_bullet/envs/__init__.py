"""Gymnasium registration: the paper's goal-reaching task as ``SnakeBullet/Reach-v0``.

Registration is one table, swimmer_v5 style: the time limit lives in it
(``max_episode_steps``, the paper task's step cap of 400), not in the env.
Importing this package registers the envs and imports only gymnasium.

The env class itself lives in the learning layer (:mod:`training.envs.reach`),
because it composes the learner's task and state encoder; this layer never
imports it.  Gymnasium resolves the entry-point *string* when ``gymnasium.make``
builds an env, so ``import snake_bullet`` keeps registering the id while the
import graph stays one-way (checked by the import-linter contract in
pyproject.toml).  ``gymnasium.make("snake_bullet:SnakeBullet/Reach-v0")``
imports the package first by itself.  Gymnasium >= 1.0 has no entry-point
plugin mechanism, so none is declared.
"""

from __future__ import annotations

#: ``(id, entry point, max_episode_steps)`` of every env this package provides.
ENVS: tuple[tuple[str, str, int], ...] = (
    ("SnakeBullet/Reach-v0", "training.envs.reach:ReachEnv", 400),
)


def register_envs() -> None:
    """Register every env in :data:`ENVS`; idempotent (no 'overriding' warnings)."""
    import gymnasium

    for env_id, entry_point, max_episode_steps in ENVS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point=entry_point, max_episode_steps=max_episode_steps
            )


register_envs()
