"""Bad input is refused at the boundary, nothing is written, corruption is detected.

- The CLI table (``tests/bad_input_cases.py``, the one ``benchmarks/bad_inputs.py``
  times and ``docs/reliability.md`` prints): each command exits 2 with exactly one line
  on stderr, no traceback, and leaves its folder byte for byte as it was (no ``--out``
  directory, no cache).
- The Python API: the same inputs raise a :class:`SnakeBulletError` subclass whose
  message names the key, what was expected and what was given.
- Corruption: truncated or bit-flipped checkpoints, Q-tables and primitive caches
  are detected (``CorruptFileError``); a corrupted checkpoint is refused and left
  as it is; a corrupted cache is reported and rebuilt to the same content.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import bad_input_cases as BAD  # tests/bad_input_cases.py: the table, as data
import numpy as np
import pytest

from snake_bullet.backends import make_backend
from snake_bullet.cache.memo import FORMAT, VERSION, PrimitiveCache
from snake_bullet.configio import from_mapping
from snake_bullet.errors import (
    CacheError,
    ConfigError,
    CorruptFileError,
    RunDirError,
    SnakeBulletError,
    URDFError,
)
from snake_bullet.propagation import parse_action_string
from snake_bullet.robot.generator import load_spec, urdf_text
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.rollout import plan_targets
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.storage import read_checked_arrays
from training import run as run_module
from training.cli import main
from training.envs.reach import ReachEnv
from training.learner.config import (
    EncodingConfig,
    LearningConfig,
    RobotConfig,
    TaskConfig,
    TrainConfig,
    load_config,
)
from training.learner.qtable import QTable
from training.learner.trainer import Trainer
from training.run import (
    CHECKPOINT_KIND,
    CHECKPOINT_VERSION,
    Interrupted,
    Run,
    train,
)
from training.study.markov.check import markov_check

RUN, CACHE = BAD.RUN, BAD.CACHE
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def prepared(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tiny run (``run/``) and its filled primitive cache (``cache/``)."""
    return BAD.prepare_run(tmp_path_factory.mktemp("prepared"))


class _Hung(BaseException):
    """Raised by the alarm of :func:`_alarm` (a BaseException: no handler may swallow it)."""


#: A refusal must come within ROW_LIMIT_S in-process; a call still running after
#: ROW_ALARM_S is stopped and fails, so an unbounded size is a failure and not a hang.
ROW_LIMIT_S, ROW_ALARM_S = 5.0, 30.0


@contextlib.contextmanager
def _alarm(what: str, seconds: float = ROW_ALARM_S) -> Iterator[None]:
    def hung(signum: int, frame: Any) -> None:
        raise _Hung(f"{what} still running after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _copy_run(prepared: Path, tmp_path: Path) -> tuple[Path, Path]:
    shutil.copytree(prepared / RUN, tmp_path / RUN)
    shutil.copytree(prepared / CACHE, tmp_path / CACHE)
    return tmp_path / RUN, tmp_path / CACHE


def _tiny(**edits: Any) -> TrainConfig:
    return from_mapping(TrainConfig, _toml_data(**edits))


def _toml_data(**edits: Any) -> dict[str, Any]:
    import tomllib

    return tomllib.loads(BAD.tiny_toml(**edits))


# -- 1. the CLI table ----------------------------------------------------------------------
@pytest.mark.parametrize("case", BAD.CASES, ids=[c.name for c in BAD.CASES])
def test_cli_refuses_bad_input_in_one_line_and_writes_nothing(
    case, tmp_path: Path, prepared: Path, capsys: pytest.CaptureFixture[str], monkeypatch
):
    """Each row: exit 2, one line naming ``case.expect``, nothing written, within
    ``ROW_LIMIT_S`` (an alarm stops a row that would run on).

    The size rows (``HUGE`` = 10^9, and ``full-units-1000``) each guard their bound.
    Mutation: ``unit_count`` returning ``positive_int(text)`` (training/cli/_types.py)
    fails every ``--units`` 10^9 row (the config's bound answers instead, naming
    ``robot.units``); ``trial_count`` likewise fails ``--trials``, ``--checkpoint-every``,
    ``--episodes``, ``--aliasing-episodes`` and ``--whole-body-trials``; ``shard_size`` and
    ``seed_count`` fail their rows; sweep ``--jobs`` back to ``positive_int`` fails
    ``sweep-jobs-huge`` and ``sweep-jobs-huge-ray`` (a local Ray of 10^9 CPUs, stopped by
    the alarm); dropping the ``enc.past > _MAX_PAST`` short cut in
    ``TrainConfig._check_state_index`` fails ``past-huge`` and its config and sweep rows
    (a billion-bit power each, past ``ROW_LIMIT_S``); dropping the ``max(units) >
    MAX_UNITS`` check of ``plan_cells`` fails ``sweep-units-huge``; dropping
    ``check_ray_address`` from ``training/cli/cache.py`` and ``ray_fill`` fails
    ``cache-fill-ray-down`` (``ray.init`` retries 127.0.0.1:1 until the alarm).
    """
    BAD.set_up(case, tmp_path, prepared if case.needs_run else None)
    before = BAD.snapshot(tmp_path)
    monkeypatch.chdir(tmp_path)
    start = time.perf_counter()
    try:
        with _alarm(f"row {case.name!r}"):
            code = main(list(case.argv))
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    wall = time.perf_counter() - start
    out, err = capsys.readouterr()
    assert wall < ROW_LIMIT_S, f"{case.name}: {wall:.1f} s"
    assert code == 2, err
    assert out == ""
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and err.count("\n") == 1, err
    verb = f" {case.argv[1]}" if case.argv[0] == "cache" and "argument" in err else ""
    assert lines[0].startswith(f"snake-bullet {case.argv[0]}{verb}: error: "), err
    assert case.expect in err, err
    assert BAD.snapshot(tmp_path) == before, "a refused command changed its folder"
    if "--out" in case.argv:
        target = case.argv[case.argv.index("--out") + 1]
        assert os.path.exists(tmp_path / target) == (target in before)  # no OSError if too long
    assert not (tmp_path / CACHE).exists() or case.needs_run


def test_the_table_covers_every_kind_of_bad_input():
    names = {c.name for c in BAD.CASES}
    for required in (
        "units-0", "units-neg", "units-word", "units-float", "past-neg", "trials-0",
        "seed-neg", "goal-nan", "goal-inf", "goal-at-start", "goal-unreachable", "link-0",
        "radius-0", "radius-half", "mass-0", "limit-0", "limit-180", "gen-link", "gen-radius",
        "gen-mass", "gen-limit-0", "gen-limit-180", "edges-not-increasing", "regions-disagree",
        "friction-unknown", "backend-unknown", "key-typo", "config-missing", "config-not-toml",
        "actions-char", "unit-missing-config", "unit-malformed-config", "unit-no-joint-config",
        "unit-two-joints-config", "gen-unit-malformed", "gen-unit-no-joint",
        "gen-unit-two-joints", "run-exists", "resume-no-checkpoint", "resume-config-differs",
        "resume-truncated", "resume-bitflip", "evaluate-qtable-bitflip", "out-is-file",
        "cache-dir-file",
    ):  # fmt: skip
        assert required in names


# -- 2. the Python API ---------------------------------------------------------------------
def _unit_file(tmp: Path, variant: str) -> Path:
    path = tmp / f"{variant.replace(' ', '-')}.urdf"
    path.write_text(BAD.UNIT_VARIANTS[variant](BAD._unit_text()), encoding="utf-8")
    return path


def _write(tmp: Path, text: str) -> Path:
    path = tmp / "config.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _goal_far() -> TrainConfig:
    return TrainConfig(task=TaskConfig(goal=(-30.0, 30.0), max_steps=20))


#: (id, call(tmp) raising, exception class, fragments the message must contain).
API: list[tuple[str, Callable[[Path], Any], type[SnakeBulletError], tuple[str, ...]]] = [
    ("units-0", lambda t: RobotConfig(units=0), ConfigError, ("robot.units", ">= 1", "got 0")),
    ("units-neg", lambda t: RobotConfig(units=-3), ConfigError, ("robot.units", "got -3")),
    ("units-word", lambda t: RobotConfig(units="abc"), ConfigError, ("robot.units", "'abc'")),
    ("units-float", lambda t: RobotConfig(units=2.5), ConfigError, ("robot.units", "got 2.5")),
    ("urdf-units-0", lambda t: urdf_text(UnitSpec(), 0), ConfigError, ("units", "got 0")),
    ("past-neg", lambda t: EncodingConfig(past=-1), ConfigError, ("encoding.past", "got -1")),
    ("trials-0", lambda t: LearningConfig(trials=0), ConfigError, ("learning.trials", "got 0")),
    ("seed-neg", lambda t: LearningConfig(seed=-1), ConfigError, ("learning.seed", "got -1")),
    ("goal-nan", lambda t: TaskConfig(goal=(math.nan, 1.0)), ConfigError,
     ("task.goal[0]", "finite", "got nan")),
    ("goal-inf", lambda t: TaskConfig(goal=(1.0, math.inf)), ConfigError,
     ("task.goal[1]", "finite", "got inf")),
    ("goal-nan-file", lambda t: load_config(_write(t, "[task]\ngoal = [nan, 3.0]\n")),
     ConfigError, ("task.goal[0]", "got nan")),
    ("goal-inf-file", lambda t: load_config(_write(t, "[task]\ngoal = [-3.0, inf]\n")),
     ConfigError, ("task.goal[1]", "got inf")),
    ("goal-at-start", lambda t: TrainConfig(task=TaskConfig(goal=(0.2, 0.1))), ConfigError,
     ("task.goal", "goal_radius = 0.5", "0.224 m")),
    ("goal-unreachable", lambda t: _goal_far(), ConfigError,
     ("task.goal", "max_steps = 20", "42.4 m")),
    ("link-0", lambda t: UnitSpec(link_length=0.0), ConfigError,
     ("link_length", "> 0", "got 0.0")),
    ("radius-neg", lambda t: UnitSpec(radius=-0.01), ConfigError, ("radius", "got -0.01")),
    ("radius-half", lambda t: UnitSpec(radius=0.1), ConfigError,
     ("radius", "link_length/2 = 0.1", "got 0.1")),
    ("mass-0", lambda t: UnitSpec(mass=0.0), ConfigError, ("mass", "got 0.0")),
    ("limit-0", lambda t: UnitSpec(joint_limit_deg=0.0), ConfigError,
     ("joint_limit_deg", "got 0.0")),
    ("limit-180", lambda t: UnitSpec(joint_limit_deg=180.0), ConfigError,
     ("joint_limit_deg", "(0, 180)", "got 180.0")),
    ("load-spec-mass", lambda t: load_spec(mass=-1.0), ConfigError, ("mass", "got -1.0")),
    ("robot-link", lambda t: RobotConfig(link_length=-0.2), ConfigError,
     ("robot.link_length", "got -0.2")),
    ("robot-radius", lambda t: RobotConfig(radius=0.1), ConfigError,
     ("robot.radius", "link_length/2", "got 0.1")),
    ("robot-mass", lambda t: RobotConfig(mass=0.0), ConfigError, ("robot.mass", "got 0.0")),
    ("robot-limit", lambda t: RobotConfig(joint_limit_deg=180.0), ConfigError,
     ("robot.joint_limit_deg", "got 180.0")),
    ("task-limit", lambda t: TaskConfig(joint_limit_deg=180), ConfigError,
     ("task.joint_limit_deg", "< 180", "got 180")),
    ("edges", lambda t: EncodingConfig(distance_edges=(0.0, 1.0, 0.5, 1.5, 2.0, 2.5)),
     ConfigError, ("encoding.distance_edges", "strictly increasing", "0.5")),
    ("regions", lambda t: EncodingConfig(distance_regions=5), ConfigError,
     ("encoding.distance_regions", "= 6", "got 5")),
    ("friction", lambda t: PhysicsConfig(friction="ice"), ConfigError,
     ("friction", "'coulomb'", "got 'ice'")),
    ("friction-file", lambda t: load_config(_write(t, '[physics]\nfriction = "ice"\n')),
     ConfigError, ("friction", "got 'ice'")),
    ("backend", lambda t: TrainConfig(backend="gpu"), ConfigError,
     ("backend", "'cached'", "got 'gpu'")),
    ("backend-file", lambda t: load_config(_write(t, 'backend = "gpu"\n')), ConfigError,
     ("backend", "got 'gpu'")),
    ("backend-factory", lambda t: make_backend("gpu", Body(units=2), None, (0.0, 0.0, 0.0)),
     ConfigError, ("backend", "got 'gpu'")),
    ("cache-native",
     lambda t: PrimitiveCache(Body(units=2, physics=PhysicsConfig(friction="native")), t),
     CacheError, ("expected friction 'coulomb'", "got 'native'")),
    ("key-typo", lambda t: load_config(_write(t, "[learning]\ntrails = 5\n")), ConfigError,
     ("'learning.trails'", "did you mean 'trials'")),
    ("key-typo-mapping", lambda t: from_mapping(TrainConfig, {"robt": {}}), ConfigError,
     ("'robt'", "did you mean 'robot'")),
    ("config-missing", lambda t: load_config(t / "none.toml"), ConfigError,
     ("none.toml", "does not exist")),
    ("config-not-toml", lambda t: load_config(_write(t, "[robot\n")), ConfigError,
     ("config.toml", "not valid TOML")),
    ("config-type", lambda t: load_config(_write(t, '[task]\ngoal = 5\n')), ConfigError,
     ("task.goal", "a list", "got 5")),
    ("actions", lambda t: parse_action_string("+x-"), ConfigError,
     ("action string", "'+' and '-'", "got 'x'")),
    ("actions-long", lambda t: parse_action_string("+-" * 50_001), ConfigError,
     ("action string", "at most 100,000 actions", "got 100002")),
    ("units-huge", lambda t: RobotConfig(units=10**9), ConfigError,
     ("robot.units", "at most 1000", "got 1000000000")),
    ("urdf-units-huge", lambda t: urdf_text(UnitSpec(), 10**9), ConfigError,
     ("units", "at most 1000")),
    ("past-huge", lambda t: TrainConfig(encoding=EncodingConfig(past=10**9)), ConfigError,
     ("encoding.past", "at most 52 here", "must fit int64", "got 1000000000")),
    ("trials-huge", lambda t: LearningConfig(trials=10**9), ConfigError,
     ("learning.trials", "at most 2,000,000", "got 1000000000")),
    ("checkpoint-huge", lambda t: LearningConfig(checkpoint_every=10**9), ConfigError,
     ("learning.checkpoint_every", "at most 2,000,000")),
    ("max-steps-huge", lambda t: TaskConfig(max_steps=10**9), ConfigError,
     ("task.max_steps", "at most 100,000", "got 1000000000")),
    ("markov-past-100", lambda t: markov_check(3, 100), ConfigError,
     ("max(P, N - 1) <= 64", "got 100")),
    ("env-units-huge", lambda t: ReachEnv(units=10**9), ConfigError,
     ("robot.units", "at most 1000")),
    ("env-steps-huge", lambda t: ReachEnv(units=2, max_episode_steps=10**9), ConfigError,
     ("max_episode_steps", "at most 100,000")),
    ("env-width-huge", lambda t: ReachEnv(units=2, width=10**9), ConfigError,
     ("render width", "at most 4096 pixels", "got 1000000000")),
    ("env-height-huge", lambda t: ReachEnv(units=2, height=10**9), ConfigError,
     ("render height", "at most 4096 pixels")),
    ("actions-plan", lambda t: plan_targets(3, "+−"), ConfigError,
     ("action string", "got '−'")),
    ("unit-missing", lambda t: UnitSpec.from_urdf(t / "none.urdf"), URDFError,
     ("none.urdf", "does not exist")),
    ("unit-malformed", lambda t: UnitSpec.from_urdf(_unit_file(t, "malformed")), URDFError,
     ("malformed.urdf", "not valid XML")),
    ("unit-no-joint", lambda t: UnitSpec.from_urdf(_unit_file(t, "no joint")), URDFError,
     ("no-joint.urdf", "expected exactly 1 joint, got 0")),
    ("unit-two-joints", lambda t: UnitSpec.from_urdf(_unit_file(t, "two joints")), URDFError,
     ("two-joints.urdf", "expected exactly 1 joint, got 2")),
    ("unit-via-config", lambda t: RobotConfig(unit_urdf=str(_unit_file(t, "two joints"))),
     URDFError, ("two-joints.urdf", "got 2")),
]  # fmt: skip


@pytest.mark.parametrize(("call", "error", "fragments"), [a[1:] for a in API],
                         ids=[a[0] for a in API])  # fmt: skip
def test_api_raises_the_package_error_naming_expected_and_actual(
    call, error, fragments, tmp_path: Path
):
    """The size rows (``*-huge``, ``actions-long``, ``markov-past-100``) each guard a bound.

    Mutation: removing ``units > MAX_UNITS`` from ``validate_units``
    (snake_bullet/robot/generator.py) fails ``units-huge``, ``urdf-units-huge`` and
    ``env-units-huge``; the maxima of ``learning.trials``, ``learning.checkpoint_every``
    and ``task.max_steps`` (``_int(..., MAX_*)`` in training/learner/config.py) fail
    their rows; the length check of ``parse_action_string`` fails ``actions-long``; the
    test of ``check_memory`` (training/study/markov/check.py) fails ``markov-past-100``; the
    env's ``MAX_STEPS`` and ``check_frame_size`` calls, or the ``MAX_FRAME_SIDE`` test of
    ``check_frame_size``, fail ``env-steps-huge``, ``env-width-huge`` and
    ``env-height-huge``.
    """
    with pytest.raises(error) as info, _alarm("the call"):
        call(tmp_path)
    message = str(info.value)
    assert isinstance(info.value, SnakeBulletError)
    assert "expected" in message or "did you mean" in message or "not" in message, message
    for fragment in fragments:
        assert fragment in message, message


def test_a_pybullet_body_the_physics_cannot_step_is_refused_before_its_urdf(
    tmp_path: Path, monkeypatch
):
    """``train --units 1000`` on PyBullet: 19,840 solver iterations per substep, over the
    1,000 that bound a step, refused when the config's :class:`Body` is made (the PyBullet
    record's ``check_body``), on either backend, before any URDF is generated (about 3.5 s
    at N = 1000) or anything is written.

    Mutation: dropping ``check_body`` from the PyBullet engine record fails this (the
    world then builds the URDF before it refuses).
    """

    def no_urdf(*args: Any, **kwargs: Any) -> str:
        raise AssertionError("generated the URDF before refusing")

    monkeypatch.setattr("snake_bullet.sim.bullet_world.urdf_text", no_urdf)
    monkeypatch.setattr("snake_bullet.cache.memo.urdf_text", no_urdf)
    for backend in ("continuous", "cached"):
        with pytest.raises(ConfigError, match="1000 units needs 19840 solver iterations"):
            _tiny(**{"robot.units": 1000, "backend": backend})
    with pytest.raises(ConfigError, match="1000 units needs 19840 solver iterations"):
        Body(units=1000)
    assert Body(units=1000, physics=PhysicsConfig(engine="reduced")).units == 1000
    assert sorted(tmp_path.iterdir()) == []


def test_api_train_refuses_run_directories_and_changes_nothing(prepared: Path, tmp_path: Path):
    run_dir, cache = _copy_run(prepared, tmp_path)
    before = BAD.snapshot(tmp_path)
    tiny = _tiny()
    with pytest.raises(RunDirError, match=r"already exists.*--resume"):
        train(tiny, run_dir, cache_dir=str(cache), jobs=1)
    with pytest.raises(RunDirError, match=r"has no checkpoint\.sbc"):
        train(tiny, tmp_path / "missing", resume=True, cache_dir=str(cache), jobs=1)
    with pytest.raises(RunDirError, match=r"differing keys: encoding\.past, learning\.alpha"):
        train(
            _tiny(**{"encoding.past": 2, "learning.alpha": 0.25}),
            run_dir,
            resume=True,
            cache_dir=str(cache),
            jobs=1,
        )
    assert BAD.snapshot(tmp_path) == before


def test_a_failed_start_leaves_no_run_directory(tmp_path: Path, monkeypatch):
    def fail(*args: Any, **kwargs: Any) -> int:
        raise CacheError("the body is still moving (simulated)")

    monkeypatch.setattr(run_module, "prefill_cache", fail)
    with pytest.raises(CacheError):
        train(_tiny(), tmp_path / "run", cache_dir=str(tmp_path / "cache"), jobs=1, prefill=True)
    assert not (tmp_path / "run").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no staging folder left either


def test_ctrl_c_while_writing_results_keeps_the_checkpoint_and_resumes(
    prepared: Path, tmp_path: Path, monkeypatch
):
    cache = shutil.copytree(prepared / CACHE, tmp_path / CACHE)
    original = Run.write_results

    def interrupted(self: Run, trainer: Trainer, wall_s: float | None = None) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(Run, "write_results", interrupted)
    with pytest.raises(Interrupted, match=r"checkpoint at 5 trials is kept.*--resume"):
        train(_tiny(), tmp_path / RUN, cache_dir=str(cache), jobs=1)
    assert not (tmp_path / RUN / "history.csv").exists()
    monkeypatch.setattr(Run, "write_results", original)
    train(_tiny(), tmp_path / RUN, resume=True, cache_dir=str(cache), jobs=1)
    assert (tmp_path / RUN / "history.csv").read_bytes() == (
        prepared / RUN / "history.csv"
    ).read_bytes()
    assert QTable.load(tmp_path / RUN / "qtable.npz").equals(
        QTable.load(prepared / RUN / "qtable.npz")
    )


def test_resume_continues_from_the_checkpointed_state(prepared: Path, tmp_path: Path):
    """``train --resume`` starts from the checkpoint's Q-table, history and RNG, not from
    trial 0.

    A run is created at 5 trials whose Q-table was then set to favour the head action
    -5° by 100 in every state, which no fresh run could have learnt: the next trials bend
    the head into its joint limit at once.  Resumed to 12 trials through the CLI, its history
    must be the checkpoint's 5 rows followed by what the same in-memory trainer does next,
    and its Q-table that trainer's. A deterministic fresh start would write the same bytes
    as an uninterrupted run, so this is what tells a resume from a restart.

    Mutation: ``Run.load_checkpoint`` returning before ``trainer.load_state_arrays``
    (training/run.py) fails this: the run restarts from trial 0 on a zero table.
    """
    from training.run import history_csv

    cache = shutil.copytree(prepared / CACHE, tmp_path / CACHE)
    config = _tiny()
    trainer = Trainer(config, cache_dir=str(cache))
    with trainer:
        trainer.run_trials(5)
        trainer.qtable.dense_array().reshape(-1, 2)[:, 0] = 100.0
        Run(tmp_path / RUN, config).create(trainer)  # config.toml + the 5-trial checkpoint
        checkpointed = history_csv(trainer.history)
        trainer.run_trials(7)  # what the resumed run must do next
        expected = history_csv(trainer.history)
        qtable = trainer.qtable
    fresh = Trainer(config.replace(**{"learning.trials": 12}), cache_dir=str(cache))
    with fresh:
        fresh.learn()
    assert history_csv(fresh.history) != expected  # a restart is told apart
    assert not fresh.qtable.equals(qtable)

    argv = ["train", "--out", str(tmp_path / RUN), "--resume", "--trials", "12"]
    assert main([*argv, "--cache-dir", str(cache), "--jobs", "1"]) == 0
    written = (tmp_path / RUN / "history.csv").read_text()
    assert written.startswith(checkpointed)
    assert written == expected
    assert QTable.load(tmp_path / RUN / "qtable.npz").equals(qtable)


def test_disk_full_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch
):
    import errno

    from snake_bullet.cache import store as cache_store

    def full(path: Any, *args: Any, **kwargs: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(cache_store, "write_checked_arrays", full)
    monkeypatch.setattr(cache_store, "create_journal", full)
    (tmp_path / "tiny.toml").write_text(BAD.tiny_toml(), encoding="utf-8")
    code = main(["cache", "fill", "--config", str(tmp_path / "tiny.toml"), "--cache-dir",
                 str(tmp_path / CACHE), "--jobs", "1"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "No space left on device" in err and "Traceback" not in err
    assert not list((tmp_path / CACHE).glob("*.sbc")) + list((tmp_path / CACHE).glob("*.journal"))


# -- 3. corruption -------------------------------------------------------------------------
def _put(path: Path, data: bytes) -> None:
    """Replace a file by a new one (overwriting in place is ~100x slower on ext4)."""
    path.unlink(missing_ok=True)
    path.write_bytes(data)


def _damages(data: bytes, flips: int = 48) -> list[tuple[str, bytes]]:
    """Truncations and single-bit flips spread over the header and the payload."""
    header = data.index(b"\n") + 1
    out = [
        (f"truncated to {n}", data[:n])
        for n in sorted({0, 1, header - 1, header, header + 1, len(data) // 2, len(data) - 1})
    ]
    out.append(("one byte appended", data + b"\0"))
    spread = np.linspace(header, len(data) - 1, flips).astype(int).tolist()
    positions = sorted({*range(0, header, max(1, header // flips)), *spread})
    for position in positions:
        for bit in (0, 5, 7):
            flipped = bytearray(data)
            flipped[position] ^= 1 << bit
            out.append((f"bit {bit} of byte {position} flipped", bytes(flipped)))
    return out


def test_every_header_bit_flip_of_a_qtable_is_detected(prepared: Path, tmp_path: Path):
    data = (prepared / RUN / "qtable.npz").read_bytes()
    header = data.index(b"\n") + 1
    path = tmp_path / "qtable.npz"
    for position in range(header):
        for bit in range(8):
            flipped = bytearray(data)
            flipped[position] ^= 1 << bit
            _put(path, bytes(flipped))
            with pytest.raises(CorruptFileError):
                QTable.load(path)


@pytest.mark.parametrize("name", ["checkpoint.sbc", "qtable.npz"])
def test_damaged_run_files_raise_corrupt_file_error(prepared: Path, tmp_path: Path, name: str):
    data = (prepared / RUN / name).read_bytes()
    path = tmp_path / name
    kind = (CHECKPOINT_KIND, CHECKPOINT_VERSION) if name == "checkpoint.sbc" else ("qtable", 1)
    for label, damaged in _damages(data):
        _put(path, damaged)
        with pytest.raises(CorruptFileError) as info:
            if name == "qtable.npz":
                QTable.load(path)
            else:
                read_checked_arrays(path, kind=kind[0], version=kind[1])
        assert str(path) in str(info.value), label


def test_resume_refuses_a_corrupted_checkpoint_and_leaves_it_alone(
    prepared: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    run_dir, cache = _copy_run(prepared, tmp_path)
    data = (run_dir / "checkpoint.sbc").read_bytes()
    for label, damaged in _damages(data, flips=6):
        _put(run_dir / "checkpoint.sbc", damaged)
        before = BAD.snapshot(tmp_path)
        code = main(["train", "--out", str(run_dir), "--cache-dir", str(cache), "--resume"])
        err = capsys.readouterr().err
        assert code == 2, (label, err)
        assert err.count("\n") == 1 and "checkpoint.sbc" in err, (label, err)
        assert BAD.snapshot(tmp_path) == before, label  # never silently replaced


def test_a_corrupted_cache_is_reported_and_rebuilt_identically(
    prepared: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    cache = shutil.copytree(prepared / CACHE, tmp_path / CACHE)
    (cache_file,) = cache.glob("primitives-*.sbc")
    original = read_checked_arrays(cache_file, kind=FORMAT, version=VERSION)
    config = _tiny()
    spec, units, physics = config.robot.spec, config.robot.units, config.physics
    for label, damaged in _damages(cache_file.read_bytes(), flips=4)[::3]:
        _put(cache_file, damaged)
        notes: list[str] = []
        loaded = PrimitiveCache(Body(spec, units, physics), cache, notify=notes.append)
        assert len(loaded) == 0 and loaded.dirty, label
        assert len(notes) == 1 and "corrupted" in notes[0] and "rebuilding" in notes[0], label
    # Through the CLI: the run goes on, says so on stderr, and rewrites the same cache.
    (tmp_path / "tiny.toml").write_text(BAD.tiny_toml(), encoding="utf-8")
    code = main(["train", "--config", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / RUN),
                 "--cache-dir", str(cache), "--jobs", "1"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    assert "corrupted" in err and "rebuilding" in err
    rebuilt = read_checked_arrays(cache_file, kind=FORMAT, version=VERSION)
    assert rebuilt[1] == original[1]
    assert rebuilt[0].keys() == original[0].keys()
    assert all(np.array_equal(rebuilt[0][k], original[0][k]) for k in original[0])
    assert (tmp_path / RUN / "history.csv").read_bytes() == (
        prepared / RUN / "history.csv"
    ).read_bytes()


# -- 4. exit code 2 from a real process ----------------------------------------------------
@pytest.mark.parametrize("name", ["units-0", "hz-huge", "out-proc", "sweep-units-0"])
def test_a_real_process_exits_2_with_one_line(name: str, tmp_path: Path):
    """The exit code a shell sees, not ``main()``'s return value: a usage error
    (argparse), a config error, an unwritable --out and a sweep error, each run as
    ``python -m training.cli``. Mutation tried: ``training/cli/__main__.py`` calling
    ``main()`` without ``sys.exit`` (every in-process test still passes; here the
    config and sweep errors exit 0: only argparse's own exit survives it)."""
    case = next(c for c in BAD.CASES if c.name == name)
    BAD.set_up(case, tmp_path, None)
    before = BAD.snapshot(tmp_path)
    code, out, err = BAD.run_process(case, tmp_path)
    assert code == 2, err
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"snake-bullet {case.argv[0]}: error: ") and case.expect in err, err
    assert BAD.snapshot(tmp_path) == before


# -- an unreachable Ray cluster ------------------------------------------------------------
#: Nothing listens on port 1 of the loopback interface (tests only ever use 127.0.0.1).
RAY_DOWN = "127.0.0.1:1"
RAY_COMMANDS = {
    "cache-fill": ("cache", "fill", "--units", "5", "--cache-dir", CACHE),
    "sweep": ("sweep", "--units", "2", "--past", "1", "--seeds", "1", "--trials", "5",
              "--out", "sweep", "--cache-dir", CACHE),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(RAY_COMMANDS))
def test_an_unreachable_ray_address_is_refused_first_within_its_timeout(name: str, tmp_path: Path):
    """``--executor ray --address 127.0.0.1:1``, a real process: exit 2 within the stated
    connect timeout, one line naming the address and the timeout, and nothing written (no
    cache, no sweep directory, no sweep.json). ``ray.init`` used to retry such an address
    without end, repeating its warnings, after the sweep had pre-filled and written its
    sweep.json; the process is killed at timeout + 25 s, so a hang fails here.

    Mutation: dropping ``check_ray_address`` from ``training/cli/cache.py`` and from
    ``ray_fill`` fails ``cache-fill`` (the fill reaches ``ray.init`` and hangs); dropping it
    from ``training/cli/sweep.py`` and ``Sweep.__init__`` fails ``sweep`` (sweep.json and the
    pre-filled cache are written, then ``ray.init`` hangs).
    """
    pytest.importorskip("ray", reason="ray is optional: pip install 'snake-bullet[ray]'")
    from snake_bullet.cache.fill_ray import RAY_CONNECT_TIMEOUT_S

    argv = [*RAY_COMMANDS[name], "--executor", "ray", "--address", RAY_DOWN]
    start = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-m", "training.cli", *argv],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=RAY_CONNECT_TIMEOUT_S + 25,
    )
    wall = time.perf_counter() - start
    err = result.stderr
    assert result.returncode == 2, err
    assert result.stdout == "" and err.count("\n") == 1 and "Traceback" not in err, err
    assert RAY_DOWN in err and f"within {RAY_CONNECT_TIMEOUT_S:g} s" in err, err
    assert wall < RAY_CONNECT_TIMEOUT_S + 5, f"{wall:.1f} s"
    assert sorted(tmp_path.iterdir()) == []  # no cache, no sweep directory, no sweep.json


def test_a_sweep_on_an_unreachable_ray_cluster_is_refused_before_its_directory(
    tmp_path: Path,
):
    """The library refuses too: ``Sweep(..., executor="ray", address=...)`` raises before
    it checks, claims or writes anything (no ray needed: the check is a TCP connect).

    Mutation: dropping ``check_ray_address`` from ``Sweep.__init__``
    (training/study/sweep/driver.py) fails this.
    """
    from training.study.sweep.cells import plan_cells
    from training.study.sweep.driver import Sweep

    cells = plan_cells([2], [1], [0], 5)
    with pytest.raises(ConfigError, match=r"--address 127\.0\.0\.1:1: no Ray cluster answers"):
        Sweep(tmp_path / "sweep", _tiny(), cells, executor="ray", address=RAY_DOWN)
    assert sorted(tmp_path.iterdir()) == []


def test_a_port_that_is_not_a_ray_cluster_is_refused_within_the_timeout():
    """A listening socket that never speaks HTTP/2 passes a plain TCP connect; the check's
    preface gets no SETTINGS frame back and refuses within the timeout.

    Mutation: ``check_ray_address`` returning after the TCP connect (without reading the
    reply) fails this.
    """
    import socket

    from snake_bullet.cache.fill_ray import check_ray_address

    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        address = f"127.0.0.1:{server.getsockname()[1]}"
        start = time.perf_counter()
        with pytest.raises(ConfigError, match=rf"--address {address}: .* within 0.5 s"):
            check_ray_address(address, timeout_s=0.5)
        assert time.perf_counter() - start < 3.0
    with pytest.raises(ConfigError, match="HOST:PORT"):
        check_ray_address("127.0.0.1")
