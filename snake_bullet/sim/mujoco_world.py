"""``MujocoWorld``: the snake of ``snake_bullet.sim.bullet_world.BulletWorld`` simulated in MuJoCo.

Same interface and the same motion primitive as the PyBullet ``BulletWorld``: N revolute yaw
joints, N + 1 cylinder links (link_0 = head), joints prescribed by the cosine profile
through a servo that behaves like PyBullet's converged ``POSITION_CONTROL`` motor,
``coulomb`` friction applied per link at its COM, and btMultiBody's default damping.

How PyBullet's behaviour is reproduced (each item read in bullet3 @ 6c888f4 and checked
against ``BulletWorld``; see RESULTS.md):

* **Servo.**  ``btMultiBodyJointMotor`` asks the solver for the joint velocity
  ``kp (θ* − θ)/dt + θ̇ + kd (θ̇* − θ̇)`` (θ̇ the velocity after the explicit forces), and
  the position step is ``θ += dt θ̇⁺``.  With kp = kd = 1 (the defaults) that is
  ``θ_k = θ*_k + dt θ̇*_k``.  Here every joint gets an implicit velocity servo of huge
  gain kv commanded to ``u = kp (θ* − θ)/dt + θ̇*``: the implicit step solves
  ``(M + dt·kv·P) Δv = dt (f + kv P (u − v))`` (P selects the joints), whose joint rows
  give ``v⁺ = u`` up to M/(kv·dt) while the base responds through the full mass matrix —
  the same linear algebra as Bullet's velocity constraint on the joint rows.  Planar
  root (default): MuJoCo's ``Euler`` integrator, the servo being the joint's own
  dof_damping = kv (implicit under eulerdamp) plus ``qfrc_applied = kv·u``.  Free root:
  ``velocity`` actuators under the ``discrete`` integrator, whose constraint solve uses the
  same implicit metric, so the contacts see the stiff servo consistently.
  ``velocity_gain`` other than 1 would need the unconstrained joint velocity (Bullet's
  ``θ̇``); it is refused.  The URDF limit is modelled as a clip of θ⁺ to ±limit.  The
  torque is not capped at ``spec.effort`` (PyBullet's motor is); the largest torque is
  tracked (``max_servo_torque()``) and a RuntimeWarning says when it exceeds the effort
  (from N ≈ 17 on with the default unit).
* **Friction** (``coulomb`` only; ``native`` is refused): per link, at its COM,
  ``f = −(m/τ) v`` per axis of the link's tangential/lateral frame, clipped to ±μ m g,
  from the state at the start of the substep.  ``BulletWorld`` reads links 1..N through
  ``getLinkStates(computeForwardKinematics=0)``: their frames are the cached transforms of
  the start of the *previous* substep, so the force is applied along axes one substep
  old (the components are right: the velocity is rotated into that same stale frame).
  ``lagged_frames=True`` (default) reproduces this; False applies the force along the
  current axes (the law as written).
* **Damping**: btMultiBody adds ``m v (k1 + k2 |v|)`` and ``I ω (k1 + k2 |ω|)`` (link COM
  frame, I the local principal inertia, k1 = k2 = 0.04 by default) to every link's
  bias force; here the same law is an explicit ``xfrc_applied`` wrench.
* **Inertia**: PyBullet's ``loadURDF`` without ``URDF_USE_INERTIA_FROM_FILE`` ignores the
  URDF's inertia and uses the box inertia of the collision compound's AABB
  (btCompoundShape::calculateLocalInertia): half extents L/2 + 3 mm, r + 3 mm (the 3 mm of
  collision margins measured: getDynamicsInfo matches the formula to 1e-11 for two specs).
  ``inertia="bullet"`` (default) uses that; ``"urdf"`` uses ``UnitSpec.inertia_diagonal()``.
* **Normal support**: ``root="planar"`` (default) gives the head slide-x, slide-y and a yaw
  hinge about its COM and disables contacts (the snake is flat by construction);
  ``root="free"`` gives it a free joint at its COM and frictionless (condim 1) cylinder
  contacts with a ground plane, links never colliding with each other.
* **Pegs** (a :class:`~snake_bullet.sim.scene.Scene` that is not flat): static cylinder
  geoms of the world body, colliding with the links only (contype/conaffinity), through
  frictionless condim-1 contacts, as ``BulletWorld``'s frictionless pegs (the reason is
  in its module docstring).  Their contact time constant is 2 dt (MuJoCo's stiffest
  stable choice) rather than the default 0.02 s, to keep the penetration near Bullet's.
  The planar root then turns contacts on (links–pegs only) and its default integrator
  is ``discrete``, whose constraint solve sees the stiff servo (under ``Euler`` the
  contact would push as if the joints were free).  A flat scene generates the MJCF of
  before, character for character.

Speed: the per-substep work (servo command, friction, damping) is one numba kernel, and
the substep loop runs in numba too, calling ``mj_step1``/``mj_step2`` of the very
``libmujoco`` the ``mujoco`` module loaded (``substep_loop="loop"``, the default; both are
disk-cached, the MuJoCo functions being passed in as first-class ctypes arguments).
``substep_loop="hybrid"`` is the compiled kernel driven from a Python loop over the bindings,
``substep_loop="python"`` the same kernel as plain Python (reference and baseline).  All three
give bit-identical primitives.  (A numba ``@cfunc`` installed as ``mjcb_control`` was as
fast but needs process-global state; it was measured and left out.)
"""

from __future__ import annotations

import ctypes
import math
import os
import warnings
from collections.abc import Sequence

import mujoco
import numba
import numpy as np

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose, wrap_angle
from snake_bullet.robot.generator import validate_units
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.inertia import BULLET_DAMPING, link_inertia
from snake_bullet.sim.lifecycle import ClosesOnExit, checked_reset, world_inputs
from snake_bullet.sim.scene import FLAT, PEG_HEIGHT_M, Scene
from snake_bullet.sim.trajectory import cosine_profile

#: Servo velocity gain (N·m·s/rad).  kv·dt ≫ any joint's effective inertia, so the joint
#: velocity equals its command to M/(kv·dt) relative per substep (the position error left
#: is re-commanded the next substep).  Under Euler/implicitfast MuJoCo's diagnostic qacc
#: is the explicit M⁻¹·kv·Δv, which must stay below mjMAXVAL = 1e10: 1e7 keeps it ~100x
#: below at a 5° step; under ``discrete`` qacc is the step map itself and kv is free.
DEFAULT_KV = {"Euler": 1e7, "implicitfast": 1e7, "discrete": 1e9}
ROOTS = ("planar", "free")
SUBSTEP_LOOPS = ("loop", "hybrid", "python")
#: ``Euler``: the servo is the joints' implicit damping (dof_damping = kv, eulerdamp) plus
#: an explicit qfrc_applied = kv·u, the same implicit update as a velocity actuator and
#: the cheapest; its constraint solve uses the plain M, so it is for the planar root only.
#: ``discrete``: velocity actuators, constraint solve in the implicit metric (contacts
#: consistent with the stiff servo; needed by the free root).  ``implicitfast``:
#: velocity actuators, constraint solve in M (planar only, like Euler).
MUJOCO_INTEGRATORS = ("Euler", "discrete", "implicitfast")


# -- the model ------------------------------------------------------------------------
def mjcf_text(
    spec: UnitSpec,
    units: int,
    physics: PhysicsConfig,
    root: str = "planar",
    inertia: str = "bullet",
    kv: float | None = None,
    integrator: str = "discrete",
    scene: Scene = FLAT,
) -> str:
    """MJCF of the N-unit snake, generated from the same ``UnitSpec`` as the URDF.

    Every body frame sits at its link's COM (so the root is integrated at the COM, as
    Bullet integrates its base); joint ``n`` sits at the front end of ``link_n``,
    ``L/2`` ahead of its COM; the cylinder lies along the body's x axis.
    """
    units = validate_units(units)
    if root not in ROOTS:
        raise ConfigError(expected("root", f"one of {ROOTS}", root))
    if integrator not in MUJOCO_INTEGRATORS:
        raise ConfigError(expected("integrator", f"one of {MUJOCO_INTEGRATORS}", integrator))
    if kv is None:
        kv = DEFAULT_KV[integrator]
    L, r, m = spec.link_length, spec.radius, spec.mass
    ixx, iyy, izz = link_inertia(spec, inertia)
    f = repr  # shortest round-trip float text

    def link(i: int, indent: str) -> list[str]:
        geom = (
            f'{indent}  <geom name="g{i}" type="cylinder" size="{f(r)}" '
            f'fromto="{f(L / 2)} 0 0 {f(-L / 2)} 0 0" condim="1" contype="2" conaffinity="1"/>'
        )
        inert = (
            f'{indent}  <inertial pos="0 0 0" mass="{f(m)}" '
            f'diaginertia="{f(ixx)} {f(iyy)} {f(izz)}"/>'
        )
        return [inert, geom]

    lines = [
        f'<mujoco model="snake_{units}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{f(physics.dt)}" integrator="{integrator}" '
        f'gravity="0 0 {f(-physics.gravity)}">',
        # autoreset off: MuJoCo's diagnostic qacc is the *explicit* M⁻¹f, which holds the
        # stiff servo's kv·Δv; the implicit update that is integrated is well scaled.
        '    <flag contact="disable" constraint="disable" autoreset="disable"/>'
        if root == "planar" and scene.flat
        else '    <flag autoreset="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    # Pegs collide with the links (contype 2) only; the ground (contype 1) never meets them.
    lines += [
        f'    <geom name="peg_{i}" type="cylinder" pos="{f(peg.x)} {f(peg.y)} '
        f'{f(PEG_HEIGHT_M / 2)}" size="{f(peg.radius)} {f(PEG_HEIGHT_M / 2)}" condim="1" '
        f'contype="0" conaffinity="2" priority="1" solref="{f(2 * physics.dt)} 1"/>'
        for i, peg in enumerate(scene.pegs)
    ]
    if root == "free":
        lines.append(
            '    <geom name="ground" type="plane" size="0 0 1" condim="1" '
            'contype="1" conaffinity="2"/>'
        )
    lines.append(f'    <body name="link_0" pos="0 0 {f(r)}">')
    if root == "planar":
        lines += [
            '      <joint name="root_x" type="slide" axis="1 0 0"/>',
            '      <joint name="root_y" type="slide" axis="0 1 0"/>',
            '      <joint name="root_yaw" type="hinge" axis="0 0 1"/>',
        ]
    else:
        lines.append('      <freejoint name="root"/>')
    lines += link(0, "    ")
    closers = ["    </body>"]
    for n in range(1, units + 1):
        ind = "    " + "  " * n
        lines.append(f'{ind}<body name="link_{n}" pos="{f(-L)} 0 0">')
        damp = f' damping="{f(kv)}"' if integrator == "Euler" else ""
        lines.append(
            f'{ind}  <joint name="joint_{n}" type="hinge" axis="0 0 1" pos="{f(L / 2)} 0 0"{damp}/>'
        )
        lines += link(n, ind)
        closers.append(f"{ind}</body>")
    lines += closers[::-1]
    lines.append("  </worldbody>")
    if integrator != "Euler":
        lines.append("  <actuator>")
        lines += [
            f'    <velocity name="servo_{n}" joint="joint_{n}" kv="{f(kv)}"/>'
            for n in range(1, units + 1)
        ]
        lines.append("  </actuator>")
    lines += ["</mujoco>", ""]
    return "\n".join(lines)


# -- the per-substep kernel -------------------------------------------------------------
# links[i] = (mass, ixx, iyy, izz, m/τ, μt m g, μl m g, lagged); par = (dt, kp, limit,
# k1_lin, k2_lin, k1_ang, k2_ang, scale, qvel address of joint 1, kv); stats[0] is the
# largest servo torque seen (each substep's torque is read at the next substep's start).
# ``ctrl`` receives scale·(commanded joint velocity): the velocity actuators' ctrl
# (scale 1), or the joints' qfrc_applied (scale kv) when the servo is the joints' own
# implicit damping (integrator Euler).
def _substep_py(
    links, par, qadr, xipos, ximat, cvel, subtree_com, qpos, qvel, ctrl, xfrc, prev,
    stats, start, delta, s, srate, k,
):  # fmt: skip
    """Servo command, friction and damping for one substep, from the current state."""
    nlink = links.shape[0]
    dt, kp, limit, scale = par[0], par[1], par[2], par[7]
    k1l, k2l, k1a, k2a = par[3], par[4], par[5], par[6]
    cx, cy, cz = subtree_com[1, 0], subtree_com[1, 1], subtree_com[1, 2]
    for i in range(nlink):
        b = i + 1
        m, ixx, iyy, izz = links[i, 0], links[i, 1], links[i, 2], links[i, 3]
        gain, cap_t, cap_n = links[i, 4], links[i, 5], links[i, 6]
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        rx, ry, rz = xipos[b, 0] - cx, xipos[b, 1] - cy, xipos[b, 2] - cz
        # COM velocity: cvel's linear part is at the subtree COM of the root body.
        vx = cvel[b, 3] + wy * rz - wz * ry
        vy = cvel[b, 4] + wz * rx - wx * rz
        vz = cvel[b, 5] + wx * ry - wy * rx
        R = ximat[b]
        # Link x axis in the world, projected on the ground plane.
        tx, ty = R[0], R[3]
        norm = math.sqrt(tx * tx + ty * ty)
        tx /= norm
        ty /= norm
        ft = -gain * (vx * tx + vy * ty)
        fn = -gain * (vy * tx - vx * ty)
        ft = cap_t if ft > cap_t else -cap_t if ft < -cap_t else ft
        fn = cap_n if fn > cap_n else -cap_n if fn < -cap_n else fn
        if links[i, 7] != 0.0:
            ax, ay = prev[i, 0], prev[i, 1]
        else:
            ax, ay = tx, ty
        prev[i, 0] = tx
        prev[i, 1] = ty
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        cl = m * (k1l + k2l * speed)
        xfrc[b, 0] = ft * ax - fn * ay - cl * vx
        xfrc[b, 1] = ft * ay + fn * ax - cl * vy
        xfrc[b, 2] = -cl * vz
        # Angular damping in the link's principal frame: I ω (k1 + k2 |ω|).
        wl0 = R[0] * wx + R[3] * wy + R[6] * wz
        wl1 = R[1] * wx + R[4] * wy + R[7] * wz
        wl2 = R[2] * wx + R[5] * wy + R[8] * wz
        ca = k1a + k2a * math.sqrt(wx * wx + wy * wy + wz * wz)
        t0, t1, t2 = ixx * wl0 * ca, iyy * wl1 * ca, izz * wl2 * ca
        xfrc[b, 3] = -(R[0] * t0 + R[1] * t1 + R[2] * t2)
        xfrc[b, 4] = -(R[3] * t0 + R[4] * t1 + R[5] * t2)
        xfrc[b, 5] = -(R[6] * t0 + R[7] * t1 + R[8] * t2)
    sk, rk = s[k], srate[k]
    vadr, kv = int(par[8]), par[9]
    for j in range(nlink - 1):
        # The servo torque of the substep just taken: kv·(u − θ̇⁺), u = ctrl/scale.
        tau = abs(kv * (ctrl[j] / scale - qvel[vadr + j]))
        if tau > stats[0]:
            stats[0] = tau
        theta = qpos[qadr + j]
        u = kp * (start[j] + delta[j] * sk - theta) / dt + delta[j] * rk
        nxt = theta + dt * u
        # The URDF joint limit holds against the (effort-capped) motor: clip.
        if nxt > limit:
            u = (limit - theta) / dt
        elif nxt < -limit:
            u = (-limit - theta) / dt
        ctrl[j] = scale * u


_substep = numba.njit(cache=True, fastmath=False, nogil=True)(_substep_py)

_LIB = ctypes.CDLL(
    os.path.join(os.path.dirname(mujoco.__file__), f"libmujoco.so.{mujoco.__version__}")
)
_mj_step1 = _LIB.mj_step1
_mj_step2 = _LIB.mj_step2
for _fn in (_mj_step1, _mj_step2):
    # Pointers passed as 64-bit integers: the same registers under the x86-64/AArch64 ABI.
    _fn.argtypes = [ctypes.c_uint64, ctypes.c_uint64]
    _fn.restype = None


@numba.njit(cache=True, nogil=True)
def _loop(
    step1, step2, maddr, daddr, nsub, links, par, qadr, xipos, ximat, cvel, subtree_com,
    qpos, qvel, ctrl, xfrc, prev, stats, start, delta, s, srate,
):  # fmt: skip
    """The substep loop: mj_step1, the kernel, mj_step2.  The two MuJoCo functions come in
    as first-class (ctypes) function arguments, not globals, so the compiled loop can be
    cached on disk like the kernel (a global ctypes pointer would pin it to one process)."""
    for k in range(nsub):
        step1(maddr, daddr)
        _substep(
            links, par, qadr, xipos, ximat, cvel, subtree_com, qpos, qvel, ctrl, xfrc, prev,
            stats, start, delta, s, srate, k,
        )  # fmt: skip
        step2(maddr, daddr)


# -- the world ----------------------------------------------------------------------------
class MujocoWorld(ClosesOnExit):
    """A flat ground and one N-unit snake in MuJoCo, advanced one control step at a time."""

    _kind = "MujocoWorld"

    def __init__(
        self,
        units: int,
        spec: UnitSpec | None = None,
        physics: PhysicsConfig | None = None,
        pose: Pose = (0.0, 0.0, 0.0),
        shape_deg: Sequence[float] | None = None,
        *,
        root: str = "planar",
        substep_loop: str = "loop",
        inertia: str = "bullet",
        lagged_frames: bool = True,
        damping: float = BULLET_DAMPING,
        kv: float | None = None,
        integrator: str | None = None,
        scene: Scene = FLAT,
    ) -> None:
        self.units, self.spec, self.physics = world_inputs(units, spec, physics)
        self.scene = scene
        p = self.physics
        if p.friction != "coulomb":
            raise ConfigError(
                expected("friction", "'coulomb' (MuJoCo has no equivalent of PyBullet's "
                         "'native' anisotropic contact friction)", p.friction)
            )  # fmt: skip
        if p.velocity_gain != 1.0:
            raise ConfigError(
                expected("velocity_gain", "1 (the MuJoCo servo reproduces PyBullet's "
                         "converged motor only at kd = 1)", p.velocity_gain)
            )  # fmt: skip
        if root not in ROOTS:
            raise ConfigError(expected("root", f"one of {ROOTS}", root))
        if substep_loop not in SUBSTEP_LOOPS:
            raise ConfigError(expected("substep_loop", f"one of {SUBSTEP_LOOPS}", substep_loop))
        if not (isinstance(damping, int | float) and math.isfinite(damping) and damping >= 0):
            raise ConfigError(expected("damping", "a finite number >= 0", damping))
        if integrator is None:
            integrator = "Euler" if root == "planar" and scene.flat else "discrete"
        if (root == "free" or not scene.flat) and integrator != "discrete":
            raise ConfigError(
                expected("integrator", "'discrete' with the free root or pegs", integrator)
            )
        self.root, self.substep_loop = root, substep_loop
        if integrator not in MUJOCO_INTEGRATORS:
            raise ConfigError(expected("integrator", f"one of {MUJOCO_INTEGRATORS}", integrator))
        self._integrator = integrator
        self._kv = float(DEFAULT_KV[integrator] if kv is None else kv)
        self._closed = False
        self.model = mujoco.MjModel.from_xml_string(
            mjcf_text(self.spec, self.units, p, root, inertia, self._kv, self._integrator, scene)
        )
        self.data = mujoco.MjData(self.model)
        self._build(inertia, lagged_frames, float(damping))
        self.reset(pose, shape_deg)

    def _build(self, inertia: str, lagged: bool, damping: float) -> None:
        p, spec, n = self.physics, self.spec, self.units
        m, d = self.model, self.data
        self._qadr = 3 if self.root == "planar" else 7
        ixx, iyy, izz = link_inertia(spec, inertia)
        g = p.gravity
        mass = spec.mass
        row = [
            mass, ixx, iyy, izz, mass / p.coulomb_time_constant,
            p.mu_tangential * mass * g, p.mu_lateral * mass * g, 0.0,
        ]  # fmt: skip
        self._links = np.array([row] * (n + 1), dtype=np.float64)
        self._links[1:, 7] = 1.0 if lagged else 0.0  # the base's frame is always current
        scale = self._kv if self._integrator == "Euler" else 1.0
        vadr = 3 if self.root == "planar" else 6
        self._par = np.array(
            [p.dt, p.position_gain, spec.joint_limit_rad, damping, damping, damping, damping,
             scale, vadr, self._kv]
        )  # fmt: skip
        self._stats = np.zeros(2)
        self._warned = False
        self._prev = np.zeros((n + 1, 2))
        profile = cosine_profile(p.substeps_per_control, p.dt, p.move_duration)
        self._s = np.array([a for a, _ in profile], dtype=np.float64)
        self._srate = np.array([b for _, b in profile], dtype=np.float64)
        self._zeros = np.zeros(max(1, round(max(p.settle_duration, p.control_dt) * p.hz)))
        self._start = np.zeros(n)
        self._delta = np.zeros(n)
        self._targets = np.zeros(n)
        # Views of mjData (fixed addresses for the life of the MjData).
        dof = 3 if self.root == "planar" else 6
        command = d.qfrc_applied[dof:] if self._integrator == "Euler" else d.ctrl
        self._views = (d.xipos, d.ximat, d.cvel, d.subtree_com, d.qpos, command, d.xfrc_applied)
        self._maddr, self._daddr = int(m._address), int(d._address)
        self._badqacc = int(mujoco.mjtWarning.mjWARN_BADQACC)

    # -- lifecycle ---------------------------------------------------------------------
    def close(self) -> None:
        self._closed = True
        self.model = None
        self.data = None

    def _check_open(self) -> None:
        if self._closed:
            raise ConfigError(f"this {self._kind} is closed")

    # -- state -------------------------------------------------------------------------
    def reset(self, pose: Pose = (0.0, 0.0, 0.0), shape_deg: Sequence[float] | None = None) -> None:
        """Place the head at ``pose`` in the given shape, at rest, and let it settle."""
        self._check_open()
        (x, y, yaw), shape = checked_reset(self.units, self.spec, pose, shape_deg)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)  # a fresh state: no warm start, no history
        self._stats[:] = 0.0
        q = d.qpos
        if self.root == "planar":
            q[0], q[1], q[2] = x, y, yaw
        else:
            q[0], q[1], q[2] = x, y, self.spec.radius
            q[3], q[4], q[5], q[6] = math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)
        angles = np.radians(np.array(shape, dtype=np.float64))
        q[self._qadr :] = angles
        self._targets = angles.copy()
        mujoco.mj_kinematics(m, d)
        # The friction frames BulletWorld sees before its first substep are the current ones.
        R = d.ximat[1:]
        t = R[:, [0, 3]]
        self._prev[:] = t / np.linalg.norm(t, axis=1, keepdims=True)
        self._queried = True
        self._hold(round(self.physics.settle_duration * self.physics.hz))

    def hold(self, duration: float) -> None:
        """Keep the joints at their current targets for ``duration`` seconds (a coast)."""
        self._check_open()
        self._hold(round(duration * self.physics.hz))

    def _hold(self, substeps: int) -> None:
        if substeps <= 0:
            return
        self._start[:] = self._targets
        self._delta[:] = 0.0
        zeros = self._zeros if substeps <= len(self._zeros) else np.zeros(substeps)
        self._run(substeps, zeros, zeros)

    def step(self, targets_deg: Sequence[float]) -> None:
        """One control step: move every joint smoothly to its target, then hold."""
        self._check_open()
        if len(targets_deg) != self.units:
            raise ConfigError(expected("targets", f"{self.units} joint angles", len(targets_deg)))
        goal = np.radians(np.array([float(a) for a in targets_deg], dtype=np.float64))
        self._start[:] = self._targets
        self._delta[:] = goal - self._targets
        self._run(len(self._s), self._s, self._srate)
        self._targets = goal

    def _run(self, nsub: int, s: np.ndarray, srate: np.ndarray) -> None:
        xipos, ximat, cvel, com, qpos, ctrl, xfrc = self._views
        args = (
            self._links, self._par, self._qadr, xipos, ximat, cvel, com, qpos, self.data.qvel,
            ctrl, xfrc, self._prev, self._stats, self._start, self._delta, s, srate,
        )  # fmt: skip
        if self.substep_loop == "loop":
            _loop(_mj_step1, _mj_step2, self._maddr, self._daddr, nsub, *args)
        else:
            kernel = _substep if self.substep_loop == "hybrid" else _substep_py
            m, d, step1, step2 = self.model, self.data, mujoco.mj_step1, mujoco.mj_step2
            for k in range(nsub):
                step1(m, d)
                kernel(*args, k)
                step2(m, d)
        self._queried = False
        if self._stats[0] > self.spec.effort and not self._warned:
            self._warned = True
            warnings.warn(
                f"the MuJoCo servo needed {self._stats[0]:.1f} N·m, more than the effort "
                f"{self.spec.effort:g} N·m at which PyBullet's motor saturates: from here on "
                "this primitive is not PyBullet's",
                RuntimeWarning,
                stacklevel=3,
            )
        if self.data.warning[self._badqacc].number:
            raise RuntimeError(
                f"MuJoCo flagged an unstable or huge qacc (kv = {self._kv:g} too stiff for "
                f"{self._integrator}?)"
            )

    # -- queries -----------------------------------------------------------------------
    def _current(self) -> None:
        """Make the kinematics and velocities in mjData describe the current state.

        After mj_step they describe the state *before* the last substep.  Only position
        and velocity stages are recomputed; nothing the next substep reads is changed.
        """
        self._check_open()
        if not self._queried:
            m, d = self.model, self.data
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            self._queried = True

    def max_servo_torque(self) -> float:
        """Largest joint servo torque (N·m) since the last reset (PyBullet caps at effort)."""
        self._check_open()
        return float(self._stats[0])

    def head_pose(self) -> Pose:
        self._check_open()
        q = self.data.qpos
        if self.root == "planar":
            return float(q[0]), float(q[1]), wrap_angle(float(q[2]))
        w, qx, qy, qz = q[3], q[4], q[5], q[6]
        yaw = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return float(q[0]), float(q[1]), yaw

    def joint_angles_deg(self) -> list[float]:
        self._check_open()
        return [math.degrees(a) for a in self.data.qpos[self._qadr :]]

    def link_poses(self) -> list[Pose]:
        """Centre and heading of every link, head first."""
        self._current()
        d = self.data
        out = []
        for b in range(1, self.units + 2):
            R = d.ximat[b]
            out.append((float(d.xipos[b, 0]), float(d.xipos[b, 1]), math.atan2(R[3], R[0])))
        return out

    def max_link_speed(self) -> float:
        """Fastest link-centre speed (m/s); ~0 when the body has come to rest."""
        self._current()
        d = self.data
        w, v = d.cvel[1:, :3], d.cvel[1:, 3:]
        r = d.xipos[1:] - d.subtree_com[1]
        vx = v[:, 0] + w[:, 1] * r[:, 2] - w[:, 2] * r[:, 1]
        vy = v[:, 1] + w[:, 2] * r[:, 0] - w[:, 0] * r[:, 2]
        return float(np.sqrt(vx * vx + vy * vy).max())

    def max_roll_pitch_deg(self) -> float:
        """Largest out-of-plane tilt of any link (0 by construction with the planar root)."""
        self._current()
        d = self.data
        tilt = 0.0
        for b in range(1, self.units + 2):
            R = d.ximat[b].reshape(3, 3)
            # ZYX Euler angles, as getEulerFromQuaternion returns them.
            pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
            roll = math.atan2(R[2, 1], R[2, 2])
            tilt = max(tilt, abs(math.degrees(roll)), abs(math.degrees(pitch)))
        return tilt
