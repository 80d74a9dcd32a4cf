"""``TrainConfig``: every parameter of a training run, frozen, validated, TOML-backed.

``training/configs/paper.toml`` names the paper section of each value; the
dataclass defaults are the same values, so ``TrainConfig()`` *is* the paper run.

Why one module of ~420 lines: its section dataclasses (robot, task, encoding,
learning) and the whole config validate against each other in
``TrainConfig.__post_init__`` (a task joint limit against the robot's unit, the
encoding's int64 state index against the action count), and splitting them would
spread one validation across files.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import tomli_w

from snake_bullet.backends import canonical_backend
from snake_bullet.configio import from_mapping, load_toml, to_mapping, with_overrides
from snake_bullet.errors import ConfigError, expected
from snake_bullet.propagation import MAX_STEPS, reachable_pair_count
from snake_bullet.robot.generator import validate_units
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from training.learner.peg_field import check_clear_of_start, check_pegs

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"
#: How the goal and the step cap follow the body length (``task.goal_scaling``).
GOAL_SCALINGS = ("fixed", "body")
#: Most trials of one run, and of any count of trials or episodes (``--trials``,
#: ``--checkpoint-every``, ``--episodes``, ``--aliasing-episodes``,
#: ``--whole-body-trials``): 100 times the paper's 20,000, enough for p = 16 at N = 15
#: (about 1.5 million trials to settle; docs/results.md).  The history keeps a row per
#: trial (about 100 MB here); ``--trials 1000000000`` used to start a run of weeks whose
#: history could not fit in memory.
MAX_TRIALS = 2_000_000
#: Waypoints must lie within ±this (metres) of the origin on both axes: a stated arena,
#: beyond which a typo (``3000`` for ``3.0``) would start a run that cannot succeed.
ARENA_HALF_WIDTH_M = 25.0
#: Most waypoints of one sequence (fixed or random).
MAX_WAYPOINTS = 100


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(expected(name, "a finite number", value))
    return float(value)


def _sequence(name: str, value: object) -> None:
    if not isinstance(value, tuple | list):
        raise ConfigError(expected(name, "a list", value))


def _int(name: str, value: object, minimum: int, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(expected(name, f"an integer >= {minimum}", value))
    if maximum is not None and value > maximum:
        raise ConfigError(expected(name, f"at most {maximum:,}", value))
    return value


@dataclass(frozen=True)
class RobotConfig:
    """The snake: chain length and unit overrides (``None`` keeps ``urdf/unit.urdf``).

    The unit file is read once, when the config is made: :attr:`spec` is the resolved
    :class:`UnitSpec` that everything downstream is handed.
    """

    #: Number of units N (N joints, N+1 links). The paper uses 9.
    units: int = 9
    link_length: float | None = None
    radius: float | None = None
    mass: float | None = None
    joint_limit_deg: float | None = None
    #: Path of the unit URDF; ``None`` is the repository's ``urdf/unit.urdf``.
    unit_urdf: str | None = None

    def __post_init__(self) -> None:
        try:
            validate_units(self.units)
        except ConfigError as exc:  # "units: expected ..." -> "robot.units: expected ..."
            raise ConfigError(f"robot.{exc}") from None
        _ = self.spec  # read and check the unit now: a bad file fails at load, not mid-run

    @cached_property
    def spec(self) -> UnitSpec:
        """The unit file with this config's overrides (parsed once per config)."""
        try:
            return UnitSpec.from_urdf(self.unit_urdf).with_overrides(
                link_length=self.link_length,
                radius=self.radius,
                mass=self.mass,
                joint_limit_deg=self.joint_limit_deg,
            )
        except ConfigError as exc:  # "radius: expected ..." -> "robot.radius: expected ..."
            raise ConfigError(f"robot.{exc}") from None


@dataclass(frozen=True)
class TaskConfig:
    """The task: the paper's goal reaching (§6) by default."""

    #: Which task of :data:`training.learner.task.TASKS` (``train --task``).
    name: str = "reach"
    #: Head start pose (x, y, heading in degrees); 180° points the head to −x.
    start: tuple[float, float, float] = (0.0, 0.0, 180.0)
    #: Initial joint angles (degrees, on the action grid); empty = straight.
    initial_shape: tuple[int, ...] = ()
    goal: tuple[float, float] = (-3.0, 3.0)
    goal_radius: float = 0.5
    #: Head actions Δθ1 (integer degrees).
    actions_deg: tuple[int, ...] = (-5, 5)
    #: Joint limit of the task (degrees): an action that would exceed it is penalised.
    joint_limit_deg: int = 25
    #: The goal direction relative to the head must stay within ±this (degrees).
    direction_limit_deg: float = 90.0
    reward_goal: float = 100.0
    penalty_direction: float = -50.0
    penalty_joint: float = -50.0
    #: Per-trial step cap (not in the paper); a capped trial is a failure without reward.
    max_steps: int = 400
    #: ``"fixed"``: ``goal`` as given, at every N (the paper's task).  ``"body"``: the
    #: goal of ``reference_units`` scaled with the body length, ``(N + 1)`` links: same
    #: bearing, same distance in body lengths, radius and step cap unchanged
    #: (docs/results.md#a-task-family-fair-across-n); ``goal`` is then derived from
    #: ``reference_goal``, which the first load fills in from ``goal``.
    goal_scaling: str = "fixed"
    reference_units: int = 9
    reference_goal: tuple[float, ...] = ()
    # -- the task family; ``None`` keeps them out of the TOML and the digest --
    #: ``waypoints``: a fixed sequence of (x, y) goals, each reached within ``goal_radius``.
    waypoints: tuple[tuple[float, float], ...] | None = None
    #: ``waypoints``: instead, this many random goals drawn from the episode's rng.
    waypoint_count: int | None = None
    #: Random waypoints: each this far (m) from the previous one (default 2.0) ...
    waypoint_spacing_m: float | None = None
    #: ... at a bearing within ±this (degrees) of the previous leg's (default 45).
    waypoint_turn_deg: float | None = None
    #: ``forward``: the direction (dx, dy) to travel along (default: the start heading).
    direction: tuple[float, float] | None = None
    #: ``forward``: reward per metre of head progress along ``direction`` (default 100).
    forward_reward_per_m: float | None = None
    #: ``pegs``: the peg field, ``[[x, y, radius], ...]`` (m); the goal is the paper's.
    pegs: tuple[tuple[float, float, float], ...] | None = None

    def __post_init__(self) -> None:
        if self.goal_scaling not in GOAL_SCALINGS:
            raise ConfigError(
                expected("task.goal_scaling", f"one of {GOAL_SCALINGS}", self.goal_scaling)
            )
        _int("task.reference_units", self.reference_units, 1)
        _sequence("task.reference_goal", self.reference_goal)
        if self.goal_scaling == "fixed" and self.reference_goal:
            raise ConfigError(
                expected(
                    "task.reference_goal",
                    "unset unless task.goal_scaling = 'body'",
                    self.reference_goal,
                )
            )
        if self.reference_goal and len(self.reference_goal) != 2:
            raise ConfigError(expected("task.reference_goal", "(x, y)", self.reference_goal))
        for i, v in enumerate(self.reference_goal):
            _finite(f"task.reference_goal[{i}]", v)
        for name in ("start", "goal", "actions_deg", "initial_shape"):
            _sequence(f"task.{name}", getattr(self, name))
        if len(self.start) != 3:
            raise ConfigError(expected("task.start", "(x, y, heading_deg)", self.start))
        for i, v in enumerate(self.start):
            _finite(f"task.start[{i}]", v)
        if len(self.goal) != 2:
            raise ConfigError(expected("task.goal", "(x, y)", self.goal))
        for i, v in enumerate(self.goal):
            _finite(f"task.goal[{i}]", v)
        if _finite("task.goal_radius", self.goal_radius) <= 0:
            raise ConfigError(expected("task.goal_radius", "> 0", self.goal_radius))
        if len(self.actions_deg) < 2 or any(
            isinstance(a, bool) or not isinstance(a, int) or a == 0 for a in self.actions_deg
        ):
            raise ConfigError(
                expected("task.actions_deg", "two or more non-zero integers", self.actions_deg)
            )
        if len(set(self.actions_deg)) != len(self.actions_deg):
            raise ConfigError(expected("task.actions_deg", "distinct values", self.actions_deg))
        _int("task.joint_limit_deg", self.joint_limit_deg, 1)
        if self.joint_limit_deg >= 180:
            raise ConfigError(expected("task.joint_limit_deg", "< 180", self.joint_limit_deg))
        for a in self.initial_shape:
            _int("task.initial_shape", abs(a) if isinstance(a, int) else a, 0)
            if abs(a) > self.joint_limit_deg:
                raise ConfigError(
                    expected(
                        "task.initial_shape",
                        f"angles within ±{self.joint_limit_deg}°",
                        self.initial_shape,
                    )
                )
        limit = _finite("task.direction_limit_deg", self.direction_limit_deg)
        if not 0 < limit <= 180:
            raise ConfigError(expected("task.direction_limit_deg", "in (0, 180]", limit))
        for name in ("reward_goal", "penalty_direction", "penalty_joint"):
            _finite(f"task.{name}", getattr(self, name))
        _int("task.max_steps", self.max_steps, 1, MAX_STEPS)
        self._check_family()

    def _check_family(self) -> None:
        """The keys of the waypoints and forward tasks: set only for their task, each
        checked (empty, NaN, beyond the arena, zero length) before any physics."""
        own = {
            "waypoints": ("waypoints", "waypoint_count", "waypoint_spacing_m", "waypoint_turn_deg"),
            "forward": ("direction", "forward_reward_per_m"),
            "pegs": ("pegs",),
        }
        for task, keys in own.items():
            for key in keys:
                if getattr(self, key) is not None and self.name != task:
                    raise ConfigError(
                        expected(f"task.{key}", f"unset unless task.name = {task!r}", self.name)
                    )
        if self.name == "waypoints":
            self._check_waypoints()
        if self.name == "pegs":
            if self.pegs is None:
                raise ConfigError("task.pegs: set the peg field when task.name = 'pegs'")
            object.__setattr__(self, "pegs", check_pegs(self.pegs, ARENA_HALF_WIDTH_M))
        if self.direction is not None:
            _sequence("task.direction", self.direction)
            if len(self.direction) != 2:
                raise ConfigError(expected("task.direction", "(dx, dy)", self.direction))
            dx, dy = (_finite(f"task.direction[{i}]", v) for i, v in enumerate(self.direction))
            if math.hypot(dx, dy) == 0.0:
                raise ConfigError(expected("task.direction", "a non-zero length", self.direction))
            object.__setattr__(self, "direction", (dx, dy))
        if self.forward_reward_per_m is not None:
            _finite("task.forward_reward_per_m", self.forward_reward_per_m)

    def _check_waypoints(self) -> None:
        fixed, count = self.waypoints, self.waypoint_count
        if (fixed is None) == (count is None):
            raise ConfigError(
                "task.waypoints: set exactly one of task.waypoints (a fixed sequence) and "
                "task.waypoint_count (random ones) when task.name = 'waypoints'"
            )
        bound = ARENA_HALF_WIDTH_M
        if fixed is not None:
            _sequence("task.waypoints", fixed)
            if not 1 <= len(fixed) <= MAX_WAYPOINTS:
                raise ConfigError(
                    expected("task.waypoints", f"1 to {MAX_WAYPOINTS} (x, y) points", list(fixed))
                )
            points = []
            for i, point in enumerate(fixed):
                if not isinstance(point, tuple | list) or len(point) != 2:
                    raise ConfigError(expected(f"task.waypoints[{i}]", "(x, y)", point))
                x, y = (_finite(f"task.waypoints[{i}]", v) for v in point)
                if max(abs(x), abs(y)) > bound:
                    raise ConfigError(
                        expected(f"task.waypoints[{i}]", f"within the arena ±{bound:g} m", point)
                    )
                points.append((x, y))
            x0, y0, _ = self.start
            if math.hypot(points[0][0] - x0, points[0][1] - y0) <= self.goal_radius:
                raise ConfigError(
                    expected(
                        "task.waypoints[0]",
                        f"farther than goal_radius = {self.goal_radius} m from the start",
                        fixed[0],
                    )
                )
            object.__setattr__(self, "waypoints", tuple(points))
            return
        _int("task.waypoint_count", count, 1, MAX_WAYPOINTS)
        spacing = self.waypoint_spacing_m
        if spacing is not None and not _finite("task.waypoint_spacing_m", spacing) > 0:
            raise ConfigError(expected("task.waypoint_spacing_m", "> 0", spacing))
        turn = self.waypoint_turn_deg
        if turn is not None and not 0 <= _finite("task.waypoint_turn_deg", turn) <= 180:
            raise ConfigError(expected("task.waypoint_turn_deg", "in [0, 180]", turn))
        reach = math.hypot(*self.start[:2]) + count * self.spacing_m  # type: ignore[operator]
        if reach > bound:
            raise ConfigError(
                expected(
                    "task.waypoint_count",
                    f"count × spacing within the arena ±{bound:g} m",
                    f"{count} × {self.spacing_m:g} m",
                )
            )

    @property
    def spacing_m(self) -> float:
        """Random waypoints' spacing (``waypoint_spacing_m``, default 2.0 m)."""
        return 2.0 if self.waypoint_spacing_m is None else float(self.waypoint_spacing_m)

    @property
    def turn_deg(self) -> float:
        """Random waypoints' largest bearing change (``waypoint_turn_deg``, default 45°)."""
        return 45.0 if self.waypoint_turn_deg is None else float(self.waypoint_turn_deg)

    @property
    def start_pose(self) -> tuple[float, float, float]:
        x, y, heading = self.start
        return float(x), float(y), math.radians(heading)

    def shape(self, units: int) -> tuple[int, ...]:
        if not self.initial_shape:
            return (0,) * units
        if len(self.initial_shape) != units:
            raise ConfigError(
                expected("task.initial_shape", f"{units} angles", len(self.initial_shape))
            )
        return tuple(self.initial_shape)


def body_scale(units: int, reference_units: int) -> float:
    """Body length at ``units`` over that at ``reference_units``: ``(N + 1)`` links each."""
    return (units + 1) / (reference_units + 1)


def _scaled_task(task: TaskConfig, units: int) -> TaskConfig:
    """The body-scaled goal at ``units``: the reference goal's offset from the start times
    :func:`body_scale` (same bearing, same body lengths); radius and cap unchanged."""
    reference_goal = task.reference_goal or task.goal
    scale = body_scale(units, task.reference_units)
    x, y, _ = task.start
    gx, gy = reference_goal
    goal = (round(x + (gx - x) * scale, 9), round(y + (gy - y) * scale, 9))
    return dataclasses.replace(
        task,
        goal=goal,
        reference_goal=tuple(reference_goal),
    )


def _uniform(lo: float, hi: float, step: float) -> tuple[float, ...]:
    return tuple(round(lo + i * step, 9) for i in range(round((hi - lo) / step) + 1))


@dataclass(frozen=True)
class EncodingConfig:
    """The paper's head-only state: bins and the action memory p.

    Each axis has ``edges`` (increasing) and a region count that must equal
    ``len(edges) - 1`` bins plus one "else" region.  Edge convention: bins are
    ``[e_i, e_{i+1})`` except the last, which is closed ``[e_{k-1}, e_k]``
    (numpy.histogram's); values outside go to "else".
    """

    distance_edges: tuple[float, ...] = _uniform(0.0, 2.5, 0.5)
    distance_regions: int = 6
    direction_edges: tuple[float, ...] = _uniform(-90.0, 90.0, 20.0)
    direction_regions: int = 10
    angle_edges: tuple[float, ...] = _uniform(-25.0, 25.0, 10.0)
    angle_regions: int = 6
    #: Number of past head actions in the state (the paper's p = 8).
    past: int = 8

    def __post_init__(self) -> None:
        for axis in ("distance", "direction", "angle"):
            edges = getattr(self, f"{axis}_edges")
            regions = getattr(self, f"{axis}_regions")
            _sequence(f"encoding.{axis}_edges", edges)
            if len(edges) < 2 or any(
                not math.isfinite(_finite(f"encoding.{axis}_edges", e)) for e in edges
            ):
                raise ConfigError(expected(f"encoding.{axis}_edges", "at least two numbers", edges))
            if any(b <= a for a, b in itertools.pairwise(edges)):
                raise ConfigError(
                    expected(f"encoding.{axis}_edges", "strictly increasing edges", edges)
                )
            _int(f"encoding.{axis}_regions", regions, 2)
            if regions != len(edges):
                raise ConfigError(
                    expected(
                        f"encoding.{axis}_regions",
                        f"len({axis}_edges) - 1 bins + 1 else = {len(edges)}",
                        regions,
                    )
                )
        _int("encoding.past", self.past, 0)


@dataclass(frozen=True)
class LearningConfig:
    """Q-learning eq. (1) with Boltzmann selection eq. (12)."""

    trials: int = 20000
    alpha: float = 0.5
    gamma: float = 0.9
    temperature: float = 1.0
    seed: int = 0
    #: Dense Q-tables up to this size; above it a sparse table of visited states.
    qtable_budget_mb: float = 256.0
    checkpoint_every: int = 500

    def __post_init__(self) -> None:
        _int("learning.trials", self.trials, 1, MAX_TRIALS)
        _int("learning.seed", self.seed, 0)
        _int("learning.checkpoint_every", self.checkpoint_every, 1, MAX_TRIALS)
        if not 0 < _finite("learning.alpha", self.alpha) <= 1:
            raise ConfigError(expected("learning.alpha", "in (0, 1]", self.alpha))
        if not 0 <= _finite("learning.gamma", self.gamma) < 1:
            raise ConfigError(expected("learning.gamma", "in [0, 1)", self.gamma))
        if _finite("learning.temperature", self.temperature) <= 0:
            raise ConfigError(expected("learning.temperature", "> 0", self.temperature))
        if _finite("learning.qtable_budget_mb", self.qtable_budget_mb) <= 0:
            raise ConfigError(expected("learning.qtable_budget_mb", "> 0", self.qtable_budget_mb))


def _approx(n: int) -> str:
    """``n`` to three digits, also past the float range."""
    return f"{n:.3g}" if n < 1e300 else f"about 1e{math.log10(n):.0f}"


#: No ``encoding.past`` beyond this fits an int64 Q-table index (2 actions: 2^(p+1) - 1
#: histories alone); :meth:`TrainConfig._check_state_index` gives the exact bound.
_MAX_PAST = 62


@dataclass(frozen=True)
class TrainConfig:
    robot: RobotConfig = field(default_factory=RobotConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    encoding: EncodingConfig = field(default_factory=EncodingConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    #: ``cached`` (exact primitive memo, the default where valid) or ``continuous``
    #: physics on the engine (``full`` is its older alias, stored as ``continuous``).
    backend: str = "cached"

    def __post_init__(self) -> None:
        from training.learner.task import TASKS  # the task table imports this module

        if self.task.name not in TASKS:
            raise ConfigError(expected("task.name", f"one of {', '.join(TASKS)}", self.task.name))
        object.__setattr__(self, "backend", canonical_backend(self.backend))
        _ = self.body  # the one Body of this config, validated here (engine limits too)
        _ = self.start_shape  # validates the initial shape length
        self._check_joint_limit()
        self._check_state_index()
        pegs = self.task.pegs
        if pegs:
            check_clear_of_start(pegs, self.robot.spec, self.task.start_pose, self.start_shape)
        if self.task.goal_scaling == "body":
            object.__setattr__(self, "task", _scaled_task(self.task, self.robot.units))
        self._check_goal()

    @cached_property
    def body(self) -> Body:
        """The simulated body: the unit read once, N and the physics, validated once."""
        return Body(self.robot.spec, self.robot.units, self.physics)

    @cached_property
    def start_shape(self) -> tuple[int, ...]:
        """The joint angles a trial starts from (the propagation graph's root), once."""
        return self.task.shape(self.robot.units)

    @cached_property
    def reachable_pairs(self) -> int | None:
        """The (shape, target) pairs reachable from the start (``None``: not counted in
        closed form), once per config: the prefill decision, the fill bound and the
        on-demand estimate all read it."""
        task = self.task
        return reachable_pair_count(self.start_shape, task.actions_deg, task.joint_limit_deg)

    def _check_joint_limit(self) -> None:
        """The task may not command a joint past what the robot's joint can do."""
        robot_limit = self.robot.spec.joint_limit_deg
        if self.task.joint_limit_deg > robot_limit:
            raise ConfigError(
                expected(
                    "task.joint_limit_deg",
                    f"<= the robot's joint limit {robot_limit:g}° (robot.joint_limit_deg, "
                    "or the unit URDF's <limit>)",
                    self.task.joint_limit_deg,
                )
            )

    def _check_state_index(self) -> None:
        """Q-table indices ``state * actions + action`` are int64 (numpy, the kernel)."""
        enc, actions = self.encoding, len(self.task.actions_deg)

        def entries(past: int) -> int:
            histories = (actions ** (past + 1) - 1) // (actions - 1)
            bins = enc.distance_regions * enc.direction_regions * enc.angle_regions
            return bins * histories * actions

        # Two or more actions double the histories per p, so past 62 never fits: the search
        # stops there, and the count is not computed past 1000 (``past = 10**9`` is a
        # power of a billion digits, minutes to compute).
        if enc.past > _MAX_PAST or entries(enc.past) > 2**63:
            largest = max(p for p in range(min(enc.past, _MAX_PAST + 1)) if entries(p) <= 2**63)
            size = _approx(entries(enc.past)) if enc.past <= 1000 else "over 2^1000"
            raise ConfigError(
                expected(
                    "encoding.past",
                    f"at most {largest} here (the Q-table index must fit int64: {size} entries)",
                    enc.past,
                )
            )

    def _check_goal(self) -> None:
        x, y, _ = self.task.start_pose
        gx, gy = self.task.goal
        distance = math.hypot(gx - x, gy - y)
        if distance <= self.task.goal_radius:
            raise ConfigError(
                expected(
                    "task.goal",
                    f"farther than goal_radius = {self.task.goal_radius} m from the start",
                    f"{self.task.goal} at {distance:.3g} m",
                )
            )
        # No gait can beat no-slip following: about one link length per step.
        link = self.robot.spec.link_length
        reach = self.task.max_steps * link
        if distance - self.task.goal_radius > reach:
            raise ConfigError(
                expected(
                    "task.goal",
                    f"reachable within max_steps = {self.task.max_steps} steps "
                    f"(at most {reach:.3g} m at one link length per step)",
                    f"{self.task.goal} at {distance:.3g} m",
                )
            )

    # -- persistence -------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return to_mapping(self)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def digest(self, *, exclude_trials: bool = False) -> str:
        data = self.to_dict()
        if exclude_trials:
            data["learning"].pop("trials", None)
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]

    def replace(self, **dotted: Any) -> TrainConfig:
        """Copy with dotted overrides, e.g. ``replace(**{"robot.units": 5})``.

        Under ``task.goal_scaling = "body"`` the goal is derived, so overriding
        ``task.goal`` is refused: set ``task.reference_goal``, or call :meth:`fixed_task`
        first to freeze it at this N.
        """
        if (
            self.task.goal_scaling == "body"
            and dotted.get("task.goal") is not None
            and dotted.get("task.goal_scaling", "body") == "body"
        ):
            raise ConfigError(
                "task.goal: derived under task.goal_scaling = 'body'; set "
                "task.reference_goal instead"
            )
        return with_overrides(self, dotted)

    def fixed_task(self) -> TrainConfig:
        """The same run with this N's goal written out (``goal_scaling="fixed"``)."""
        if self.task.goal_scaling == "fixed":
            return self
        task = dataclasses.replace(self.task, goal_scaling="fixed", reference_goal=())
        return dataclasses.replace(self, task=task)


def task_config_file(name: str) -> Path:
    """The config file of task ``name`` (``train --task``): its defaults."""
    return CONFIG_DIR / ("paper.toml" if name == "reach" else f"{name}.toml")


def load_config(path: str | os.PathLike[str] | None = None, **overrides: Any) -> TrainConfig:
    """Load a TOML config (``None`` → the paper's defaults) and apply dotted overrides."""
    data = load_toml(path) if path is not None else {}
    config = from_mapping(TrainConfig, data)
    return config.replace(**overrides) if overrides else config


def diff_configs(a: TrainConfig, b: TrainConfig) -> list[str]:
    """Dotted keys whose values differ (for refusing a mismatched ``--resume``)."""

    def flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            key = f"{prefix}{k}"
            out.update(flat(v, key + ".") if isinstance(v, dict) else {key: v})
        return out

    fa, fb = flat(a.to_dict()), flat(b.to_dict())
    return sorted(k for k in fa.keys() | fb.keys() if fa.get(k) != fb.get(k))
