"""The trial loop compiled with numba: the readable learner's floats, millions of steps a second.

:func:`run_kernel` is :class:`training.learner.task.ReachTask` plus
:func:`training.learner.policy.select_action` plus eq. (1), over flat arrays: the
successor table of the :class:`~snake_bullet.propagation.ShapeGraph`, the
displacement of each ``(node, action)`` asked of a *pure* backend once, each
node's head-angle bin, the encoder's edges and the Q-table's own storage.  It
computes the same floats in the same order (no fastmath; the goal distance is
:func:`training.learner.hypot.hypot_port`, CPython 3.11's ``math.hypot``), so it gives
the readable path's history and Q-table bit for bit (``tests/test_kernel.py``).
Shortcuts that change no decision, each with a band around every critical value inside
which the readable expression decides instead:

* the goal distance enters only through its bin and the goal test, so the squared
  distance decides them except within ``2**-20`` of an edge or the radius, where the
  port is called (:func:`_distance_region`);
* the goal direction enters only through its bin and the penalty, so the tangent of the
  goal in the head's frame decides them without ``atan2`` (:func:`_direction_region`);
* the Boltzmann choice compares ``z`` with the uniform's logit, computed a block at a
  time, instead of the uniform with ``1 / (1 + exp(z))`` (:func:`_choose`);
* the heading's cosine and sine are turned by each pair's rotation instead of calling
  ``cos`` and ``sin``; the position this gives drifts from the readable one by ulps, under
  a bound the kernel carries, and a decision the drift could reach replays the trial's
  pose the readable way and finishes the trial so (:func:`_replay`);
* ``% 360.0`` skips ``fmod`` where ``fmod`` is the identity (:func:`_mod360`).

The arrays are filled lazily.  When a step needs something not there yet (new
uniforms, a node's successors, a displacement, room in the hash table) the
kernel returns *before changing anything in that step*, with its whole
mid-trial state in ``ints``/``floats``; :class:`CompiledLoop` supplies it from
Python (``rng.random``, ``graph.successors``, ``backend.transition``) and calls
again, and the step is redone from the top.  A run that meets a missing
primitive therefore equals a run on a pre-filled cache.

The module stays whole past 400 lines on purpose: :func:`run_kernel` and
:class:`CompiledLoop` are two halves of one protocol, the layout of the state
arrays (the ``I_*``, ``F_*``, ``P_*`` and ``S_*`` indices and the exit codes).
Split, that layout would be defined in one file and relied on in another.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np
from numba import njit

from snake_bullet.backends import Backend
from snake_bullet.propagation import ShapeGraph, count_reachable
from training.learner import hashtable
from training.learner.config import TrainConfig
from training.learner.encoding import StateEncoder, bin_index, goal_observation
from training.learner.hypot import hypot_port
from training.learner.qtable import QTable
from training.learner.task import PENALTY_DIRECTION, PENALTY_JOINT, SUCCESS, TIMEOUT

#: Uniforms per ``rng.random`` block (the block and the index are checkpointed).
BLOCK = 1 << 16
#: Trials per kernel call: the trainer checks ``stop_requested`` between calls.
SLICE = 64

#: Nodes expanded per return to Python for a node's successors where the whole graph is
#: at most ``SMALL_GRAPH`` states (a run then reaches most of it: N = 9, 2,131 states, of
#: which the paper run reaches 2,092); one elsewhere, where most would go unused.
BATCH, SMALL_GRAPH = 64, 20_000

# Kernel exit codes.
DONE, NEED_DRAWS, NEED_SUCCESSORS, NEED_DISPLACEMENT, NEED_ROOM = range(5)
#: ``successors[node, 0]`` of a node not expanded yet.
UNEXPANDED = -2

# Indices into the ``ints`` / ``floats`` state arrays.
(I_NODE, I_HLEN, I_HVAL, I_STATE, I_STEPS, I_IN_TRIAL, I_DRAW, I_DONE, I_NEED, I_TRACE) = range(10)
I_EXACT, I_REPLAYS = 10, 11
F_X, F_Y, F_YAW, F_RETURN, F_C, F_S, F_EXY, F_ECS = range(8)
# ``params`` (float64) and ``sizes`` (int64).
(P_X0, P_Y0, P_YAW0, P_GX, P_GY, P_GOAL_R, P_DIR_LIM) = range(7)
(P_R_GOAL, P_R_DIR, P_R_JOINT, P_ALPHA, P_GAMMA, P_TEMP, P_GOAL_KEY) = range(7, 14)
P_DIST_ROOM, P_DIST_FLOOR = 14, 15
(S_ACTIONS, S_MAX_STEPS, S_PAST, S_WRAP, S_ROOT, S_STRIDE_D, S_STRIDE_R, S_START) = range(8)
S_HASH, S_MASK, S_FAST_POSE = 8, 9, 10

#: Relative half-width of the band around each squared distance edge (and the squared goal
#: radius) inside which the goal distance is computed exactly; outside it the squared
#: distance decides every comparison (see :func:`_distance_region`).
BAND = 2.0**-20
#: The squared distance must lie in ``[D2_MIN, D2_MAX]`` to decide anything.
D2_MIN, D2_MAX = 1e-200, 1e200
#: Half-width (radians) of the band around each critical direction (an edge, the penalty
#: limit, the head's normal) inside which the direction is computed the readable way; far
#: above the ~1e-12 rad by which the readable chain and the tangent can disagree.
DIR_BAND = 1e-7
#: The fast pose's rounding per step (:func:`_replay`): cosine and sine, and position.
EPS = 2.0**-52
ROUND_CS, ROUND_XY = 16.0 * EPS, 8.0 * EPS
#: ``e_xy² DIR_ROOM <= d²`` keeps the direction's drift below ``DIR_BAND / 4`` (:func:`_replay`).
DIR_ROOM = 64.0 / DIR_BAND**2
#: :func:`_choose`: the margin around the uniform's logit, and how near 0 or 1 a uniform
#: must not be, for the logit to decide (errors there are ~1e-15; both are generous).
CHOICE_BAND, CHOICE_U = 1e-7, 1e-6
#: Beyond this heading magnitude (radians) the readable chain's own rounding grows
#: (``atan2(...) - yaw`` in degrees, ``% 360``): the direction is always computed exactly.
YAW_MAX = 1e3

_hypot = njit(cache=True)(hypot_port)


@njit(cache=True)
def _bin(edges: np.ndarray, value: float) -> int:
    """``encoding.bin_index`` (``bisect_right`` is a count over a few edges)."""
    last = edges.size - 1
    if not value >= edges[0] or value > edges[last]:
        return last
    i = -1
    for e in edges:
        if e <= value:
            i += 1
    return last - 1 if i == last else i


@njit(cache=True)
def _q(
    qd: np.ndarray, hkeys: np.ndarray, hvals: np.ndarray, shift: int, use_hash: bool, i: int
) -> float:
    """Q entry ``i`` of the dense table or of the hash table (0.0 when absent)."""
    if not use_hash:
        return qd[i]
    if hkeys.size == 0:
        return 0.0
    j = hashtable.slot_of(hkeys, shift, i)
    return hvals[j] if hkeys[j] == i else 0.0


@njit(cache=True)
def block_logits(draws: np.ndarray) -> np.ndarray:
    """``log((1 - u) / u)`` of each uniform, ``nan`` where :func:`_choose` must not use it."""
    out = np.empty(draws.size)
    for k in range(draws.size):
        u = draws[k]
        out[k] = math.log((1.0 - u) / u) if CHOICE_U < u < 1.0 - CHOICE_U else math.nan
    return out


@njit(cache=True)
def _choose(z: float, u: float, logit: float) -> int:
    """``0 if u < 1 / (1 + exp(z)) else 1`` (two actions), ``exp`` mostly skipped.

    ``u < 1 / (1 + e^z)`` exactly when ``z < L = log((1 - u) / u)``; ``L`` needs only the
    uniform, so it is computed a block at a time (:func:`block_logits`), off the path that
    waits for the Q-values.  Where ``z`` is within ``CHOICE_BAND`` of ``L``, or ``u``
    within ``CHOICE_U`` of 0 or 1 (``L`` is nan: the rounded ``p0`` is too close to ``u``
    or to 1 for the margin), the readable expression decides.
    """
    if z == 0.0:  # exp(±0) is 1: an even choice
        return 0 if u < 0.5 else 1
    if z < logit - CHOICE_BAND:
        return 0
    if z > logit + CHOICE_BAND:
        return 1
    p0 = 1.0 / (1.0 + math.exp(z)) if z < 700.0 else 0.0
    return 0 if u < p0 else 1


@njit(cache=True)
def _mod360(v: float) -> float:
    """Python's ``v % 360.0`` (numba's ``%`` follows CPython's ``float_rem``), without its
    ``fmod`` call for ``|v| < 360``, where ``fmod`` returns ``v`` itself."""
    if -360.0 < v < 360.0:
        if v < 0.0:
            return v + 360.0
        return 0.0 if v == 0.0 else v  # +0.0 for -0.0, as CPython's copysign(0.0, 360.0)
    return v % 360.0


@njit(cache=True)
def _distance_clear(d2: float, bands: np.ndarray) -> bool:
    """Whether the squared distance alone decides (:func:`_distance_region`)."""
    if not D2_MIN <= d2 <= D2_MAX:
        return False
    for k in range(bands.shape[0]):  # noqa: SIM110 - a loop numba compiles to compares
        if bands[k, 0] <= d2 <= bands[k, 1]:
            return False
    return True


@njit(cache=True)
def _distance_region(
    dxg: float,
    dyg: float,
    d_edges: np.ndarray,
    d_keys: np.ndarray,
    bands: np.ndarray,
    goal_r: float,
    goal_key: float,
) -> tuple[int, bool]:
    """``(bin_index(d_edges, dist), dist <= goal_r)`` for ``dist = math.hypot(dxg, dyg)``.

    Only these two comparisons of the distance matter.  ``d2 = dxg² + dyg²`` is within
    a few ulps of ``dist²`` and ``dist`` within one ulp of the true norm, so when ``d2``
    lies outside every band ``c² (1 ± BAND)`` of a positive critical value ``c`` (the edges
    and the radius; ``bands`` holds the bounds), ``d2`` against ``c²`` (``d_keys``; ``-1``
    for ``c <= 0``, below every ``d2 >= D2_MIN``) orders exactly as ``dist`` against ``c``.
    Inside a band, or for a tiny, huge or NaN ``d2``, the exact port decides.
    """
    d2 = dxg * dxg + dyg * dyg
    if _distance_clear(d2, bands):
        return _bin(d_keys, d2), d2 < goal_key
    dist = _hypot(dxg, dyg)
    return _bin(d_edges, dist), dist <= goal_r


@njit(cache=True)
def _replay(
    path: np.ndarray, steps: int, displacement: np.ndarray, x0: float, y0: float, yaw0: float
) -> tuple[float, float, float, float, float, float, float]:
    """The trial's pose the readable way: ``(x, y, yaw, cos yaw, sin yaw)`` after ``steps``
    pairs of ``path``, and the heading's cosine and sine one step before.

    Outside it the kernel keeps a *fast pose*: the heading's cosine and sine are turned by
    each pair's stored rotation instead of calling ``cos`` and ``sin`` (a third of a step's
    time).  Its ``x, y`` then drift from the readable ones by a few ulps a step, so the
    kernel bounds the drift: ``e_cs`` bounds the cosine and sine's error (a rotation keeps
    an error's length; each step adds its rounding, ``ROUND_CS``, and the heading sum's,
    ``|yaw| eps``) and ``e_xy`` the position's (``e_cs`` times the step, plus both sides'
    rounding, ``ROUND_XY``).  A decision is taken on the fast pose only while the drift is
    far inside its band: the squared distance moves by at most ``4 e_xy sqrt(d² + c²)``
    (``c`` the smallest critical distance), against ``BAND c² / 2`` (``P_DIST_ROOM``), and
    the direction by ``sqrt(2) e_xy / d + 2 e_cs`` radians, against ``DIR_BAND / 2``
    (``DIR_ROOM`` and ``e_cs <= DIR_BAND / 8``).  Otherwise this replay gives the readable pose and
    the trial goes on the readable way: the same decisions, in every case.
    """
    x, y, yaw = x0, y0, yaw0
    c, s = math.cos(yaw), math.sin(yaw)
    c_old, s_old = c, s
    for k in range(steps):
        pair = path[k]
        dx, dy, dth = displacement[pair, 0], displacement[pair, 1], displacement[pair, 2]
        x, y, yaw = x + c * dx - s * dy, y + s * dx + c * dy, yaw + dth
        c_old, s_old = c, s
        c, s = math.cos(yaw), math.sin(yaw)
    return x, y, yaw, c, s, c_old, s_old


@njit(cache=True)
def _turn(
    c: float,
    s: float,
    e_xy: float,
    e_cs: float,
    x: float,
    y: float,
    yaw: float,
    dx: float,
    dy: float,
    cd: float,
    sd: float,
) -> tuple[float, float, float, float]:
    """The fast pose's heading after a step that moved by ``(dx, dy)`` to ``(x, y, yaw)``:
    ``(c, s)`` turned by the pair's ``(cos dyaw, sin dyaw)``, and both error bounds grown
    (:func:`_replay`); ``e_xy`` takes this step's ``e_cs``, the one its ``c, s`` had."""
    e_xy += e_cs * (abs(dx) + abs(dy)) + ROUND_XY * (abs(x) + abs(y) + abs(dx) + abs(dy))
    e_cs += ROUND_CS * (1.0 + abs(yaw))
    return c * cd - s * sd, s * cd + c * sd, e_xy, e_cs


@njit(cache=True)
def _direction_region(
    u: float, v: float, yaw: float, t_edges: np.ndarray, critical: np.ndarray, limits: np.ndarray
) -> tuple[int, int]:
    """``(penalty, bin_index(r_edges, rel))`` for the direction ``rel`` of the goal seen
    from the head, without ``atan2``; ``(-1, 0)`` where the readable chain must decide.

    ``(u, v)`` is the goal offset in the head's frame.  For ``u > 0`` the direction lies
    in (−90°, 90°), where it orders as its tangent ``t = v / u``; each edge ``e`` becomes
    ``tan e`` (``t_edges``: ±inf at or beyond ±90°, which no such ``t`` passes), and the
    penalty limits ``±L`` become ``limits``.  ``t`` and ``tan e`` differ in angle by at
    least ``|sin(φ − e)| = |t − T| / sqrt((1 + t²)(1 + T²))``, so outside
    ``(t − T)² ≤ DIR_BAND² (1 + t²)(1 + T²)`` (``critical`` rows: ``T`` and
    ``DIR_BAND² (1 + T²)`` for every finite ``T``) the readable ``rel`` orders as ``t``.
    Behind the head (``u < 0``, beyond ±90°) is a penalty where the limit is at most 90°
    (``limits[2]``); the head's normal (``u`` near 0), a large or non-finite heading, and
    the rest go the readable way.
    """
    if not -YAW_MAX < yaw < YAW_MAX:
        return -1, 0
    margin = DIR_BAND * (abs(u) + abs(v))
    if not u > margin:
        if u < -margin and limits[2] != 0.0:
            return 1, 0  # behind the head, beyond ±90° >= the limit
        return -1, 0
    t = v / u
    scale = 1.0 + t * t
    for k in range(critical.shape[0]):
        d = t - critical[k, 0]
        if d * d <= critical[k, 1] * scale:
            return -1, 0
    if t > limits[0] or t < limits[1]:
        return 1, 0
    return 0, _bin(t_edges, t)


@njit(cache=True, nogil=True)
def run_kernel(
    ints: np.ndarray,
    floats: np.ndarray,
    params: np.ndarray,
    sizes: np.ndarray,
    successors: np.ndarray,
    displacement: np.ndarray,
    known: np.ndarray,
    angle_code: np.ndarray,
    d_edges: np.ndarray,
    d_keys: np.ndarray,
    bands: np.ndarray,
    r_edges: np.ndarray,
    t_edges: np.ndarray,
    critical: np.ndarray,
    limits: np.ndarray,
    offsets: np.ndarray,
    qd: np.ndarray,
    hkeys: np.ndarray,
    hvals: np.ndarray,
    hcount: np.ndarray,
    draws: np.ndarray,
    draw_logits: np.ndarray,
    out_outcome: np.ndarray,
    out_steps: np.ndarray,
    out_return: np.ndarray,
    trace_pose: np.ndarray,
    trace_state: np.ndarray,
    path: np.ndarray,
) -> int:
    """Run trials until ``out_outcome`` is full (``DONE``) or something is missing."""
    x0, y0, yaw0 = params[P_X0], params[P_Y0], params[P_YAW0]
    gx, gy, goal_r, dir_lim = params[P_GX], params[P_GY], params[P_GOAL_R], params[P_DIR_LIM]
    r_goal, r_dir, r_joint = params[P_R_GOAL], params[P_R_DIR], params[P_R_JOINT]
    alpha, gamma, temp = params[P_ALPHA], params[P_GAMMA], params[P_TEMP]
    goal_key = params[P_GOAL_KEY]
    n_actions, max_steps, past = sizes[S_ACTIONS], sizes[S_MAX_STEPS], sizes[S_PAST]
    wrap, root, s_start = sizes[S_WRAP], sizes[S_ROOT], sizes[S_START]
    stride_d, stride_r = sizes[S_STRIDE_D], sizes[S_STRIDE_R]
    mask = sizes[S_MASK]  # wrap - 1 when wrap is a power of two (then % wrap is & mask)
    use_hash = sizes[S_HASH] != 0
    shift = hashtable.shift_of(hkeys.size) if hkeys.size > 0 else 64
    room = np.int64(hkeys.size * hashtable.MAX_LOAD)

    node, hl, hv, s = ints[I_NODE], ints[I_HLEN], ints[I_HVAL], ints[I_STATE]
    steps, in_trial, di, done = ints[I_STEPS], ints[I_IN_TRIAL], ints[I_DRAW], ints[I_DONE]
    traced = ints[I_TRACE]
    x, y, yaw, ret = floats[F_X], floats[F_Y], floats[F_YAW], floats[F_RETURN]
    unit_temp = temp == 1.0
    dist_room, dist_floor = params[P_DIST_ROOM], params[P_DIST_FLOOR]
    c0, s0 = math.cos(yaw0), math.sin(yaw0)
    # The heading's cosine and sine, carried from step to step, and the error bounds of the
    # fast pose (_replay); ``exact`` trials (traced, or past a band) use the C library's.
    c, sn, e_xy, e_cs = floats[F_C], floats[F_S], floats[F_EXY], floats[F_ECS]
    exact = ints[I_EXACT] != 0
    exact_trials = sizes[S_FAST_POSE] == 0 or trace_state.shape[0] > 0
    count = out_outcome.size
    status = DONE
    weights = np.empty(n_actions)

    def q(i: int) -> float:
        return _q(qd, hkeys, hvals, shift, use_hash, i)

    while done < count:
        if in_trial == 0:
            x, y, yaw, ret, c, sn = x0, y0, yaw0, 0.0, c0, s0
            e_xy, e_cs, exact = 0.0, 0.0, exact_trials
            node, hl, hv, s, steps, in_trial = root, 0, 0, s_start, 0, 1
        # -- everything this step needs, before anything changes ----------------------------
        if di >= draws.size:
            status = NEED_DRAWS
            break
        u = draws[di]
        base = s * n_actions
        if n_actions == 2:
            z = q(base + 1) - q(base)
            if not unit_temp:  # z / 1.0 is z: skip the division at T = 1
                z /= temp
            a = _choose(z, u, draw_logits[di])
        else:
            top = q(base)
            for k in range(1, n_actions):
                v = q(base + k)
                if v > top:
                    top = v
            total = 0.0
            for k in range(n_actions):
                weights[k] = math.exp((q(base + k) - top) / temp)
                total += weights[k]
            threshold, acc, a = u * total, 0.0, n_actions - 1
            for k in range(n_actions):
                acc += weights[k]
                if threshold < acc:
                    a = k
                    break
        succ = successors[node, a]
        if succ == UNEXPANDED:
            ints[I_NEED] = node
            status = NEED_SUCCESSORS
            break
        pair = node * n_actions + a
        if succ >= 0 and known[pair] == 0:
            ints[I_NEED] = pair
            status = NEED_DISPLACEMENT
            break
        i = base + a
        slot = -1
        if use_hash:
            if hkeys.size == 0:
                status = NEED_ROOM
                break
            slot = hashtable.slot_of(hkeys, shift, i)
            if hkeys[slot] != i and hcount[0] + 1 > room:
                status = NEED_ROOM
                break
        # -- the step ----------------------------------------------------------------------
        di += 1
        steps += 1
        s2 = s
        outcome = TIMEOUT
        if succ < 0:
            r, outcome, target = r_joint, PENALTY_JOINT, r_joint
        else:
            node = succ
            if hl < past:
                hl, hv = hl + 1, hv * n_actions + a
            else:
                hv = (hv * n_actions + a) & mask if mask >= 0 else (hv * n_actions + a) % wrap
            dx, dy, dth = displacement[pair, 0], displacement[pair, 1], displacement[pair, 2]
            path[steps - 1] = pair
            x, y, yaw = x + c * dx - sn * dy, y + sn * dx + c * dy, yaw + dth
            c_old, s_old = c, sn
            if exact:
                c, sn = math.cos(yaw), math.sin(yaw)
            else:
                c, sn, e_xy, e_cs = _turn(
                    c,
                    sn,
                    e_xy,
                    e_cs,
                    x,
                    y,
                    yaw,
                    dx,
                    dy,
                    displacement[pair, 3],
                    displacement[pair, 4],
                )
            dxg, dyg, d2 = gx - x, gy - y, 0.0
            if not exact:
                d2 = dxg * dxg + dyg * dyg
                if not (
                    e_xy * e_xy * (d2 + dist_floor) <= dist_room
                    and e_xy * e_xy * DIR_ROOM <= d2
                    and e_cs <= DIR_BAND / 8.0
                    and _distance_clear(d2, bands)
                ):
                    x, y, _, c, sn, c_old, s_old = _replay(path, steps, displacement, x0, y0, yaw0)
                    exact, dxg, dyg = True, gx - x, gy - y
                    ints[I_REPLAYS] += 1
            if exact:
                d_bin, reached = _distance_region(
                    dxg, dyg, d_edges, d_keys, bands, goal_r, goal_key
                )
            else:
                d_bin, reached = _bin(d_keys, d2), d2 < goal_key
            penalty, r_bin = -1, 0
            if not reached:
                # the goal in the old heading's frame, turned by dth
                u_o, v_o = c_old * dxg + s_old * dyg, c_old * dyg - s_old * dxg
                cd, sd = displacement[pair, 3], displacement[pair, 4]
                u_h, v_h = cd * u_o + sd * v_o, cd * v_o - sd * u_o
                penalty, r_bin = _direction_region(u_h, v_h, yaw, t_edges, critical, limits)
                if penalty < 0:  # the readable chain (encoding.goal_observation)
                    if not exact:
                        x, y, _, c, sn, c_old, s_old = _replay(
                            path, steps, displacement, x0, y0, yaw0
                        )
                        exact, dxg, dyg = True, gx - x, gy - y
                        ints[I_REPLAYS] += 1
                    rel = _mod360(math.degrees(math.atan2(dyg, dxg) - yaw))
                    if rel > 180.0:
                        rel -= 360.0
                    penalty = 1 if rel > dir_lim or rel < -dir_lim else 0
                    if penalty == 0:
                        r_bin = _bin(r_edges, rel)
            if reached:
                r, outcome, target = r_goal, SUCCESS, r_goal
            elif penalty == 1:
                r, outcome, target = r_dir, PENALTY_DIRECTION, r_dir
            else:
                s2 = d_bin * stride_d + r_bin * stride_r + angle_code[node] + offsets[hl] + hv
                b2 = s2 * n_actions
                best = q(b2)
                for k in range(1, n_actions):
                    v = q(b2 + k)
                    if v > best:
                        best = v
                r, target = 0.0, gamma * best
        if use_hash:
            if hkeys[slot] != i:
                hkeys[slot] = i
                hvals[slot] = 0.0
                hcount[0] += 1
            hvals[slot] += alpha * (target - hvals[slot])
        else:
            qd[i] += alpha * (target - qd[i])
        ret += r
        if traced < trace_state.shape[0]:
            trace_state[traced, 0], trace_state[traced, 1] = s, a
            trace_pose[traced, 0], trace_pose[traced, 1], trace_pose[traced, 2] = x, y, yaw
            traced += 1
        if outcome != TIMEOUT or steps >= max_steps:
            out_outcome[done], out_steps[done], out_return[done] = outcome, steps, ret
            done += 1
            in_trial = 0
        else:
            s = s2
    ints[I_NODE], ints[I_HLEN], ints[I_HVAL], ints[I_STATE] = node, hl, hv, s
    ints[I_STEPS], ints[I_IN_TRIAL], ints[I_DRAW], ints[I_DONE] = steps, in_trial, di, done
    ints[I_TRACE] = traced
    floats[F_X], floats[F_Y], floats[F_YAW], floats[F_RETURN] = x, y, yaw, ret
    floats[F_C], floats[F_S], floats[F_EXY], floats[F_ECS] = c, sn, e_xy, e_cs
    ints[I_EXACT] = 1 if exact else 0
    return status


def _critical_distances(edges: tuple[float, ...], goal_r: float) -> list[float] | None:
    """The positive edges and the radius, the radius last; ``None`` when a square would not
    lie far inside ``[D2_MIN, D2_MAX]`` (then every distance is computed exactly)."""
    critical = [c for c in (*edges, goal_r) if c > 0.0]
    if any(not D2_MIN < c * c * (1.0 - BAND) < c * c * (1.0 + BAND) < D2_MAX for c in critical):
        return None
    return critical


def distance_keys(edges: tuple[float, ...], goal_r: float) -> tuple[np.ndarray, np.ndarray]:
    """The squared distance edges (``-1`` for an edge at or below 0) and the bands
    ``c² (1 ± BAND)`` of :func:`_distance_region`, the goal radius's last; no band (every
    distance exact) when a critical value's square would not be far inside the range."""
    keys = np.array([e * e if e > 0.0 else -1.0 for e in edges], dtype=np.float64)
    critical = _critical_distances(edges, goal_r)
    if critical is None:
        bands = np.array([[0.0, np.inf]])  # covers every d2: always exact
    else:
        bands = np.array([[c * c * (1.0 - BAND), c * c * (1.0 + BAND)] for c in critical])
    return keys, bands


def distance_room(edges: tuple[float, ...], goal_r: float) -> tuple[float, float] | None:
    """``(P_DIST_ROOM, P_DIST_FLOOR)`` of the fast pose (:func:`_replay`), from the smallest
    critical distance; ``None`` where no distance is decided squared (no fast pose)."""
    critical = _critical_distances(edges, goal_r)
    if not critical:
        return None
    c_min = min(critical)
    return (BAND * c_min * c_min / 8.0) ** 2, c_min * c_min


def direction_keys(
    edges: tuple[float, ...], limit_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tangents of :func:`_direction_region`: ``(t_edges, critical, limits)``."""

    def tangent(deg: float) -> float:
        if deg >= 90.0:
            return math.inf
        if deg <= -90.0:
            return -math.inf
        return math.tan(math.radians(deg))

    t_edges = np.array([tangent(e) for e in edges], dtype=np.float64)
    limits = np.array(
        [tangent(limit_deg), tangent(-limit_deg), 1.0 if limit_deg <= 90.0 else 0.0],
        dtype=np.float64,
    )
    finite = [t for t in (*t_edges.tolist(), *limits[:2].tolist()) if math.isfinite(t)]
    critical = np.array([[t, DIR_BAND**2 * (1.0 + t * t)] for t in finite], dtype=np.float64)
    return t_edges, critical.reshape(-1, 2), limits


class CompiledLoop:
    """The arrays :func:`run_kernel` works on, grown and filled on demand from Python.

    One per trainer: the graph, the backend (which must be ``pure``) and the
    encoder are the trainer's; the Q-table and the uniforms are passed in on
    every call, so a loaded checkpoint or a replaced table is used as it is.
    """

    def __init__(
        self, config: TrainConfig, graph: ShapeGraph, encoder: StateEncoder, backend: Backend
    ) -> None:
        if not backend.pure:
            raise ValueError("the compiled loop needs a pure backend")
        task, learning = config.task, config.learning
        self.graph, self.encoder, self.backend = graph, encoder, backend
        self.n_actions = n_actions = len(task.actions_deg)
        _, n_dir, n_ang, n_hist = encoder.shape
        x0, y0, yaw0 = task.start_pose
        self.params = np.array(
            [
                x0,
                y0,
                yaw0,
                task.goal[0],
                task.goal[1],
                task.goal_radius,
                task.direction_limit_deg,
                task.reward_goal,
                task.penalty_direction,
                task.penalty_joint,
                learning.alpha,
                learning.gamma,
                learning.temperature,
                task.goal_radius * task.goal_radius,
                0.0,
                0.0,
            ],
            dtype=np.float64,
        )
        wrap = n_actions**encoder.config.past
        start = encoder.index(
            *goal_observation(x0, y0, yaw0, task.goal), graph.states[graph.root].angles[0], 0
        )
        self.sizes = np.array(
            [
                n_actions,
                task.max_steps,
                encoder.config.past,
                wrap,
                graph.root,
                n_dir * n_ang * n_hist,
                n_ang * n_hist,
                start,
                0,
                wrap - 1 if wrap & (wrap - 1) == 0 else -1,
                0,
            ],
            dtype=np.int64,
        )
        self.d_edges = np.array(encoder.distance_edges, dtype=np.float64)
        self.d_keys, self.bands = distance_keys(encoder.distance_edges, task.goal_radius)
        room = distance_room(encoder.distance_edges, task.goal_radius)
        if room is not None:
            self.params[P_DIST_ROOM], self.params[P_DIST_FLOOR] = room
            self.sizes[S_FAST_POSE] = 1
        self.path = np.zeros(task.max_steps, dtype=np.int64)
        self.r_edges = np.array(encoder.direction_edges, dtype=np.float64)
        self.t_edges, self.critical, self.limits = direction_keys(
            encoder.direction_edges, task.direction_limit_deg
        )
        self.offsets = np.array(encoder.history.offsets, dtype=np.int64)
        self.ints = np.zeros(12, dtype=np.int64)
        self.floats = np.zeros(8, dtype=np.float64)
        self.successors = np.full((0, n_actions), UNEXPANDED, dtype=np.int64)
        #: Per pair: ``dx, dy, dyaw`` and ``cos dyaw, sin dyaw`` (:meth:`_store`).
        self.displacement = np.zeros((0, 5), dtype=np.float64)
        self.known = np.zeros(0, dtype=np.uint8)
        self.angle_code = np.zeros(0, dtype=np.int64)
        self._coded = 0  # nodes whose angle code is set
        self._grow(max(len(graph), 64))
        for node, row in enumerate(graph.next):  # whatever the graph has expanded already
            if row is not None:
                self.successors[node] = row
        self.stops = 0  # how often the kernel came back for something (for benchmarks)
        self._logits_of: np.ndarray | None = None
        self._block_logits = np.zeros(0)
        self.replays = 0  # trials that left the fast pose (_replay; for benchmarks and tests)
        root = graph.states[graph.root]
        small = not any(root.angles) and (
            count_reachable(root.units, graph.actions, graph.limit_deg)[0] <= SMALL_GRAPH
        )
        #: Nodes expanded per ``NEED_SUCCESSORS`` (:meth:`_expand`).
        self.batch = BATCH if small else 1

    def _grow(self, nodes: int) -> None:
        """Room for ``nodes`` graph nodes, and every interned node's angle code."""
        capacity = len(self.angle_code)
        if nodes > capacity:
            capacity = max(nodes, 2 * capacity)
            a = self.n_actions
            succ = np.full((capacity, a), UNEXPANDED, dtype=np.int64)
            succ[: len(self.successors)] = self.successors
            disp = np.zeros((capacity * a, 5), dtype=np.float64)
            disp[: len(self.displacement)] = self.displacement
            known = np.zeros(capacity * a, dtype=np.uint8)
            known[: len(self.known)] = self.known
            code = np.zeros(capacity, dtype=np.int64)
            code[: len(self.angle_code)] = self.angle_code
            self.successors, self.displacement = succ, disp
            self.known, self.angle_code = known, code
        n_hist, edges, states = self.encoder.shape[3], self.encoder.angle_edges, self.graph.states
        for node in range(self._coded, len(states)):
            self.angle_code[node] = bin_index(edges, states[node].angles[0]) * n_hist
        self._coded = len(states)

    def _expand(self, node: int) -> None:
        """``node``'s successor row and, breadth first, those of up to ``batch - 1`` nodes
        below it, with every displacement of their pairs that the backend already holds
        (:meth:`Backend.known`, which simulates nothing): one return to Python instead of
        one per node and per pair.  A pair it lacks is left to ``NEED_DISPLACEMENT``, so
        a cold cache simulates what it did, when it did."""
        graph, a = self.graph, self.n_actions
        queue, seen = deque([node]), {node}
        rows: list[tuple[int, list[int]]] = []
        while queue and len(rows) < self.batch:
            here = queue.popleft()
            if here < len(self.angle_code) and self.successors[here, 0] != UNEXPANDED:
                continue
            row = graph.successors(here)
            rows.append((here, row))
            for succ in row:
                if succ >= 0 and succ not in seen:
                    seen.add(succ)
                    queue.append(succ)
        self._grow(len(graph))
        for here, row in rows:
            self.successors[here] = row
            for action, succ in enumerate(row):
                pair = here * a + action
                if succ >= 0 and self.known[pair] == 0:
                    delta = self.backend.known(here, action)
                    if delta is not None:
                        self._store(pair, delta)

    def _store(self, pair: int, delta: tuple[float, float, float]) -> None:
        """A pair's displacement, with the rotation by its heading change that the fast pose
        (:func:`_turn`) and the direction's frame apply (approximations the kernel bounds,
        never a result)."""
        dx, dy, dyaw = delta
        self.displacement[pair] = (dx, dy, dyaw, math.cos(dyaw), math.sin(dyaw))
        self.known[pair] = 1

    def _logits(self, draws: np.ndarray) -> np.ndarray:
        """:func:`block_logits` of the current block, computed once per block."""
        if self._logits_of is not draws:
            self._logits_of, self._block_logits = draws, block_logits(draws)
        return self._block_logits

    def load_all_pairs(self) -> None:
        """Expand the whole graph and ask the backend every in-limit pair up front (tests and
        benchmarks compare this with the lazy loading; training never needs it).  Not a
        cache prefill: that simulates primitives (:func:`snake_bullet.cache.fill.prefill`);
        this copies a backend's answers into the kernel's arrays."""
        self.graph.expand_all()
        self._grow(len(self.graph))
        for node, row in enumerate(self.graph.next):
            if row is not None:
                self.successors[node] = row
        for node, action, _ in self.graph.edges():
            pair = node * self.n_actions + action
            self._store(pair, self.backend.transition(node, action))

    def run(
        self,
        count: int,
        qtable: QTable,
        draws: np.ndarray,
        draw_index: int,
        new_block: Callable[[], np.ndarray],
        trace: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """``count`` whole trials: ``(outcome, steps, return, draws, draw index)``.

        ``new_block()`` gives the next :data:`BLOCK` uniforms when ``draws`` runs out.

        ``trace`` (poses ``(T, 3)``, int64 ``(T, 2)``), when given, receives the head
        pose after each of the first ``T`` steps, and the state and action before it.
        """
        out_o = np.zeros(count, dtype=np.int8)
        out_s = np.zeros(count, dtype=np.int32)
        out_r = np.zeros(count, dtype=np.float64)
        trace_pose, trace_state = (
            trace if trace is not None else (np.zeros((0, 3)), np.zeros((0, 2), dtype=np.int64))
        )
        ints, floats, sizes = self.ints, self.floats, self.sizes
        ints[:] = 0
        ints[I_DRAW] = draw_index
        dense = qtable.kind == "dense"
        sizes[S_HASH] = 0 if dense else 1
        empty_f, empty_i = np.zeros(0), np.zeros(0, dtype=np.int64)
        while True:
            if dense:
                qd, hkeys, hvals, hcount = qtable.dense_array(), empty_i, empty_f, empty_i
            else:
                table = qtable.hash
                qd, hkeys, hvals, hcount = empty_f, table.keys, table.vals, table.count
            status = run_kernel(
                ints,
                floats,
                self.params,
                sizes,
                self.successors,
                self.displacement,
                self.known,
                self.angle_code,
                self.d_edges,
                self.d_keys,
                self.bands,
                self.r_edges,
                self.t_edges,
                self.critical,
                self.limits,
                self.offsets,
                qd,
                hkeys,
                hvals,
                hcount,
                draws,
                self._logits(draws),
                out_o,
                out_s,
                out_r,
                trace_pose,
                trace_state,
                self.path,
            )
            if status == DONE:
                self.replays += int(ints[I_REPLAYS])
                return out_o, out_s, out_r, draws, int(ints[I_DRAW])
            self.stops += 1
            if status == NEED_DRAWS:
                draws, ints[I_DRAW] = new_block(), 0
            elif status == NEED_SUCCESSORS:
                self._expand(int(ints[I_NEED]))
            elif status == NEED_DISPLACEMENT:
                pair = int(ints[I_NEED])
                self._store(pair, self.backend.transition(*divmod(pair, self.n_actions)))
            elif status == NEED_ROOM:
                qtable.hash.grow()
            else:  # pragma: no cover - the kernel returns only the codes above
                raise AssertionError(f"kernel status {status}")


__all__ = ["BLOCK", "CompiledLoop", "run_kernel"]
