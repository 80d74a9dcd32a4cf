"""``BulletWorld``: one PyBullet DIRECT client holding a ground plane and one snake.

The world knows physics only: reset, one control step towards joint targets,
and pose queries.  It owns its ``BulletClient`` and closes it deterministically
(``close()`` or ``with``), so many worlds can live side by side in one process.

Pose convention: the head pose ``(x, y, yaw)`` is the centre of ``link_0`` and
the direction the head points; with a straight shape the body trails behind
the head along ``yaw + π``.

Pegs (a :class:`~snake_bullet.sim.scene.Scene` that is not flat) are static cylinders
(mass 0) rebuilt with the ground at every reset.  Their contact with a link is
*frictionless* (the peg's lateral, spinning and rolling friction are 0, and Bullet
multiplies the two bodies' coefficients): a peg pushes along the contact normal only.
The ground friction is the explicit per-link law of :mod:`snake_bullet.sim.friction`,
not a contact property, so no contact coefficient could stand for it; a frictionless
peg is the usual idealisation of obstacle-aided locomotion, and the one law MuJoCo's
condim-1 contact gives exactly, so the two engines model the same thing.  A flat scene
adds no body and no call: its numbers are the ones without pegs.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from pathlib import Path

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose
from snake_bullet.robot.generator import urdf_text
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.client import ClientOwner, connect_direct, pybullet, quiet_stdout
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.friction import make_friction
from snake_bullet.sim.lifecycle import checked_reset, world_inputs
from snake_bullet.sim.scene import FLAT, PEG_HEIGHT_M, Scene
from snake_bullet.sim.trajectory import cosine_profile


def _yaw_of(quaternion: Sequence[float]) -> float:
    qx, qy, qz, qw = quaternion
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


class BulletWorld(ClientOwner):
    """A flat ground and one N-unit snake, advanced one control step at a time."""

    def __init__(
        self,
        units: int,
        spec: UnitSpec | None = None,
        physics: PhysicsConfig | None = None,
        pose: Pose = (0.0, 0.0, 0.0),
        shape_deg: Sequence[float] | None = None,
        *,
        scene: Scene = FLAT,
    ) -> None:
        self.units, self.spec, self.physics = world_inputs(units, spec, physics)
        self.scene = scene
        self._client = connect_direct()
        try:
            self._build()
            self.reset(pose, shape_deg)
        except BaseException:
            self.close()
            raise

    # -- lifecycle -----------------------------------------------------------------
    def _build(self) -> None:
        """Generate the URDF once; every reset reloads it into a fresh simulation."""
        self._tmp: tempfile.TemporaryDirectory[str] | None = tempfile.TemporaryDirectory(
            prefix="snake_bullet_"
        )
        self._urdf_path = Path(self._tmp.name) / f"snake_{self.units}.urdf"
        self._urdf_path.write_text(urdf_text(self.spec, self.units), encoding="utf-8")
        self._profile = cosine_profile(
            self.physics.substeps_per_control, self.physics.dt, self.physics.move_duration
        )
        self._targets = [0.0] * self.units

    def _load(self) -> None:
        """A fresh simulation: no contact, motor or warm-start state survives a reset.

        ``restoreState`` alone leaves ~1e-13 differences from solver warm-starting, which
        would make primitives depend on what the world simulated before.
        """
        client = self.client
        p = self.physics
        client.resetSimulation()
        client.setGravity(0.0, 0.0, -p.gravity)
        client.setTimeStep(p.dt)
        client.setPhysicsEngineParameter(
            numSolverIterations=p.iterations_for(self.units),
            numSubSteps=0,
            deterministicOverlappingPairs=1,
        )
        self.plane = client.createMultiBody(0, client.createCollisionShape(pybullet.GEOM_PLANE))
        self.pegs = [self._peg(peg.x, peg.y, peg.radius) for peg in self.scene.pegs]
        with quiet_stdout():
            self.body = client.loadURDF(
                str(self._urdf_path), [0.0, 0.0, self.spec.radius], flags=self._load_flags
            )
        self._joints = list(range(client.getNumJoints(self.body)))
        if len(self._joints) != self.units:
            raise ConfigError(expected("loaded joint count", str(self.units), len(self._joints)))
        masses = [client.getDynamicsInfo(self.body, link)[0] for link in range(-1, self.units)]
        # The servo is the only actuator: switch off PyBullet's default velocity motors.
        client.setJointMotorControlArray(
            self.body, self._joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * self.units
        )
        self._friction = make_friction(p)
        self._friction.configure(client, self.body, self.plane, self.units + 1, masses)
        self._step = client.stepSimulation
        self._motor = client.setJointMotorControlArray

    def _peg(self, x: float, y: float, radius: float) -> int:
        """A static, frictionless vertical cylinder standing on the ground."""
        client = self.client
        shape = client.createCollisionShape(
            pybullet.GEOM_CYLINDER, radius=radius, height=PEG_HEIGHT_M
        )
        peg = client.createMultiBody(0, shape, basePosition=(x, y, PEG_HEIGHT_M / 2))
        client.changeDynamics(
            peg, -1, lateralFriction=0.0, spinningFriction=0.0, rollingFriction=0.0
        )
        return int(peg)

    _kind = "BulletWorld"
    #: Visual shapes never touch the dynamics (primitives are bit-identical with and
    #: without them: tests/test_world.py) and are ~40% of a reload at N = 15, paid once
    #: per primitive; render.py loads its own body to draw.
    _load_flags = pybullet.URDF_IGNORE_VISUAL_SHAPES

    def _release(self) -> None:
        tmp = getattr(self, "_tmp", None)
        if tmp is not None:
            tmp.cleanup()
            self._tmp = None

    # -- state ---------------------------------------------------------------------
    def reset(self, pose: Pose = (0.0, 0.0, 0.0), shape_deg: Sequence[float] | None = None) -> None:
        """Place the head at ``pose`` in the given shape, at rest, and let it settle."""
        (x, y, yaw), shape = checked_reset(self.units, self.spec, pose, shape_deg)
        self._load()
        client = self.client
        # The base position PyBullet takes is the inertial frame: the link centre.
        centre = (x, y, self.spec.radius)
        orientation = client.getQuaternionFromEuler((0.0, 0.0, yaw))
        client.resetBasePositionAndOrientation(self.body, centre, orientation)
        client.resetBaseVelocity(self.body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        for joint, angle in zip(self._joints, shape, strict=True):
            client.resetJointState(self.body, joint, math.radians(angle), 0.0)
        self._targets = [math.radians(a) for a in shape]
        self._hold(round(self.physics.settle_duration * self.physics.hz))

    def _command(self, positions: list[float], velocities: list[float]) -> None:
        p = self.physics
        self._motor(
            self.body,
            self._joints,
            pybullet.POSITION_CONTROL,
            targetPositions=positions,
            targetVelocities=velocities,
            forces=[self.spec.effort] * self.units,
            positionGains=[p.position_gain] * self.units,
            velocityGains=[p.velocity_gain] * self.units,
        )

    def hold(self, duration: float) -> None:
        """Keep the joints at their current targets for ``duration`` seconds (a coast)."""
        if self._client is None:
            raise ConfigError("this BulletWorld is closed")
        self._hold(round(duration * self.physics.hz))

    def _hold(self, substeps: int) -> None:
        zero = [0.0] * self.units
        for _ in range(substeps):
            self._command(self._targets, zero)
            self._friction.apply()
            self._step()

    def step(self, targets_deg: Sequence[float]) -> None:
        """One control step: move every joint smoothly to its target, then hold."""
        if self._client is None:  # the bound pybullet calls would raise pybullet.error
            raise ConfigError("this BulletWorld is closed")
        if len(targets_deg) != self.units:
            raise ConfigError(expected("targets", f"{self.units} joint angles", len(targets_deg)))
        start = self._targets
        goal = [math.radians(float(a)) for a in targets_deg]
        delta = [g - s for g, s in zip(goal, start, strict=True)]
        command, apply_friction, step = self._command, self._friction.apply, self._step
        for s, rate in self._profile:
            command(
                [a + d * s for a, d in zip(start, delta, strict=True)], [d * rate for d in delta]
            )
            apply_friction()
            step()
        self._targets = goal

    # -- queries -------------------------------------------------------------------
    def head_pose(self) -> Pose:
        position, orientation = self.client.getBasePositionAndOrientation(self.body)
        return float(position[0]), float(position[1]), _yaw_of(orientation)

    def joint_angles_deg(self) -> list[float]:
        states = self.client.getJointStates(self.body, self._joints)
        return [math.degrees(s[0]) for s in states]

    def link_poses(self) -> list[Pose]:
        """Centre and heading of every link, head first."""
        poses = [self.head_pose()]
        for state in self.client.getLinkStates(self.body, self._joints):
            poses.append((float(state[0][0]), float(state[0][1]), _yaw_of(state[1])))
        return poses

    def max_link_speed(self) -> float:
        """Fastest link-centre speed (m/s); ~0 when the body has come to rest."""
        client = self.client
        speeds = [math.hypot(*client.getBaseVelocity(self.body)[0][:2])]
        for state in client.getLinkStates(self.body, self._joints, computeLinkVelocity=1):
            speeds.append(math.hypot(*state[6][:2]))
        return max(speeds)

    def max_roll_pitch_deg(self) -> float:
        """Largest out-of-plane tilt of any link: the snake must stay flat on the ground."""
        client = self.client
        orientations = [client.getBasePositionAndOrientation(self.body)[1]]
        orientations += [s[1] for s in client.getLinkStates(self.body, self._joints)]
        tilt = 0.0
        for q in orientations:
            roll, pitch, _ = client.getEulerFromQuaternion(q)
            tilt = max(tilt, abs(math.degrees(roll)), abs(math.degrees(pitch)))
        return tilt
