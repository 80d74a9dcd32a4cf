"""Studies of the pure tasks beyond reach (Forward, Waypoints): speeds, waypoints reached,
and a policy evaluated on another task's config (:mod:`training.study.tasks.family`)."""
