"""The engine seam from the command line: a missing engine library is one line, exit 2,
before any work; every subcommand that simulates takes --engine."""

from __future__ import annotations

import importlib.util

import pytest

from training.cli import main

REAL_FIND_SPEC = importlib.util.find_spec


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--units", "3", "--trials", "5"],
        ["cache", "fill", "--units", "3"],
        ["rollout", "--units", "3", "--actions=+-"],
        ["sweep", "--units", "3", "--past", "1", "--seeds", "1", "--trials", "5"],
    ],
    ids=["train", "cache-fill", "rollout", "sweep"],
)
def test_engine_mujoco_without_the_library_is_one_line_naming_the_extra(
    argv, tmp_path, monkeypatch, capsys
):
    """Train and cache fill are refused twice over (``engine_installed``, then the cache key's
    ``engine_version``).  Mutation caught: dropping ``require_engine`` from
    ``engine_installed`` fails the sweep case (its grid and directory come before any key)."""

    def no_mujoco(name, *args, **kwargs):
        return None if name == "mujoco" else REAL_FIND_SPEC(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", no_mujoco)
    monkeypatch.chdir(tmp_path)
    code = main([*argv, "--engine", "mujoco", "--cache-dir", str(tmp_path / "cache")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "snake-bullet[mujoco]" in err and "Traceback" not in err
    assert not (tmp_path / "cache").exists()  # nothing was filled


def test_an_unknown_engine_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["train", "--engine", "bogus"])
    assert info.value.code == 2
    assert "invalid choice: 'bogus'" in capsys.readouterr().err
