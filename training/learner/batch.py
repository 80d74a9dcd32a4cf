"""The batched step of :mod:`training.envs.vector`: B envs of a pure task in one numba call.

Every float operation is the single env's, in its order (``poses.compose``,
``encoding.goal_observation`` with CPython 3.11's ``hypot``, ``encoding.bin_index``,
the tasks' ``judge``), so each row equals one :class:`~training.learner.assembly.Episode`
step bit for bit; the vector env's test checks it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from training.learner.kernel import _hypot, _mod360
from training.learner.task import PENALTY_DIRECTION, PENALTY_JOINT, SUCCESS

GOALS, FORWARD = 0, 1
# params: x0, y0, yaw0, radius, dir_limit, reward_goal, pen_dir, pen_joint, ux, uy,
# forward angle, forward scale
_P = 12


@njit(cache=True)
def _bin(edges: np.ndarray, value: float) -> int:
    """:func:`training.learner.encoding.bin_index`, the same comparisons."""
    last = len(edges) - 1
    if not value >= edges[0] or value > edges[last]:
        return last
    i = int(np.searchsorted(edges, value, side="right")) - 1
    return last - 1 if i == last else i


@njit(cache=True)
def _observe(
    kind: int, x: float, y: float, yaw: float, gx: float, gy: float, angle: float
) -> tuple[float, float]:
    """The task's ``observe``: (goal distance, direction) or (0, forward direction)."""
    if kind == FORWARD:
        rel = _mod360(math.degrees(angle - yaw))
        if rel > 180.0:
            rel -= 360.0
        return 0.0, rel
    dx, dy = gx - x, gy - y
    rel = _mod360(math.degrees(math.atan2(dy, dx) - yaw))
    if rel > 180.0:
        rel -= 360.0
    return _hypot(dx, dy), rel


@njit(cache=True)
def _write_obs(
    obs: np.ndarray,
    i: int,
    kind: int,
    pose: np.ndarray,
    goal: np.ndarray,
    params: np.ndarray,
    angle_bin: int,
    hl: int,
    hv: int,
    n_actions: int,
    d_edges: np.ndarray,
    r_edges: np.ndarray,
) -> None:
    d, r = _observe(kind, pose[i, 0], pose[i, 1], pose[i, 2], goal[0], goal[1], params[10])
    obs[i, 0] = _bin(d_edges, d)
    obs[i, 1] = _bin(r_edges, r)
    obs[i, 2] = angle_bin
    v = hv
    for k in range(obs.shape[1] - 3):
        if k < hl:
            obs[i, 3 + k] = v % n_actions + 1
            v //= n_actions
        else:
            obs[i, 3 + k] = 0


@njit(cache=True)
def step_batch(
    kind: int,
    actions: np.ndarray,
    pose: np.ndarray,
    ints: np.ndarray,
    params: np.ndarray,
    sizes: np.ndarray,
    successors: np.ndarray,
    disp: np.ndarray,
    angle_bin: np.ndarray,
    goals: np.ndarray,
    d_edges: np.ndarray,
    r_edges: np.ndarray,
    obs: np.ndarray,
    rewards: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    outcome: np.ndarray,
) -> None:
    """One step of every env.  ``ints[i]``: node, history length, history value, steps,
    waypoint index, needs reset.  ``sizes``: actions, past, A^p, root, step cap."""
    n_actions, past, wrap, root, cap = sizes[0], sizes[1], sizes[2], sizes[3], sizes[4]
    for i in range(len(actions)):
        if ints[i, 5] == 1:  # NEXT_STEP autoreset: this step only resets
            pose[i, 0], pose[i, 1], pose[i, 2] = params[0], params[1], params[2]
            ints[i, 0], ints[i, 1], ints[i, 2], ints[i, 3], ints[i, 4], ints[i, 5] = (
                root,
                0,
                0,
                0,
                0,
                0,
            )
            rewards[i], terminated[i], truncated[i], outcome[i] = 0.0, False, False, -1
        else:
            a = actions[i]
            node = ints[i, 0]
            ints[i, 3] += 1
            succ = successors[node, a]
            reward, out = 0.0, -1
            if succ < 0:
                reward, out = params[7], PENALTY_JOINT
            else:
                pair = node * n_actions + a
                x, y, yaw = pose[i, 0], pose[i, 1], pose[i, 2]
                c, s = math.cos(yaw), math.sin(yaw)
                dx, dy = disp[pair, 0], disp[pair, 1]
                nx, ny, nyaw = x + c * dx - s * dy, y + s * dx + c * dy, yaw + disp[pair, 2]
                pose[i, 0], pose[i, 1], pose[i, 2] = nx, ny, nyaw
                ints[i, 0] = succ
                if ints[i, 1] < past:
                    ints[i, 1] += 1
                    ints[i, 2] = ints[i, 2] * n_actions + a
                else:
                    ints[i, 2] = (ints[i, 2] * n_actions + a) % wrap
                if kind == FORWARD:
                    reward = params[11] * ((nx - x) * params[8] + (ny - y) * params[9])
                else:
                    w = ints[i, 4]
                    d, r = _observe(kind, nx, ny, nyaw, goals[w, 0], goals[w, 1], 0.0)
                    if d <= params[3]:
                        reward = params[5]
                        if w + 1 == len(goals):
                            out = SUCCESS
                        else:
                            ints[i, 4] = w + 1
                    elif r > params[4] or r < -params[4]:
                        reward, out = params[6], PENALTY_DIRECTION
            rewards[i] = reward
            terminated[i] = out >= 0
            truncated[i] = ints[i, 3] >= cap
            outcome[i] = out
            if terminated[i] or truncated[i]:
                ints[i, 5] = 1
        w = ints[i, 4]
        _write_obs(
            obs,
            i,
            kind,
            pose,
            goals[w],
            params,
            angle_bin[ints[i, 0]],
            ints[i, 1],
            ints[i, 2],
            n_actions,
            d_edges,
            r_edges,
        )
