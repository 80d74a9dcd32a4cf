"""A refusal prints only the refusal, and contradictory options are refused up front.

Each row: exit 2, exactly one line on stderr (no progress, note or "ignoring" line
before it), no traceback, nothing on stdout, and the folder left as it was.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from training.cli import main
from training.learner.config import load_config
from training.study.sweep.cells import plan_cells
from training.study.sweep.driver import Sweep


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _refused(argv: list[str], folder: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """Run ``argv`` in ``folder``; check the refusal shape and return its one line."""
    before = _snapshot(folder)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    out, err = capsys.readouterr()
    assert (code, out) == (2, ""), err
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(f"snake-bullet {argv[0]}: error: "), err
    assert _snapshot(folder) == before, "a refused command changed its folder"
    return err


def test_a_refused_sweep_resume_prints_only_the_refusal(tmp_path, monkeypatch, capsys):
    """A sweep directory of another config with two cell files: the refusal used to come
    after the estimate line and one false "ignoring …; the cell will run again" line per
    cell.  Mutation: removing ``self._check_directory()`` from ``Sweep.__init__`` brings
    those three lines back before it."""
    monkeypatch.chdir(tmp_path)
    held = load_config()
    held = held.replace(**{"learning.temperature": held.learning.temperature * 2})
    cells = plan_cells([2], [0, 1], [0], 5)
    old = Sweep("sweep", held, cells, jobs=1, progress=False, cache_dir="cache")
    old._claim_directory()
    (tmp_path / "sweep" / "cells").mkdir()
    for cell in cells:
        record = {"format": "snake-bullet-sweep", "base_digest": old.digest, "cell": {}}
        (tmp_path / "sweep" / "cells" / f"{cell.name}.json").write_text(json.dumps(record))
    argv = ["sweep", "--out", "sweep", "--units", "2", "--past", "0,1", "--seeds", "1",
            "--trials", "5", "--jobs", "1", "--cache-dir", "cache", "--no-plots"]  # fmt: skip
    err = _refused(argv, tmp_path, capsys)
    assert "holds a sweep with a different config (differs in learning.temperature)" in err


SWEEP = ["sweep", "--out", "sweep", "--units", "2", "--past", "0", "--seeds", "1",
         "--jobs", "1", "--cache-dir", "cache", "--no-plots"]  # fmt: skip
EVALUATE = ["evaluate", "--run", "run", "--cache-dir", "cache"]
#: Contradictory options: (id, argv, what the one line must say).
CONTRADICTIONS = [
    ("plateau-min-above-cap", [*SWEEP, "--trials", "5000", "--budget", "plateau",
     "--min-trials", "6000"], "minimum of 6,000 trials (--min-trials) is above the cells' "
     "trial cap of 5,000 (--trials)"),
    ("plateau-default-min-above-cap", [*SWEEP, "--trials", "5000", "--budget", "plateau"],
     "minimum of 20,000 trials (--min-trials) is above the cells' trial cap of 5,000"),
    ("episodes-without-stochastic", [*EVALUATE, "--episodes", "5"],
     "error: --episodes: only with --stochastic"),
    ("temperature-without-stochastic", [*EVALUATE, "--units", "3", "--temperature", "2"],
     "error: --temperature: only with --stochastic"),
    ("seed-without-stochastic", [*EVALUATE, "--seed", "3"],
     "error: --seed: only with --stochastic"),
    ("speed-without-gui", [*EVALUATE, "--speed", "2"], "error: --speed: only with --gui"),
    ("json-greedy", [*EVALUATE, "--json"], "error: --json: only with --units or --stochastic"),
    ("gif-with-units", [*EVALUATE, "--units", "3", "--gif", "a.gif"],
     "error: --gif: only for the run's own greedy rollout"),
    ("gui-with-gif", [*EVALUATE, "--gui", "--gif", "a.gif"], "error: --gui: not with --gif"),
    # --gui names its own exclusion first, before --json's (which names other modes).
    ("gui-with-json", [*EVALUATE, "--gui", "--json"], "error: --gui: not with --json"),
    ("speed-0", [*EVALUATE, "--gui", "--speed", "0"], "--speed: expected a number > 0, got '0'"),
    ("speed-neg", [*EVALUATE, "--gui", "--speed", "-2"], "expected a number > 0, got '-2'"),
    ("speed-nan", [*EVALUATE, "--gui", "--speed", "nan"],
     "argument --speed: expected a finite number, got 'nan'"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "expect"), [c[1:] for c in CONTRADICTIONS], ids=[c[0] for c in CONTRADICTIONS]
)
def test_contradictory_options_are_refused_up_front(argv, expect, tmp_path, monkeypatch, capsys):
    """Each row refuses before any work (no run needed: the options are checked first)
    and writes nothing.  Mutations: dropping the plateau check of ``Sweep.__init__``
    announces the rule and runs (the two plateau rows); dropping ``_check_modes`` from
    ``evaluate._run`` fails the five mode-only rows (they reach the missing run)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    (tmp_path / "run").mkdir()
    start = time.perf_counter()
    err = _refused(argv, tmp_path, capsys)
    assert time.perf_counter() - start < 1.0
    assert expect in err, err
    assert not (tmp_path / "sweep").exists() and not (tmp_path / "cache").exists()
