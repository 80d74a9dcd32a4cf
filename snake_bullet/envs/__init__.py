"""Gymnasium registration: the paper's goal-reaching task as ``SnakeBullet/Reach-v0``,
and the task family (``Forward-v0``, ``Waypoints-v0``, ``Pegs-v0``).

Registration is one table per group, swimmer_v5 style: the time limit lives in it
(``max_episode_steps``, each task's step cap), not in the env.
Importing this package registers the envs and imports only gymnasium.

The env classes live in the learning layer (:mod:`training.envs.reach`,
:mod:`training.envs.family`), because they compose the learner's task and state
encoder; this layer never imports them.  Gymnasium resolves the entry-point *string*
when ``gymnasium.make`` builds an env, so ``import snake_bullet`` keeps registering the
ids while the import graph stays one-way (checked by the import-linter contract in
pyproject.toml).  ``gymnasium.make("snake_bullet:SnakeBullet/Reach-v0")``
imports the package first by itself.  Gymnasium >= 1.0 has no entry-point
plugin mechanism, so none is declared.

Each pure task also has a batched vector env (:mod:`training.envs.vector`), built by
``gymnasium.make_vec(id, num_envs=B, vectorization_mode="vector_entry_point")``.
"""

from __future__ import annotations

#: ``(id, entry point, max_episode_steps)`` of the paper's env.
ENVS: tuple[tuple[str, str, int], ...] = (
    ("SnakeBullet/Reach-v0", "training.envs.reach:ReachEnv", 400),
)
#: The task family, the same columns: a task's cap is its config file's.
TASK_ENVS: tuple[tuple[str, str, int], ...] = (
    ("SnakeBullet/Forward-v0", "training.envs.family:ForwardEnv", 100),
    ("SnakeBullet/Waypoints-v0", "training.envs.family:WaypointsEnv", 400),
    ("SnakeBullet/Pegs-v0", "training.envs.family:PegsEnv", 400),
)
#: The batched vector env of every pure task's id (Pegs-v0's task is not pure: none).
VECTOR_ENTRY_POINTS: dict[str, str] = {
    "SnakeBullet/Reach-v0": "training.envs.vector:ReachVectorEnv",
    "SnakeBullet/Forward-v0": "training.envs.vector:ForwardVectorEnv",
    "SnakeBullet/Waypoints-v0": "training.envs.vector:WaypointsVectorEnv",
}


def register_envs() -> None:
    """Register every env in :data:`ENVS` and :data:`TASK_ENVS`; idempotent (no
    'overriding' warnings)."""
    import gymnasium

    for env_id, entry_point, max_episode_steps in ENVS + TASK_ENVS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id),
                max_episode_steps=max_episode_steps,
            )


register_envs()
