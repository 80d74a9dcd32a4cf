"""Seams that say what they are: the Backend protocol is all its users call, the backend
choice has one home, run directories open through a constructor, the unit spec is
read once per config, and a task joint limit past the robot's is refused."""

from __future__ import annotations

import ast
import typing
from pathlib import Path

import pytest
from fakes import FakeBackend, learner_config

from snake_bullet.backends import Backend, CachedBackend, ContinuousBackend, choose_backend
from snake_bullet.errors import ConfigError, RunDirError
from snake_bullet.poses import Pose
from snake_bullet.robot.unit import UnitSpec
from training.cli import main
from training.learner.config import RobotConfig, TrainConfig, load_config
from training.learner.trainer import Trainer
from training.run import CHECKPOINT, Run

ROOT = Path(__file__).resolve().parents[1]
#: The members of the protocol (what a learner, a run or an env may call on a backend).
PROTOCOL = {"name", "pure", "begin_trial", "transition", "known", "primitives_simulated"}
PROTOCOL |= {"measured_body"}
PROTOCOL |= {"save", "close"}


def test_the_protocol_names_exactly_what_its_users_call() -> None:
    """Mutation tried: dropping ``save`` from :class:`Backend` fails the set comparison."""
    declared = set(typing.get_type_hints(Backend)) | {
        n for n in vars(Backend) if not n.startswith("_")
    }
    assert declared == PROTOCOL


@pytest.mark.parametrize("cls", [CachedBackend, ContinuousBackend, FakeBackend])
def test_every_backend_implements_the_whole_protocol(cls: type) -> None:
    missing = {m for m in PROTOCOL if not hasattr(cls, m) and m not in typing.get_type_hints(cls)}
    assert not missing


class StrictBackend:
    """Only the protocol: any other attribute a caller probes for raises."""

    __slots__ = ("saves",)
    name = "strict"
    pure = False
    primitives_simulated = 7

    def __init__(self) -> None:
        self.saves = 0

    def begin_trial(self) -> None:
        return None

    def transition(self, node: int, action: int) -> Pose:
        return 0.05, 0.0, 0.0

    def known(self, node: int, action: int) -> None:
        return None

    def measured_body(self) -> None:
        return None

    def save(self) -> None:
        self.saves += 1

    def close(self) -> None:
        return None


def test_a_checkpoint_saves_through_the_protocol(tmp_path: Path) -> None:
    """A checkpoint persists the backend's primitives by calling ``Backend.save``.

    Mutation tried: ``run.py`` probing ``getattr(backend, "cache").save`` again: the
    strict backend has no ``cache``, nothing is saved and ``saves`` stays 0.
    """
    config = learner_config(**{"learning.trials": 3})
    backend = StrictBackend()
    with Trainer(config, backend=backend) as trainer:
        trainer.learn()
        run = Run(tmp_path / "run", config)
        run.create(trainer)
        assert backend.saves == 1
        run.save_checkpoint(trainer)
        assert backend.saves == 2


def _getattr_probes(path: Path) -> list[tuple[int, str]]:
    """``getattr(<something named *backend*>, "...")`` calls in a module."""
    probes = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "getattr":
            target = ast.unparse(node.args[0])
            if "backend" in target:
                probes.append((node.lineno, target))
    return probes


@pytest.mark.parametrize(
    "module",
    sorted(
        str(p.relative_to(ROOT))
        for p in [*ROOT.glob("training/**/*.py"), *ROOT.glob("snake_bullet/**/*.py")]
    ),
)
def test_no_module_probes_a_backend_for_attributes(module: str) -> None:
    """Mutation tried: restoring ``getattr(getattr(trainer.backend, "cache", None),
    "misses", 0)`` in ``training/study/sweep/driver.py`` fails this for that module."""
    assert _getattr_probes(ROOT / module) == []


@pytest.mark.parametrize(
    ("requested", "friction", "default", "chosen", "noted"),
    [
        (None, "coulomb", "cached", "cached", False),
        (None, "native", "cached", "continuous", True),  # the fallback, said out loud
        (None, "native", "continuous", "continuous", False),
        (None, "coulomb", "continuous", "continuous", False),
        ("cached", "native", "cached", "cached", False),  # explicit: the cache refuses it
        ("continuous", "coulomb", "cached", "continuous", False),
        # ``full`` is the documented alias of ``continuous``, as request and as default.
        ("full", "coulomb", "cached", "continuous", False),
        (None, "coulomb", "full", "continuous", False),
    ],
)
def test_choose_backend(requested, friction, default, chosen, noted) -> None:
    name, note = choose_backend(requested, friction, default)
    assert name == chosen and (note is not None) == noted
    if noted:
        assert "heading dependent" in note and "'coulomb'" in note


def test_choose_backend_refuses_unknown_names() -> None:
    with pytest.raises(ConfigError, match="backend"):
        choose_backend("gpu", "coulomb")


def test_train_and_rollout_share_the_fallback(capsys, monkeypatch, tmp_path: Path) -> None:
    """``train --friction native`` and ``rollout --friction native`` both fall back to the
    continuous backend through :func:`choose_backend` (mutation tried: rollout picking
    ``cached`` by itself is caught by the recorded choice)."""
    from training.cli import rollout as rollout_cli
    from training.cli.train import config_from_args

    parser_args = type(
        "A",
        (),
        {
            "config": None,
            "units": 2,
            "past": 1,
            "backend": None,
            "friction": "native",
            "engine": None,
        },
    )
    config = config_from_args(parser_args())
    assert config.backend == "continuous"
    assert "heading dependent" in capsys.readouterr().err

    seen: list[str] = []
    real = rollout_cli.choose_backend

    def spy(*args: object) -> tuple[str, str | None]:
        result = real(*args)  # type: ignore[arg-type]
        seen.append(result[0])
        return result

    monkeypatch.setattr(rollout_cli, "choose_backend", spy)
    assert main(["rollout", "--units", "2", "--actions", "+", "--friction", "native"]) == 0
    assert seen == ["continuous"]


@pytest.fixture
def urdf_reads(monkeypatch) -> list[object]:
    """Every ``UnitSpec.from_urdf`` call from now on, by the path it was given."""
    calls: list[object] = []
    real = UnitSpec.from_urdf.__func__  # type: ignore[attr-defined]

    def counting(cls: type[UnitSpec], path: object = None) -> UnitSpec:
        calls.append(path)
        return real(cls, path)

    monkeypatch.setattr(UnitSpec, "from_urdf", classmethod(counting))
    return calls


def test_the_unit_urdf_is_read_once_per_config(urdf_reads: list[object]) -> None:
    """Mutation tried: ``RobotConfig.spec`` as a plain ``property`` re-reads the URDF
    on every use (the count goes well past 1)."""
    calls = urdf_reads
    config = learner_config(**{"learning.trials": 2})
    calls.clear()
    with Trainer(config, backend=FakeBackend(lambda n, a: (0.05, 0.0, 0.0))) as trainer:
        trainer.learn()
        trainer.greedy_rollout()
        for _ in range(5):
            assert config.robot.spec.link_length > 0
    assert calls == []
    TrainConfig(robot=RobotConfig(units=4))
    assert len(calls) == 1  # a new config reads it once, at load


@pytest.mark.parametrize("backend", ["cached", "full"])
def test_rollout_reads_the_unit_urdf_once(
    urdf_reads: list[object], tmp_path: Path, backend: str
) -> None:
    """``snake-bullet rollout`` resolves the unit once and hands it to the simulation
    (and the GIF).  Mutation tried: the CLI not passing ``spec`` to
    ``cached_rollout``, which then reads the URDF a second time."""
    argv = ["rollout", "--units", "2", "--actions", "+", "--backend", backend]
    assert main([*argv, "--cache-dir", str(tmp_path)]) == 0
    assert len(urdf_reads) == 1


def _toml(tmp_path: Path, text: str) -> str:
    path = tmp_path / "config.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(
    "toml",
    [
        "[task]\njoint_limit_deg = 30\n",  # beyond the unit URDF's 25°
        "[robot]\njoint_limit_deg = 20.0\n",  # the robot overridden below the task's 25°
    ],
)
def test_a_task_joint_limit_beyond_the_robots_is_refused(tmp_path: Path, capsys, toml) -> None:
    """One line, exit 2, before any run directory exists.  Mutation tried: dropping the
    cross-check in ``TrainConfig.__post_init__`` lets both configs train."""
    out = tmp_path / "run"
    code = main(["train", "--config", _toml(tmp_path, toml), "--out", str(out), "--trials", "1"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "task.joint_limit_deg" in err
    assert "robot's joint limit" in err and not out.exists()


def test_a_task_joint_limit_within_the_robots_is_accepted() -> None:
    config = load_config(**{"task.joint_limit_deg": 20})
    assert config.task.joint_limit_deg == 20 and config.robot.spec.joint_limit_deg == 25


def test_open_existing_reads_the_run_config(tmp_path: Path) -> None:
    """Mutation tried: ``open_existing`` returning a run under the default config (not
    the directory's) fails the ``config`` comparison."""
    config = learner_config(**{"learning.trials": 2, "learning.seed": 3})
    with Trainer(config, backend=FakeBackend(lambda n, a: (0.05, 0.0, 0.0))) as trainer:
        Run(tmp_path / "run", config).create(trainer)
    run = Run.open_existing(tmp_path / "run")
    assert run.config == config and run.dir == tmp_path / "run"
    assert run.checkpoint == tmp_path / "run" / CHECKPOINT


@pytest.mark.parametrize("missing", ["config.toml", CHECKPOINT])
def test_open_existing_refuses_an_incomplete_directory(tmp_path: Path, missing: str) -> None:
    config = learner_config(**{"learning.trials": 2})
    with Trainer(config, backend=FakeBackend(lambda n, a: (0.05, 0.0, 0.0))) as trainer:
        Run(tmp_path / "run", config).create(trainer)
    (tmp_path / "run" / missing).unlink()
    with pytest.raises(RunDirError, match=missing.replace(".", r"\.")):
        Run.open_existing(tmp_path / "run")
