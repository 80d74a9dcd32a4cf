"""Runs are checked whole: every ``evaluate`` mode and ``train --resume`` refuse a run
whose config.toml was edited after its checkpoint was written, naming the keys.

Before, only the modes that loaded the checkpoint refused (without naming a key), and
``--units``/``--stochastic`` rolled the policy out under the edited config (the wrong N).
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from test_reliability import BAD, CACHE, RUN

from snake_bullet.render import viewer
from training.cli import main

#: One edit per field class of config.toml: (dotted key, new value).
EDITS = {
    "robot": ("robot.units", 3),
    "physics": ("physics.mu_lateral", 15.0),
    "task": ("task.max_steps", 30),
    "encoding": ("encoding.past", 0),
    "learning": ("learning.temperature", 0.5),
    "backend": ("backend", "full"),
}
#: Every mode that opens a finished run (gui with the display check passed: none here).
MODES = {
    "greedy": ["evaluate", "--run", RUN, "--greedy", "--cache-dir", CACHE],
    "stochastic": ["evaluate", "--run", RUN, "--stochastic", "--episodes", "2",
                   "--cache-dir", CACHE],
    "transfer": ["evaluate", "--run", RUN, "--units", "3", "--cache-dir", CACHE],
    "gif": ["evaluate", "--run", RUN, "--gif", "roll.gif", "--cache-dir", CACHE],
    "gui": ["evaluate", "--run", RUN, "--gui", "--cache-dir", CACHE],
    "resume": ["train", "--out", RUN, "--resume", "--trials", "10", "--cache-dir", CACHE,
               "--jobs", "1"],
}  # fmt: skip


@pytest.fixture(scope="module")
def prepared(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return BAD.prepare_run(tmp_path_factory.mktemp("prepared"))


def _edit(config_toml: Path, dotted: str, value: Any) -> None:
    data = tomllib.loads(config_toml.read_text(encoding="utf-8"))
    node = data
    *parents, leaf = dotted.split(".")
    for part in parents:
        node = node[part]
    assert node[leaf] != value
    node[leaf] = value
    config_toml.write_text(tomli_w.dumps(data), encoding="utf-8")


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize("field", sorted(EDITS))
def test_every_mode_refuses_a_run_whose_config_was_edited(
    field, mode, prepared, tmp_path, monkeypatch, capsys
):
    """One line, exit 2, naming the edited key; nothing written.  Mutations: dropping
    ``self._check_written_with(saved)`` from ``Run.__init__`` fails every row (transfer
    and stochastic then run on the edited config; the others refuse without naming the
    key)."""
    shutil.copytree(prepared / RUN, tmp_path / RUN)
    shutil.copytree(prepared / CACHE, tmp_path / CACHE)
    key, value = EDITS[field]
    _edit(tmp_path / RUN / "config.toml", key, value)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(viewer, "require_display", lambda: None)  # the run, not the display
    before = _snapshot(tmp_path)
    code = main(MODES[mode])
    out, err = capsys.readouterr()
    assert (code, out) == (2, ""), err
    assert "Traceback" not in err and err.count("\n") == 1, err
    command = MODES[mode][0]
    assert err == (
        f"snake-bullet {command}: error: 'run': its checkpoint was written by a different "
        f"config than its config.toml now holds (differing keys: {key}); restore "
        "config.toml, or train a new run\n"
    )
    assert _snapshot(tmp_path) == before


def test_an_unedited_run_still_evaluates_and_on_another_engine(prepared, tmp_path, monkeypatch):
    """The check compares the run's own config: ``--engine`` (a rollout on another engine)
    is not an edit.  Mutation: comparing the trainer's (engine-replaced) config in
    ``load_checkpoint`` refuses ``--engine reduced``."""
    shutil.copytree(prepared / RUN, tmp_path / RUN)
    shutil.copytree(prepared / CACHE, tmp_path / CACHE)
    monkeypatch.chdir(tmp_path)
    assert main(MODES["greedy"]) == 0
    assert main([*MODES["greedy"], "--engine", "reduced"]) == 0
