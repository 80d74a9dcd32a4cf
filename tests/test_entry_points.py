"""Every entry point refuses bad input in one line: exit 2, no traceback, nothing written.

The entry points are read off the code, not listed here: every leaf of the
``snake-bullet`` argparse tree (``training.cli.build_parser``: the COMMANDS table and
the verbs below it) and every ``benchmarks/*.py`` script with a ``main``.  Each gets an
unknown option and a bad value for every option that checks its value; each argument
typed as an input file (``training.cli._types.INPUT_FILES``) gets a truncated one.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from types import ModuleType

import pytest

from training.cli import build_parser
from training.cli import main as cli_main
from training.cli._types import INPUT_FILES, directory, writable_directory, writable_file
from training.report.sweep_results import results_csv

ROOT = Path(__file__).resolve().parents[1]
Main = Callable[[Sequence[str]], int]


def _leaves(
    parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """``(argv prefix, parser)`` of every runnable command below ``parser``."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _leaves(sub, (*path, name))
            return
    yield path, parser


def _scripts() -> list[tuple[str, ModuleType]]:
    """Every benchmark script that has a ``main``, loaded by path."""
    found = []
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        if 'if __name__ == "__main__"' not in path.read_text(encoding="utf-8"):
            continue
        spec = importlib.util.spec_from_file_location(f"bench_{path.stem}", path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses resolve annotations through it
        spec.loader.exec_module(module)
        found.append((path.name, module))
    return found


SCRIPTS = _scripts()
#: (id, argv prefix, parser, main) of every entry point.
ENTRY_POINTS: list[tuple[str, tuple[str, ...], argparse.ArgumentParser, Main]] = [
    (" ".join(("snake-bullet", *path)), path, parser, cli_main)
    for path, parser in _leaves(build_parser())
] + [(f"benchmarks/{name}", (), module.build_parser(), module.main) for name, module in SCRIPTS]
#: Types that take any text (paths, names): no value of theirs is bad before it is read.
FREE_TEXT = {None, str, Path, directory, writable_directory, writable_file, *INPUT_FILES}


def _checked_options(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str]]:
    """``(option, bad value)`` for each option that checks its value."""
    for action in parser._actions:
        if not action.option_strings or action.nargs == 0:
            continue
        option = action.option_strings[-1]
        if action.choices is not None or action.dest == "engine":  # the bad engine
            yield option, "no-such-choice"
        elif action.type not in FREE_TEXT:
            yield option, "abc"
        if action.dest in ("seed", "seeds"):  # and its negative seed
            yield option, "-1"


def _input_arguments(parser: argparse.ArgumentParser) -> Iterator[tuple[argparse.Action, str]]:
    for action in parser._actions:
        if action.type in INPUT_FILES:
            yield action, INPUT_FILES[action.type]  # type: ignore[index]


def _positionals(parser: argparse.ArgumentParser, files: dict[str, Path]) -> list[str]:
    """Valid values for the required positionals (a choice, or a good input file)."""
    argv = []
    for action in parser._actions:
        if action.option_strings or isinstance(action, argparse._SubParsersAction):
            continue
        if action.choices is not None:
            argv.append(str(next(iter(action.choices))))
        elif action.type in INPUT_FILES:
            argv.append(str(files[INPUT_FILES[action.type]]))  # type: ignore[index]
        else:
            argv.append("somewhere")
    return argv


def _call(main: Main, argv: Sequence[str], folder: Path) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    previous = Path.cwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(argv))
            except SystemExit as exc:  # argparse usage errors
                code = int(exc.code or 0) if not isinstance(exc.code, str) else 2
    finally:
        os.chdir(previous)
    return code, out.getvalue(), err.getvalue()


def _refused(main: Main, argv: Sequence[str], folder: Path, names: str = "") -> str:
    """Run ``argv`` in ``folder``; assert exit 2, one line (naming ``names``), nothing
    printed on stdout and no file created or changed in ``folder``."""
    before = {p: p.read_bytes() if p.is_file() else None for p in folder.rglob("*")}
    code, out, err = _call(main, argv, folder)
    assert (code, out) == (2, ""), (argv, code, out, err)
    assert err.count("\n") == 1 and err.endswith("\n"), (argv, err)
    assert "Traceback" not in err and names in err, (argv, err)
    after = {p: p.read_bytes() if p.is_file() else None for p in folder.rglob("*")}
    assert after == before, argv
    return err


def _good_files(folder: Path) -> dict[str, Path]:
    """One valid input of each kind, whose truncated copy the tests feed."""
    row = {"units": 3, "past": 2, "seed": 0, "trials": 10, "window": 1}
    rows = [{**row, "seed": seed, "success_rate_last10": 0.5} for seed in (0, 1)]
    files = {"config": ROOT / "training" / "configs" / "paper.toml"}
    files["results"] = folder / "good.csv"
    files["results"].write_text(results_csv(rows), encoding="utf-8")
    return files


def _truncated(kind: str, good: Path, folder: Path) -> Path:
    """``good`` cut short: a TOML file inside its last section header, a CSV inside its
    last row."""
    text = good.read_text(encoding="utf-8")
    cut = text.rindex("[") + 3 if kind == "config" else len(text) - 4
    path = folder / f"truncated.{'toml' if kind == 'config' else 'csv'}"
    path.write_text(text[:cut], encoding="utf-8")
    return path


IDS = [entry[0] for entry in ENTRY_POINTS]


def test_the_entry_points_are_found() -> None:
    """The walk finds the report verbs and the benchmark scripts (an empty walk would
    make the tests below pass vacuously)."""
    assert {"snake-bullet report matched", "snake-bullet cache fill"} <= set(IDS)
    assert "benchmarks/ppo_baseline.py" in IDS and len(SCRIPTS) >= 15
    with_inputs = [i for i, _, parser, _ in ENTRY_POINTS if any(_input_arguments(parser))]
    assert {"snake-bullet train", "snake-bullet report threshold"} <= set(with_inputs)


@pytest.mark.parametrize(("name", "prefix", "parser", "main"), ENTRY_POINTS, ids=IDS)
def test_an_unknown_option_is_one_line(name, prefix, parser, main, tmp_path: Path) -> None:
    _refused(main, [*prefix, "--no-such-option"], tmp_path)


@pytest.mark.parametrize(("name", "prefix", "parser", "main"), ENTRY_POINTS, ids=IDS)
def test_each_bad_value_is_one_line(name, prefix, parser, main, tmp_path: Path) -> None:
    for option, value in _checked_options(parser):
        _refused(main, [*prefix, option, value], tmp_path, names=option.lstrip("-"))


@pytest.mark.parametrize(("name", "prefix", "parser", "main"), ENTRY_POINTS, ids=IDS)
def test_a_truncated_input_file_is_one_line(name, prefix, parser, main, tmp_path: Path) -> None:
    """Each input-file argument, given a truncated file (the others valid), is refused
    in a line naming that file, before any work and without writing anything."""
    inputs = list(_input_arguments(parser))
    if not inputs:
        pytest.skip(f"{name} reads no input file")
    work = tmp_path / "work"
    work.mkdir()
    files = _good_files(tmp_path)
    for action, kind in inputs:
        bad = _truncated(kind, files[kind], tmp_path)
        if action.option_strings:
            argv = [*prefix, *_positionals(parser, files), action.option_strings[-1], str(bad)]
        else:
            argv = [*prefix, *_positionals(parser, {**files, kind: bad})]
        _refused(main, argv, work, names=bad.name)
