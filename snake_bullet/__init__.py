import snake_bullet.envs  # noqa: F401  registers SnakeBullet/Reach-v0 (gymnasium only, no pybullet)
