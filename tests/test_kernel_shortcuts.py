"""The compiled loop's shortcuts (training/learner/kernel.py) against the readable
expressions they stand in for, decision for decision, where the decisions are closest:

* the goal direction's penalty and bin from the tangent, without ``atan2``;
* the Boltzmann choice from the uniform's logit, without ``exp``;
* the fast pose: the drift bounds hold at every step of long walks, and a trial that
  meets a band replays its pose and ends the readable way (kernel == readable loop).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fakes import assert_same_run, constant_backend, learner_config
from numba import njit

from snake_bullet.poses import compose
from training.learner.encoding import bin_index
from training.learner.kernel import (
    CHOICE_U,
    _choose,
    _direction_region,
    _replay,
    _turn,
    block_logits,
    direction_keys,
)
from training.learner.policy import select_action
from training.learner.trainer import Trainer


# -- the direction ---------------------------------------------------------------------------
@njit  # not cached: numba's cache would keep a changed kernel function's old code
def _direction_many(dxg, dyg, yaw_old, dth, t_edges, critical, limits):
    """The kernel's fast-pose frame: the goal in the old heading's frame, turned by dth."""
    out = np.empty((2, dxg.size), dtype=np.int64)
    for i in range(dxg.size):
        c_old, s_old = math.cos(yaw_old[i]), math.sin(yaw_old[i])
        u_o = c_old * dxg[i] + s_old * dyg[i]
        v_o = c_old * dyg[i] - s_old * dxg[i]
        cd, sd = math.cos(dth[i]), math.sin(dth[i])
        u, v = cd * u_o + sd * v_o, cd * v_o - sd * u_o
        out[0, i], out[1, i] = _direction_region(
            u, v, yaw_old[i] + dth[i], t_edges, critical, limits
        )
    return out


def _readable_direction(dxg: float, dyg: float, yaw: float) -> float:
    """encoding.goal_observation's direction, as the readable task computes it."""
    rel = math.degrees(math.atan2(dyg, dxg) - yaw) % 360.0
    return rel - 360.0 if rel > 180.0 else rel


def _goals_near(critical_deg, seed):
    """Goal offsets whose direction from the head lies within 1e-13..1e-3 degrees of a
    critical direction (either side, exactly on it too), others spread over the circle,
    and headings small, large and beyond the kernel's YAW_MAX."""
    rng = np.random.default_rng(seed)
    n = 120_000
    yaw_old = np.concatenate([rng.uniform(-20, 20, n - 2_000), rng.uniform(-3e3, 3e3, 2_000)])
    dth = rng.uniform(-0.2, 0.2, n)
    near = np.array(critical_deg)[rng.integers(0, len(critical_deg), n // 2)]
    offset = np.sign(rng.uniform(-1, 1, n // 2)) * 10.0 ** rng.uniform(-13, -3, n // 2)
    offset[:200] = 0.0
    rel = np.concatenate([near + offset, rng.uniform(-180, 180, n - n // 2)])
    world = yaw_old + dth + np.radians(rel)
    r = rng.uniform(0.3, 6.0, n)
    return r * np.cos(world), r * np.sin(world), yaw_old, dth


@pytest.mark.parametrize(
    ("edges", "limit"),
    [
        (tuple(float(e) for e in range(-90, 91, 20)), 90.0),  # the paper's bins
        ((-45.0, -10.0, 0.0, 10.0, 45.0), 45.0),
        ((-120.0, -60.0, 0.0, 60.0, 120.0), 120.0),  # edges and limit beyond ±90°
        ((-90.0, 90.0), 30.0),
    ],
)
def test_the_direction_region_is_the_readable_chains(edges, limit):
    """Wherever the tangent decides, it gives the readable penalty and bin; it decides
    nearly every ordinary direction and leaves the closest ones to the readable chain.

    Mutations tried: ``critical`` built with a zero band in ``direction_keys`` fails (a
    direction within 1e-13° of an edge binned on the wrong side); the behind-the-head
    shortcut without its ``limits[2]`` check fails the 120° case.
    """
    t_edges, critical, limits = direction_keys(edges, limit)
    dxg, dyg, yaw_old, dth = _goals_near([*edges, limit, -limit, 90.0, -90.0, 180.0], seed=3)
    got = _direction_many(dxg, dyg, yaw_old, dth, t_edges, critical, limits)
    decided = got[0] >= 0
    wrong = 0
    for i in np.flatnonzero(decided).tolist():
        rel = _readable_direction(dxg[i], dyg[i], yaw_old[i] + dth[i])
        penalty = abs(rel) > limit
        if got[0, i] != int(penalty) or (not penalty and got[1, i] != bin_index(edges, rel)):
            wrong += 1
    assert wrong == 0
    ordinary = slice(dxg.size // 2, None)
    inside = np.abs(yaw_old + dth) < 1e3
    assert decided[ordinary][inside[ordinary]].mean() > (0.99 if limit <= 90 else 0.4)
    assert not decided[~inside].any()  # beyond YAW_MAX: always the readable chain
    assert (~decided[: dxg.size // 2]).sum() > 200  # the closest ones were left to it


# -- the Boltzmann choice --------------------------------------------------------------------
@njit  # not cached: numba's cache would keep a changed kernel function's old code
def _choose_many(z, u, logit):
    out = np.empty(z.size, dtype=np.int64)
    for i in range(z.size):
        out[i] = _choose(z[i], u[i], logit[i])
    return out


def test_the_choice_is_the_readable_boltzmann_draw():
    """``_choose`` equals ``policy.select_action`` on two actions, for ``z`` at, within ulps
    of and far from the uniform's logit, uniforms near 0, ½ and 1, and ``z`` past 700.

    Mutation: ``CHOICE_BAND`` set to 0 fails (``z`` a few ulps from the logit).
    """
    rng = np.random.default_rng(11)
    u = np.concatenate(
        [
            rng.random(150_000),
            [0.0, 5e-324, 1e-300, 1e-7, CHOICE_U, CHOICE_U * (1 + 1e-9), 0.5, 1 - 2**-53],
            0.5 + rng.integers(-40, 41, 2_000) * 2.0**-53,
            1.0 - CHOICE_U * rng.uniform(0.5, 2.0, 2_000),
        ]
    )
    with np.errstate(divide="ignore", over="ignore"):
        exact_logit = np.log((1.0 - u) / u)
    k = u.size
    kind = rng.integers(0, 4, k)
    ulps = rng.integers(-6, 7, k).astype(np.float64)
    z = np.where(
        kind == 0,
        exact_logit + ulps * np.spacing(np.abs(exact_logit) + 1e-300),
        np.where(kind == 1, exact_logit + rng.uniform(-1e-6, 1e-6, k), rng.uniform(-60, 60, k)),
    )
    z[kind == 3] = rng.choice(
        [0.0, -0.0, 699.9999, 700.0, 701.0, -745.0, -800.0], (kind == 3).sum()
    )
    z = np.where(np.isfinite(z), z, 0.0)
    got = _choose_many(z, u, block_logits(u))
    want = [
        select_action([0.0, zi], 1.0, ui) for zi, ui in zip(z.tolist(), u.tolist(), strict=True)
    ]
    assert got.tolist() == want
    assert 0 < got.mean() < 1


def test_block_logits_leave_the_uniforms_near_0_and_1_to_exp():
    u = np.array([0.0, CHOICE_U / 2, 0.25, 0.5, 1.0 - CHOICE_U / 2])
    logit = block_logits(u)
    assert np.isnan(logit[[0, 1, 4]]).all()
    assert logit[2] == math.log(3.0) and logit[3] == 0.0


# -- the fast pose ---------------------------------------------------------------------------
@njit  # not cached: numba's cache would keep a changed kernel function's old code
def _drift_walk(steps, seed_dx, seed_dy, seed_dth):
    """A walk on the fast pose beside the readable one; the worst ratio of drift to bound."""
    x = y = xe = ye = 0.0
    yaw = 0.3
    c, s = math.cos(yaw), math.sin(yaw)
    e_xy = e_cs = 0.0
    worst_xy = worst_cs = 0.0
    for k in range(steps):
        dx, dy, dth = seed_dx[k], seed_dy[k], seed_dth[k]
        ce, se = math.cos(yaw), math.sin(yaw)
        xe, ye = xe + ce * dx - se * dy, ye + se * dx + ce * dy
        x, y, yaw = x + c * dx - s * dy, y + s * dx + c * dy, yaw + dth
        c, s, e_xy, e_cs = _turn(c, s, e_xy, e_cs, x, y, yaw, dx, dy, math.cos(dth), math.sin(dth))
        worst_xy = max(worst_xy, max(abs(x - xe), abs(y - ye)) / e_xy)
        worst_cs = max(worst_cs, max(abs(c - math.cos(yaw)), abs(s - math.sin(yaw))) / e_cs)
    return worst_xy, worst_cs, e_xy


@pytest.mark.parametrize(("turn", "back"), [(0.02, 0.0), (0.3, 0.0), (0.3, math.pi)])
def test_the_fast_pose_stays_inside_its_drift_bounds(turn, back):
    """200,000 steps of a snake-like walk (5 cm steps, turns up to ``turn`` rad, both
    ways; with ``back`` = π each step also turns about, alternately left and right, so
    the head stays near the
    origin and the heading's error, not the position's rounding, drives the drift): the
    fast pose's position and its cosine and sine never leave the bounds the kernel takes
    decisions under, and the bound stays small enough to be used.

    Mutation: ``ROUND_CS`` set to 0 fails (the cosine's drift exceeds its bound).  The
    ``e_cs`` term of ``e_xy`` covers a worst case these walks do not reach (their
    heading errors stay near one ulp): removing it passes here, so it stays on the
    argument in ``kernel._replay``, not on a test.
    """
    rng = np.random.default_rng(5)
    n = 200_000
    dx = rng.uniform(0.0, 0.05, n)
    dy = rng.uniform(-0.01, 0.01, n)
    dth = back * (-1.0) ** np.arange(n) + rng.uniform(-turn, turn, n)  # about and back
    worst_xy, worst_cs, e_xy = _drift_walk(n, dx, dy, dth)
    assert worst_xy <= 1.0 and worst_cs <= 1.0
    assert 0.0 < e_xy < 1e-4


@pytest.mark.parametrize("steps", [0, 1, 7, 400])
def test_the_replay_is_the_readable_tasks_pose(steps):
    """``_replay`` gives the pose ``ReachTask`` reaches with ``poses.compose``, bit for bit,
    and the heading's cosine and sine now and one step before.

    Mutation: ``range(steps - 1)`` in ``_replay`` fails.
    """
    rng = np.random.default_rng(steps)
    table = np.zeros((50, 5))
    table[:, 0] = rng.uniform(0, 0.05, 50)
    table[:, 1] = rng.uniform(-0.01, 0.01, 50)
    table[:, 2] = rng.uniform(-0.3, 0.3, 50)
    path = rng.integers(0, 50, max(steps, 1))
    pose, before = (0.25, -1.5, 0.7), 0.7
    for pair in path[:steps].tolist():
        before = pose[2]
        pose = compose(pose, tuple(table[pair, :3].tolist()))
    got = _replay(path, steps, table, 0.25, -1.5, 0.7)
    want = (*pose, math.cos(pose[2]), math.sin(pose[2]), math.cos(before), math.sin(before))
    assert np.array_equal(np.array(got).view(np.int64), np.array(want).view(np.int64))


def _readable_pair(config, backend_factory, trials):
    runs = []
    for pure in (True, False):
        trainer = Trainer(config, backend=backend_factory(pure))
        trainer.run_trials(trials)
        runs.append(trainer)
    return runs


@pytest.mark.parametrize("edge", [1.0, 1.5, 2.0])
def test_a_goal_on_a_distance_edge_replays_and_ends_the_readable_way(edge):
    """A head that does not move, the goal exactly on a distance edge ahead:
    every trial's first step is in the band, replays its pose, and runs to its end the
    readable way; history and Q-table equal the readable loop's.

    Mutation: ``_replay`` skipping the trial's last pair (``range(steps - 1)``) fails
    (its pose is the start pose, so the wrong step is replayed: a different history).
    """
    config = learner_config(
        **{"task.start": (0.0, 0.0, 0.0), "task.goal": (edge, 0.0), "task.max_steps": 30}
    )
    compiled, readable = _readable_pair(
        config, lambda pure: constant_backend((0.0, 0.0, 0.0), pure=pure), 5
    )
    assert_same_run(compiled, readable)
    assert compiled._loop is not None and compiled._loop.replays == 5


def test_long_trials_leave_the_fast_pose_and_stay_exact():
    """Trials of thousands of steps (a head that creeps straight on, a goal 300 m ahead,
    1° actions and 170° joint limits): the drift bound outgrows the distance band part-way,
    those trials replay their pose and finish the readable way, and the run equals the
    readable loop.
    """
    config = learner_config(
        **{
            "task.start": (0.0, 0.0, 0.0),
            "task.goal": (300.0, 1.0),
            "task.max_steps": 12_000,
            "task.actions_deg": (-1, 1),
            "task.joint_limit_deg": 170,
            "robot.joint_limit_deg": 170.0,
        }
    )
    compiled, readable = _readable_pair(
        config, lambda pure: constant_backend((0.01, 0.0, 0.0), pure=pure), 3
    )
    assert_same_run(compiled, readable)
    assert max(compiled.history.steps) > 5_000
    assert compiled._loop is not None and 0 < compiled._loop.replays <= 3
