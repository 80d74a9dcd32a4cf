"""An exact reduced-coordinate planar engine for the snake: ``ReducedWorld``.

With the joint angles prescribed (a converged Bullet POSITION_CONTROL servo at gains
1/1 puts joint ``n`` at ``ref(t_k) + dt * ref'(t_k)`` at the end of substep ``k``), the
only free coordinates of the snake on flat ground are the head's planar pose
``(x, y, yaw)``.  Each substep sums the external forces on the links (the ``coulomb``
friction law of :mod:`snake_bullet.sim.friction` and btMultiBody's default damping) from
the velocities at the start of the substep, advances the chain's linear momentum ``P``
and its angular momentum ``L`` about the centre of mass, solves them for the base
velocity given the prescribed joint angles and rates, and advances the pose.  The
derivation, the two integrators and the assumptions are in docs/physics.md#the-reduced-engine.

The whole substep loop of a ``reset``/``step``/``hold`` is one numba ``@njit`` call;
:func:`simulate` runs a whole primitive (settle, step, coast) in one call.

Two switches, both defaulting to what PyBullet's ``BulletWorld`` does
(docs/physics.md#the-reduced-engine):

- ``integrator="bullet"``: Bullet's own discretisation, the velocities advanced by
  ``dt * qdd`` in the configuration at the start of the substep (the momentum balance
  less the configuration-rate term ``dt * sum m_i a_i``).  ``"momentum"`` is the plain
  semi-implicit momentum integrator (solve in the end-of-substep configuration); both
  converge to the same motion, they differ by O(dt).  ``"naive"`` (solve in the start
  configuration without that term) is not momentum-conserving and is kept only as the
  negative result it is.
- ``lagged_frames=True``: ``BulletWorld``'s friction reads the link frames of links 1..N with
  ``computeForwardKinematics=0``, i.e. one substep old, so each of those forces is
  turned by the heading the link had one substep earlier.  O(dt); ``False`` applies
  every force in the current frame.

Not modelled, refused with one ConfigError line: ``friction = "native"`` (Bullet's
contact friction needs its contact solver) and servo gains other than 1/1 (the joints
are then not prescribed).  ``solver_iterations*`` mean nothing here and are ignored.
``max_roll_pitch_deg`` is always 0: the model is planar.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from snake_bullet.errors import ConfigError, expected
from snake_bullet.poses import Pose, relative
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.inertia import BULLET_DAMPING, link_inertia
from snake_bullet.sim.lifecycle import ClosesOnExit, checked_reset, world_inputs
from snake_bullet.sim.trajectory import cosine_profile

#: ``(dx, dy, dyaw, residual speed m/s, drift m, turn rad)``, as a cached primitive.
Value = tuple[float, float, float, float, float, float]


REDUCED_INTEGRATORS = {"naive": 0, "momentum": 1, "bullet": 2}

# state: x0, y0, yaw, vx0, vy0, omega | theta[N] | thetadot[N] | cos, sin of the link
# headings one substep ago [N+1] each (the frames BulletWorld's friction reads)
_S = 6


def state_size(units: int) -> int:
    return _S + 2 * units + 2 * (units + 1)


@njit(cache=True)
def _scratch(n1):
    """The per-link work arrays of :func:`_kinematics`: cos, sin, relative rate, COM
    offset (x, y) and joint-driven velocity (x, y)."""
    return (
        np.empty(n1), np.empty(n1), np.empty(n1), np.empty(n1),
        np.empty(n1), np.empty(n1), np.empty(n1),
    )  # fmt: skip


@njit(cache=True)
def _kinematics(psi, th, thd, half, length, c, s, rel, dx, dy, wx, wy):
    """Link headings (as cos/sin), relative rates, COM offsets ``d_i = r_i - r_0`` and
    the joint-driven part ``w_i`` of their velocities, world frame
    (docs/physics.md#the-reduced-engine, §1)."""
    n1 = c.shape[0]
    phi = psi
    rel[0] = 0.0
    c[0] = math.cos(phi)
    s[0] = math.sin(phi)
    for i in range(1, n1):
        phi += th[i - 1]
        rel[i] = rel[i - 1] + thd[i - 1]
        c[i] = math.cos(phi)
        s[i] = math.sin(phi)
    ox = half * c[0]  # front end of link i, relative to r_0
    oy = half * s[0]
    owx = 0.0  # its joint-driven velocity
    owy = 0.0
    for i in range(n1):
        if i > 0:
            ox -= length * c[i - 1]
            oy -= length * s[i - 1]
            owx += length * rel[i - 1] * s[i - 1]
            owy -= length * rel[i - 1] * c[i - 1]
        dx[i] = ox - half * c[i]
        dy[i] = oy - half * s[i]
        wx[i] = owx + half * rel[i] * s[i]
        wy[i] = owy - half * rel[i] * c[i]


@njit(cache=True)
def _joint_velocity_part(thd, half, length, c, s, rel, wx, wy):
    """``w_i`` for new joint rates in the same configuration."""
    n1 = c.shape[0]
    rel[0] = 0.0
    for i in range(1, n1):
        rel[i] = rel[i - 1] + thd[i - 1]
    owx = 0.0
    owy = 0.0
    for i in range(n1):
        if i > 0:
            owx += length * rel[i - 1] * s[i - 1]
            owy -= length * rel[i - 1] * c[i - 1]
        wx[i] = owx + half * rel[i] * s[i]
        wy[i] = owy - half * rel[i] * c[i]


@njit(cache=True)
def _advance(
    state, start, delta, s_prof, r_prof, moving, substeps,
    mass, izz, length, dt, inv_tau, cap_t, cap_l, k1_lin, k2_lin, k1_ang, k2_ang,
    limit, integrator, lag,
):  # fmt: skip
    """``substeps`` substeps of the reduced model, in place on ``state``.

    Joint reference in substep k: ``start + delta * s_prof[k]`` at the rate
    ``delta * r_prof[k]`` when ``moving``, else ``start`` at rate 0 (a hold).
    """
    n = start.shape[0]
    n1 = n + 1
    half = 0.5 * length
    c, s, rel, dx, dy, wx, wy = _scratch(n1)
    th_new = np.empty(n)
    thd_new = np.empty(n)
    total = 0.0
    inertia = 0.0
    for i in range(n1):
        total += mass[i]
        inertia += izz[i]
    th = state[_S : _S + n]
    thd = state[_S + n : _S + 2 * n]
    pc = state[_S + 2 * n : _S + 3 * n + 1]
    ps = state[_S + 3 * n + 1 : _S + 4 * n + 2]
    for k in range(substeps):
        x0 = state[0]
        y0 = state[1]
        psi = state[2]
        vx0 = state[3]
        vy0 = state[4]
        om = state[5]
        _kinematics(psi, th, thd, half, length, c, s, rel, dx, dy, wx, wy)
        dbx = 0.0  # centre of mass offset dbar = r_c - r_0
        dby = 0.0
        for i in range(n1):
            dbx += mass[i] * dx[i]
            dby += mass[i] * dy[i]
        dbx /= total
        dby /= total
        # momenta and external forces from the velocities at the start of the substep
        px = 0.0
        py = 0.0
        lc = 0.0
        fx = 0.0
        fy = 0.0
        tq = 0.0
        sax = 0.0
        say = 0.0
        sda = 0.0
        acx = 0.0
        acy = 0.0
        for i in range(n1):
            vx = vx0 - om * dy[i] + wx[i]
            vy = vy0 + om * dx[i] + wy[i]
            wi = om + rel[i]
            m = mass[i]
            rx = dx[i] - dbx
            ry = dy[i] - dby
            px += m * vx
            py += m * vy
            lc += m * (rx * vy - ry * vx) + izz[i] * wi
            # coulomb friction from the link-frame velocity: t = (c, s), n = (-s, c)
            ft = -m * inv_tau * (vx * c[i] + vy * s[i])
            fn = -m * inv_tau * (-vx * s[i] + vy * c[i])
            if ft > cap_t[i]:
                ft = cap_t[i]
            elif ft < -cap_t[i]:
                ft = -cap_t[i]
            if fn > cap_l[i]:
                fn = cap_l[i]
            elif fn < -cap_l[i]:
                fn = -cap_l[i]
            if lag and i > 0:  # BulletWorld turns it by the frame one substep old
                gx = ft * pc[i] - fn * ps[i]
                gy = ft * ps[i] + fn * pc[i]
            else:
                gx = ft * c[i] - fn * s[i]
                gy = ft * s[i] + fn * c[i]
            # btMultiBody damping: -m v (k1 + k2 |v|) and -I w (k1 + k2 |w|)
            damp = m * (k1_lin + k2_lin * math.sqrt(vx * vx + vy * vy))
            gx -= damp * vx
            gy -= damp * vy
            fx += gx
            fy += gy
            tq += rx * gy - ry * gx - izz[i] * wi * (k1_ang + k2_ang * abs(wi))
            if integrator == 2:
                # centripetal acceleration of d_i at frozen rates (docs/physics.md, §5)
                if i > 0:
                    wj = om + rel[i - 1]
                    acx += length * wj * wj * c[i - 1]
                    acy += length * wj * wj * s[i - 1]
                ax = acx + half * (wi * wi * c[i] - om * om * c[0])
                ay = acy + half * (wi * wi * s[i] - om * om * s[0])
                sax += m * ax
                say += m * ay
                sda += m * (rx * ay - ry * ax)
        px += dt * (fx - sax)
        py += dt * (fy - say)
        lc += dt * (tq - sda)
        for i in range(n1):  # the frames the next substep's friction reads
            pc[i] = c[i]
            ps[i] = s[i]
        # the prescribed joints at the end of the substep: the servo's one-substep lead,
        # held at the URDF limit by Bullet's joint-limit constraint
        for j in range(n):
            target = start[j] + delta[j] * (s_prof[k] + dt * r_prof[k]) if moving else start[j]
            target = min(max(target, -limit), limit)
            th_new[j] = target
            thd_new[j] = (target - th[j]) / dt
        # solve the momenta for the base velocity
        if integrator == 1:  # in the configuration at the end of the substep
            _kinematics(psi, th_new, thd_new, half, length, c, s, rel, dx, dy, wx, wy)
            dbx = 0.0
            dby = 0.0
            for i in range(n1):
                dbx += mass[i] * dx[i]
                dby += mass[i] * dy[i]
            dbx /= total
            dby /= total
        else:  # in the configuration at its start, with the new joint rates
            _joint_velocity_part(thd_new, half, length, c, s, rel, wx, wy)
        jc = inertia
        lw = 0.0
        wbx = 0.0
        wby = 0.0
        for i in range(n1):
            m = mass[i]
            rx = dx[i] - dbx
            ry = dy[i] - dby
            jc += m * (rx * rx + ry * ry)
            lw += m * (rx * wy[i] - ry * wx[i]) + izz[i] * rel[i]
            wbx += m * wx[i]
            wby += m * wy[i]
        om_new = (lc - lw) / jc
        ux = -om_new * dby + wbx / total  # v0 = P/M - (omega k x dbar + wbar)
        uy = om_new * dbx + wby / total
        if integrator == 1:  # dbar, wbar were taken at yaw psi; the end has psi + dt om
            ca = math.cos(dt * om_new)
            sa = math.sin(dt * om_new)
            ux, uy = ca * ux - sa * uy, sa * ux + ca * uy
        vx0n = px / total - ux
        vy0n = py / total - uy
        state[0] = x0 + dt * vx0n
        state[1] = y0 + dt * vy0n
        state[2] = psi + dt * om_new
        state[3] = vx0n
        state[4] = vy0n
        state[5] = om_new
        for j in range(n):
            th[j] = th_new[j]
            thd[j] = thd_new[j]


@njit(cache=True)
def _place(state, x, y, yaw, shape):
    """A body at rest with the head at (x, y, yaw) in ``shape`` (radians)."""
    n = shape.shape[0]
    state[:] = 0.0
    state[0] = x
    state[1] = y
    state[2] = yaw
    h = yaw
    state[_S + 2 * n] = math.cos(h)
    state[_S + 3 * n + 1] = math.sin(h)
    for j in range(n):
        state[_S + j] = shape[j]
        h += shape[j]
        state[_S + 2 * n + 1 + j] = math.cos(h)
        state[_S + 3 * n + 2 + j] = math.sin(h)


@njit(cache=True)
def _max_link_speed(state, n, length):
    n1 = n + 1
    c, s, rel, dx, dy, wx, wy = _scratch(n1)
    th = state[_S : _S + n]
    thd = state[_S + n : _S + 2 * n]
    _kinematics(state[2], th, thd, 0.5 * length, length, c, s, rel, dx, dy, wx, wy)
    best = 0.0
    for i in range(n1):
        vx = state[3] - state[5] * dy[i] + wx[i]
        vy = state[4] + state[5] * dx[i] + wy[i]
        best = max(best, math.sqrt(vx * vx + vy * vy))
    return best


@njit(cache=True)
def _primitive(
    state, shape, target, s_prof, r_prof, settle, coast,
    mass, izz, length, dt, inv_tau, cap_t, cap_l, k1_lin, k2_lin, k1_ang, k2_ang,
    limit, integrator, lag,
):  # fmt: skip
    """Reset at the origin in ``shape``, settle, step to ``target``, coast: the head poses
    before the step, after it and after the coast, and the residual speed."""
    n = shape.shape[0]
    _place(state, 0.0, 0.0, 0.0, shape)
    zero = np.zeros(n)
    args = (mass, izz, length, dt, inv_tau, cap_t, cap_l, k1_lin, k2_lin, k1_ang, k2_ang,
            limit, integrator, lag)  # fmt: skip
    _advance(state, shape, zero, s_prof, r_prof, False, settle, *args)
    out = np.empty(10)
    out[0:3] = state[0:3]
    _advance(state, shape, target - shape, s_prof, r_prof, True, s_prof.shape[0], *args)
    out[3:6] = state[0:3]
    out[9] = _max_link_speed(state, n, length)
    _advance(state, target, zero, s_prof, r_prof, False, coast, *args)
    out[6:9] = state[0:3]
    return out


def _wrap(yaw: float) -> float:
    return math.atan2(math.sin(yaw), math.cos(yaw))  # (-π, π], as BulletWorld's _yaw_of


def _check_physics(physics: PhysicsConfig) -> None:
    if physics.friction != "coulomb":
        raise ConfigError(
            expected(
                "friction",
                "'coulomb' in the reduced engine (native contact friction needs PyBullet's "
                "contact solver: use --engine pybullet)",
                physics.friction,
            )
        )
    if physics.position_gain != 1.0 or physics.velocity_gain != 1.0:
        raise ConfigError(
            expected(
                "servo gains (position_gain, velocity_gain)",
                "(1, 1) in the reduced engine (only then does the servo follow the "
                "reference exactly: use --engine pybullet)",
                (physics.position_gain, physics.velocity_gain),
            )
        )


class _Params:
    """The constant kernel arguments for one (units, spec, physics, options)."""

    def __init__(
        self,
        units: int,
        spec: UnitSpec,
        physics: PhysicsConfig,
        damping: float,
        integrator: str,
        lagged_frames: bool,
        inertia: str = "bullet",
    ) -> None:
        _check_physics(physics)
        if integrator not in REDUCED_INTEGRATORS:
            raise ConfigError(
                expected("integrator", f"one of {sorted(REDUCED_INTEGRATORS)}", integrator)
            )
        if (
            isinstance(damping, bool)
            or not isinstance(damping, int | float)
            or not (math.isfinite(damping) and damping >= 0)
        ):
            raise ConfigError(expected("damping", "a finite number >= 0", damping))
        n1 = units + 1
        m, g = float(spec.mass), float(physics.gravity)
        self.s_prof = np.array(
            [p[0] for p in cosine_profile(physics.substeps_per_control, physics.dt,
                                          physics.move_duration)]
        )  # fmt: skip
        self.r_prof = np.array(
            [p[1] for p in cosine_profile(physics.substeps_per_control, physics.dt,
                                          physics.move_duration)]
        )  # fmt: skip
        self.settle = round(physics.settle_duration * physics.hz)
        k = float(damping)
        self.args: tuple[Any, ...] = (
            np.full(n1, m),
            np.full(n1, link_inertia(spec, inertia)[2]),
            float(spec.link_length),
            float(physics.dt),
            1.0 / physics.coulomb_time_constant,
            np.full(n1, physics.mu_tangential * m * g),
            np.full(n1, physics.mu_lateral * m * g),
            k,
            k,
            k,
            k,
            float(spec.joint_limit_rad),
            REDUCED_INTEGRATORS[integrator],
            bool(lagged_frames),
        )


class ReducedWorld(ClosesOnExit):
    """The :class:`~snake_bullet.sim.bullet_world.BulletWorld` interface on the reduced
    planar model."""

    _kind = "ReducedWorld"

    def __init__(
        self,
        units: int,
        spec: UnitSpec | None = None,
        physics: PhysicsConfig | None = None,
        pose: Pose = (0.0, 0.0, 0.0),
        shape_deg: Sequence[float] | None = None,
        *,
        damping: float = BULLET_DAMPING,
        integrator: str = "bullet",
        lagged_frames: bool = True,
        inertia: str = "bullet",
    ) -> None:
        self.units, self.spec, self.physics = world_inputs(units, spec, physics)
        self._p = _Params(
            self.units, self.spec, self.physics, damping, integrator, lagged_frames, inertia
        )
        self._state = np.zeros(state_size(self.units))
        self._targets = np.zeros(self.units)
        self._zero = np.zeros(self.units)
        self._open = True
        self.reset(pose, shape_deg)

    # -- lifecycle -----------------------------------------------------------------
    def _require_open(self) -> None:
        if not self._open:
            raise ConfigError(f"this {self._kind} is closed")

    def close(self) -> None:
        """Idempotent; a closed world refuses every call but ``close``."""
        self._open = False

    # -- state ---------------------------------------------------------------------
    def reset(self, pose: Pose = (0.0, 0.0, 0.0), shape_deg: Sequence[float] | None = None) -> None:
        """Place the head at ``pose`` in the given shape, at rest, and let it settle."""
        self._require_open()
        (x, y, yaw), shape = checked_reset(self.units, self.spec, pose, shape_deg)
        self._targets = np.radians(np.array(shape, dtype=float))
        _place(self._state, x, y, yaw, self._targets)
        self._hold(self._p.settle)

    def _hold(self, substeps: int) -> None:
        p = self._p
        _advance(
            self._state, self._targets, self._zero, p.s_prof, p.r_prof, False, substeps, *p.args
        )

    def hold(self, duration: float) -> None:
        """Keep the joints at their current targets for ``duration`` seconds (a coast)."""
        self._require_open()
        self._hold(round(duration * self.physics.hz))

    def step(self, targets_deg: Sequence[float]) -> None:
        """One control step: move every joint smoothly to its target, then hold."""
        self._require_open()
        if len(targets_deg) != self.units:
            raise ConfigError(expected("targets", f"{self.units} joint angles", len(targets_deg)))
        goal = np.radians(np.array([float(a) for a in targets_deg]))
        p = self._p
        _advance(
            self._state, self._targets, goal - self._targets, p.s_prof, p.r_prof, True,
            p.s_prof.shape[0], *p.args,
        )  # fmt: skip
        self._targets = goal

    # -- queries -------------------------------------------------------------------
    def head_pose(self) -> Pose:
        self._require_open()
        x, y, yaw = (float(v) for v in self._state[0:3])
        return x, y, _wrap(yaw)

    def joint_angles_deg(self) -> list[float]:
        self._require_open()
        return [math.degrees(a) for a in self._state[_S : _S + self.units]]

    def link_poses(self) -> list[Pose]:
        """Centre and heading of every link, head first."""
        self._require_open()
        x, y, heading = (float(v) for v in self._state[0:3])
        length = self.spec.link_length
        half = length / 2
        poses = [(x, y, _wrap(heading))]
        front = (x + half * math.cos(heading), y + half * math.sin(heading))
        for a in self._state[_S : _S + self.units]:
            front = (front[0] - length * math.cos(heading), front[1] - length * math.sin(heading))
            heading += float(a)
            centre = (front[0] - half * math.cos(heading), front[1] - half * math.sin(heading))
            poses.append((centre[0], centre[1], _wrap(heading)))
        return poses

    def max_link_speed(self) -> float:
        """Fastest link-centre speed (m/s); ~0 when the body has come to rest."""
        self._require_open()
        return float(_max_link_speed(self._state, self.units, self.spec.link_length))

    def max_roll_pitch_deg(self) -> float:
        """The model is planar: no link ever tilts."""
        self._require_open()
        return 0.0


_PARAMS: dict[tuple[Any, ...], _Params] = {}


def simulate(
    units: int,
    spec: UnitSpec | None,
    physics: PhysicsConfig | None,
    shape_deg: Sequence[float],
    target_deg: Sequence[float],
    coast: float,
    *,
    damping: float = BULLET_DAMPING,
    integrator: str = "bullet",
    lagged_frames: bool = True,
    inertia: str = "bullet",
) -> Value:
    """One primitive, ``(dx, dy, dyaw, residual speed, drift, turn)``, as
    :func:`snake_bullet.cache.primitive.simulate_primitive` gives it for
    ``ReducedWorld(units, spec, physics)``, in one compiled call."""
    units, spec, physics = world_inputs(units, spec, physics)
    key = (units, spec, physics, damping, integrator, lagged_frames, inertia)
    params = _PARAMS.get(key)
    if params is None:
        params = _Params(units, spec, physics, damping, integrator, lagged_frames, inertia)
        _PARAMS[key] = params
    shape = [float(a) for a in shape_deg]
    target = [float(a) for a in target_deg]
    if len(shape) != units:
        raise ConfigError(expected("shape", f"{units} joint angles", len(shape)))
    if len(target) != units:
        raise ConfigError(expected("targets", f"{units} joint angles", len(target)))
    limit = spec.joint_limit_deg
    if any(abs(a) > limit for a in shape):
        raise ConfigError(expected("shape", f"angles within ±{limit:g}°", shape))
    out = _primitive(
        np.empty(state_size(units)), np.radians(shape), np.radians(target),
        params.s_prof, params.r_prof, params.settle, round(coast * physics.hz), *params.args,
    )  # fmt: skip
    before = (float(out[0]), float(out[1]), _wrap(out[2]))
    after = (float(out[3]), float(out[4]), _wrap(out[5]))
    end = (float(out[6]), float(out[7]), _wrap(out[8]))
    cx, cy, cyaw = relative(after, end)
    dx, dy, dyaw = relative(before, after)
    return dx, dy, dyaw, float(out[9]), math.hypot(cx, cy), abs(cyaw)
