"""Open-loop rollouts: a ``+``/``-`` head-action string through propagation and the BulletWorld.

:func:`plan_targets` is the pure part (propagation of motion and the joint-limit
check, no physics), so a later backend (the primitive cache) can reuse it;
:func:`rollout` runs the plan in a :class:`~snake_bullet.sim.bullet_world.BulletWorld` and records
the measured trajectory.  :func:`heading_spread` runs the same plan at several
initial yaws and reports how much the body-frame result depends on the world
heading: zero (to machine precision) for the ``coulomb`` model, large for
``native`` (docs/physics.md#table-r-rotation-spread-over-initial-yaws).

Pose convention (see ``docs/physics.md``): the head pose ``(x, y, yaw)`` is the
centre of ``link_0`` and the direction the head points.  In the trajectory the
yaw is *unwrapped*: it starts in (−π, π] and then changes continuously, so
``head[-1][2] - head[0][2]`` is the net heading change even past ±π.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose, relative, wrap_angle
from snake_bullet.propagation import Propagation, parse_action_string
from snake_bullet.robot.generator import validate_units
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.scene import FLAT, Scene

#: Head actions (degrees) of the paper: ``-`` is index 0, ``+`` index 1.
ACTIONS: tuple[int, int] = (-5, 5)
#: Initial yaws of the heading-spread study (rad): docs/physics.md, table R.
DEFAULT_YAWS: tuple[float, ...] = (0.0, 0.5, 0.79, 1.0, 2.0, 3.0)
#: The ±25° bouncing propagation gait: head 0 → +25 → −25 → +25 → 0 in 5° steps.
BOUNCING_GAIT_40 = "+" * 5 + "-" * 10 + "+" * 10 + "-" * 10 + "+" * 5


def bouncing_gait(steps: int, amplitude_steps: int = 5) -> str:
    """The head bounces between ±``amplitude_steps`` actions (±25° by default), from 0."""
    if steps < 0:
        raise ConfigError(expected("steps", "an integer >= 0", steps))
    out, angle, sign = [], 0, 1
    for _ in range(steps):
        if abs(angle + sign) > amplitude_steps:
            sign = -sign
        angle += sign
        out.append("+" if sign > 0 else "-")
    return "".join(out)


def plan_targets(
    units: int,
    actions: str,
    *,
    limit_deg: float = 25.0,
    initial_shape: Sequence[int] | None = None,
) -> list[tuple[int, ...]]:
    """Commanded joint angles (degrees) after each action, checked against ``±limit_deg``.

    Raises :class:`ConfigError` naming the first action that would take a joint
    beyond the limit, before any physics runs.
    """
    units = validate_units(units)
    indices = parse_action_string(actions, ACTIONS)
    shape = [0] * units if initial_shape is None else [int(a) for a in initial_shape]
    if len(shape) != units:
        raise ConfigError(expected("initial shape", f"{units} joint angles", len(shape)))
    propagation = Propagation(shape)
    plan = []
    for k, index in enumerate(indices, start=1):
        targets = propagation.step(ACTIONS[index])
        for joint, angle in enumerate(targets, start=1):
            if abs(angle) > limit_deg:
                raise ConfigError(
                    f"action {k} ({actions[k - 1]!r}) would take joint {joint} to {angle:g}°, "
                    f"beyond the ±{limit_deg:g}° limit"
                )
        plan.append(targets)
    return plan


def _body(units: int, spec: UnitSpec | None, physics: PhysicsConfig | None) -> Body:
    """The one :class:`Body` of a rollout (the unit file read only when none is given)."""
    return Body(
        spec if spec is not None else UnitSpec.from_urdf(),
        units,
        physics if physics is not None else PhysicsConfig(),
    )


def rollout(
    units: int,
    actions: str,
    *,
    spec: UnitSpec | None = None,
    physics: PhysicsConfig | None = None,
    pose: Pose = (0.0, 0.0, 0.0),
    scene: Scene = FLAT,
) -> dict[str, list[list[float]]]:
    """Run ``actions`` (a ``+``/``-`` string) from a straight shape at ``pose``, on the
    ground of ``scene`` (pegs need an engine with obstacles).

    Returns ``{"head": [[x, y, yaw], ...], "joints": [[deg, ...], ...]}`` with
    ``len(actions) + 1`` rows each: the settled initial state, then the state at
    the end of every control step.  ``joints`` are the *measured* joint angles in
    degrees, joint 1 (next to the head) first; ``yaw`` is unwrapped (module doc).
    """
    body = _body(units, spec, physics)
    plan = plan_targets(units, actions, limit_deg=body.spec.joint_limit_deg)
    # Deferred: bad input fails before pybullet loads.
    from snake_bullet.sim.engines import make_world

    with make_world(body, scene, pose=pose) as world:
        x, y, yaw = world.head_pose()
        head = [[x, y, yaw]]
        joints = [world.joint_angles_deg()]
        for targets in plan:
            world.step(targets)
            x, y, raw = world.head_pose()
            yaw += wrap_angle(raw - yaw)  # unwrap: steps turn far less than π
            head.append([x, y, yaw])
            joints.append(world.joint_angles_deg())
    return {"head": head, "joints": joints}


def body_frame_displacement(start: Sequence[float], end: Sequence[float]) -> tuple[float, float]:
    """``end - start`` in the frame of the starting head pose (x forward, y left)."""
    forward, left, _ = relative((start[0], start[1], start[2]), (end[0], end[1], end[2]))
    return forward, left


def summarize(result: dict[str, list[list[float]]]) -> dict[str, Any]:
    """Steps, start/end head pose, distance travelled and heading change of a rollout."""
    head = result["head"]
    start, end = head[0], head[-1]
    path = sum(math.dist(a[:2], b[:2]) for a, b in itertools.pairwise(head))
    forward, left = body_frame_displacement(start, end)
    return {
        "steps": len(head) - 1,
        "start": start,
        "end": end,
        "displacement_m": math.dist(start[:2], end[:2]),
        "path_length_m": path,
        "body_frame_displacement_m": [forward, left],
        "heading_change_rad": end[2] - start[2],
    }


@dataclass(frozen=True)
class HeadingSpread:
    """How much one rollout's body-frame result depends on the initial world yaw."""

    yaws: tuple[float, ...]
    #: Body-frame head displacement ``(forward, left)`` per yaw (m).
    displacements: tuple[tuple[float, float], ...]
    #: Net heading change per yaw (rad).
    heading_changes: tuple[float, ...]

    @property
    def spread_m(self) -> float:
        """Largest distance between two yaws' body-frame displacements (m)."""
        d = self.displacements
        return max((math.dist(a, b) for a in d for b in d), default=0.0)

    @property
    def heading_spread_rad(self) -> float:
        return max(self.heading_changes) - min(self.heading_changes)

    @property
    def mean_distance_m(self) -> float:
        return sum(math.hypot(*d) for d in self.displacements) / len(self.displacements)

    @property
    def relative_spread(self) -> float:
        """``spread_m`` as a fraction of the mean displacement."""
        mean = self.mean_distance_m
        return self.spread_m / mean if mean > 0 else 0.0


def heading_spread(
    units: int,
    actions: str,
    *,
    yaws: Sequence[float] = DEFAULT_YAWS,
    spec: UnitSpec | None = None,
    physics: PhysicsConfig | None = None,
    position: tuple[float, float] = (0.0, 0.0),
) -> HeadingSpread:
    """Run ``actions`` from each initial yaw and report the spread of the body-frame result.

    A rotation-invariant friction model gives ``spread_m == 0`` up to rounding;
    the ``native`` model does not, and this is how that is reported, not hidden.
    """
    if not yaws:
        raise ConfigError(expected("yaws", "at least one initial yaw", yaws))
    displacements, turns = [], []
    for yaw in yaws:
        head = rollout(units, actions, spec=spec, physics=physics, pose=(*position, yaw))["head"]
        displacements.append(body_frame_displacement(head[0], head[-1]))
        turns.append(head[-1][2] - head[0][2])
    return HeadingSpread(tuple(float(y) for y in yaws), tuple(displacements), tuple(turns))


def cached_rollout(
    units: int,
    actions: str,
    *,
    spec: UnitSpec | None = None,
    physics: PhysicsConfig | None = None,
    pose: Pose = (0.0, 0.0, 0.0),
    cache_dir: str | None = None,
) -> dict[str, list[list[float]]]:
    """The same contract as :func:`rollout`, composed from exact motion primitives.

    Joint angles are the commanded ones (the full simulator tracks them to ~2e-4°).
    """
    from snake_bullet.backends import CachedBackend
    from snake_bullet.cache.memo import PrimitiveCache
    from snake_bullet.poses import compose
    from snake_bullet.propagation import ShapeGraph

    body = _body(units, spec, physics)
    limit = body.spec.joint_limit_deg
    plan_targets(units, actions, limit_deg=limit)  # limit errors before physics
    graph = ShapeGraph((0,) * units, ACTIONS, round(limit))
    backend = CachedBackend(PrimitiveCache(body, cache_dir), graph)
    head, joints = [list(pose)], [[0.0] * units]
    node, current = graph.root, tuple(float(v) for v in pose)
    try:
        for action in parse_action_string(actions):
            current = compose(current, backend.transition(node, action))  # type: ignore[arg-type]
            node = graph.successors(node)[action]
            head.append(list(current))
            joints.append([float(a) for a in graph.states[node].angles])
    finally:
        backend.close()
    return {"head": head, "joints": joints}
