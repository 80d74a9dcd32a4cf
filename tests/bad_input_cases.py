"""Every bad input the CLI refuses, and the exact one-line message it gives: the table
``tests/test_reliability.py`` runs and ``benchmarks/bad_inputs.py`` times.

Each :data:`CASES` entry is one command line run in a fresh temporary folder
(the working directory, so paths in the messages are short), with the input
files it names written first and, for the run-directory cases, a finished tiny
run copied in as ``run/``.  The test checks exit code 2, exactly one line on
stderr, no traceback, and that nothing in the folder was created or changed.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from snake_bullet.robot.unit import default_unit_path
from training.cli import main

#: The tiny run every train case starts from: N=2, p=1, 5 trials of at most 20 steps.
TINY: dict[str, Any] = {
    "robot": {"units": 2},
    "task": {"goal": [-1.0, 1.0], "max_steps": 20},
    "encoding": {"past": 1},
    "learning": {"trials": 5, "checkpoint_every": 5},
}
#: Where the finished tiny run and its primitive cache live inside a case folder.
RUN, CACHE = "run", "cache"


def tiny_toml(**edits: Any) -> str:
    """The tiny config with dotted edits (``None`` deletes); top-level keys allowed."""
    data: dict[str, Any] = {k: dict(v) for k, v in TINY.items()}
    for dotted, value in edits.items():
        node = data
        *parents, leaf = dotted.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        if value is None:
            node.pop(leaf, None)
        else:
            node[leaf] = value
    return tomli_w.dumps(data)


def _unit_text() -> str:
    return default_unit_path().read_text(encoding="utf-8")


def _no_joint(text: str) -> str:
    return text[: text.index("  <joint")] + text[text.index("</joint>") + len("</joint>") :]


_SECOND_JOINT = """  <link name="extra"/>
  <joint name="second" type="revolute"><parent link="unit_link"/><child link="extra"/>
    <axis xyz="0 0 1"/><limit lower="-0.4" upper="0.4" effort="1" velocity="1"/></joint>
</robot>"""

#: Broken copies of ``urdf/unit.urdf``.
UNIT_VARIANTS: dict[str, Callable[[str], str]] = {
    "malformed": lambda t: t[:400],
    "no joint": _no_joint,
    "two joints": lambda t: t.replace("</robot>", _SECOND_JOINT),
}


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _flip_bit(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) * 2 // 3] ^= 0x10
    path.write_bytes(bytes(data))


@dataclass(frozen=True)
class Case:
    """One refused command line."""

    #: Test id.
    name: str
    #: What is wrong, for the table.
    what: str
    #: Arguments after ``snake-bullet``.
    argv: tuple[str, ...]
    #: Input files to write first (name → text).
    files: dict[str, str] = field(default_factory=dict)
    #: Copy the finished tiny run into ``run/`` (and its cache into ``cache/``) first.
    needs_run: bool = False
    #: Then damage a file of that run: ``(file name in run/, function of its path)``.
    damage: tuple[str, Callable[[Path], None]] | None = None
    #: A fragment the message must contain (the key, the expected value...).
    expect: str = ""


def _train(*extra: str) -> tuple[str, ...]:
    return ("train", "--config", "bad.toml", "--out", RUN, "--cache-dir", CACHE, *extra)


def _config(name: str, what: str, expect: str, **edits: Any) -> Case:
    return Case(name, what, _train(), {"bad.toml": tiny_toml(**edits)}, expect=expect)


def _flags(name: str, what: str, expect: str, *flags: str) -> Case:
    return Case(name, what, _train(*flags), {"bad.toml": tiny_toml()}, expect=expect)


def _generate(name: str, what: str, expect: str, *flags: str, files: dict | None = None) -> Case:
    return Case(name, what, ("generate", "--out", "snake.urdf", *flags), files or {}, expect=expect)


def _sweep(name: str, what: str, expect: str, *flags: str, **kwargs: Any) -> Case:
    """A tiny sweep (N=2, p=1, 1 seed, 5 trials); ``flags`` replace those defaults."""
    given = dict(zip(flags[::2], flags[1::2], strict=True))
    defaults = {"--units": "2", "--past": "1", "--seeds": "1", "--trials": "5"}
    argv = [x for key, value in {**defaults, **given}.items() for x in (key, value)]
    return Case(name, what, ("sweep", *argv, "--cache-dir", CACHE), expect=expect, **kwargs)


#: A folder name one byte over the 255-byte limit of Linux file systems: a path no
#: process can create, root included (for root, permission bits do not stop a write).
UNWRITABLE = "n" * 256
#: The kernel's process table refuses new folders from root too, while ``os.access``
#: calls it writable: the case that once filled the whole cache before failing.
NO_MKDIR = "/proc/snake-bullet"


#: A size far past every bound (``10**9``): each of these once ran for minutes or
#: without end (or built a billion-element tuple) before anything said no.
HUGE = "1000000000"
#: A Ray address where nothing listens (port 1 of the loopback interface).
RAY_DOWN = "127.0.0.1:1"


def _resume(name: str, what: str, expect: str, *flags: str, **kwargs: Any) -> Case:
    argv = ("train", "--out", RUN, "--cache-dir", CACHE, "--resume", *flags)
    return Case(name, what, argv, needs_run=True, expect=expect, **kwargs)


CASES: tuple[Case, ...] = (
    # -- train flags ---------------------------------------------------------------------
    _flags("units-0", "units 0", "--units", "--units", "0"),
    _flags("units-neg", "units −3", "--units", "--units", "-3"),
    _flags("units-word", "units not a number", "--units", "--units", "abc"),
    _flags("units-float", "units not an integer", "--units", "--units", "2.5"),
    _flags("past-neg", "past −1", "--past", "--past", "-1"),
    _flags("past-64", "past 64 (the Q-table index would overflow int64)", "must fit int64",
           "--past", "64"),
    _flags("trials-0", "trials 0", "--trials", "--trials", "0"),
    _flags("seed-neg", "seed −1", "--seed", "--seed", "-1"),
    _flags("jobs-huge", "--jobs 1000000 (a million worker processes)", "4 per core",
           "--jobs", "1000000"),
    _flags("units-huge", "--units 10^9 (a billion-joint body)",
           "argument --units: expected at most 1,000", "--units", HUGE),
    _flags("past-huge", "--past 10^9 (its int64 check computed a billion-digit power)",
           "must fit int64", "--past", HUGE),
    _flags("trials-huge", "--trials 10^9 (weeks, and a history too large for memory)",
           "argument --trials: expected at most 2,000,000", "--trials", HUGE),
    _flags("checkpoint-every-huge", "--checkpoint-every 10^9",
           "argument --checkpoint-every: expected at most 2,000,000", "--checkpoint-every", HUGE),
    _flags("full-units-1000", "--backend continuous --units 1000 (more solver iterations per "
           "substep than a step may take; refused before its URDF)", "solver iterations",
           "--backend", "full", "--units", "1000"),
    # -- config values -------------------------------------------------------------------
    _config("units-0-config", "robot.units = 0", "units", **{"robot.units": 0}),
    _config("units-float-config", "robot.units = 2.5", "units", **{"robot.units": 2.5}),
    _config("past-neg-config", "encoding.past = -1", "encoding.past", **{"encoding.past": -1}),
    _config("past-64-config", "encoding.past = 64", "must fit int64", **{"encoding.past": 64}),
    _config("trials-0-config", "learning.trials = 0", "learning.trials", **{"learning.trials": 0}),
    _config("seed-neg-config", "learning.seed = -1", "learning.seed", **{"learning.seed": -1}),
    _config("units-huge-config", "robot.units = 10^9", "robot.units: expected at most 1000",
            **{"robot.units": 10**9}),
    _config("past-huge-config", "encoding.past = 10^9", "must fit int64",
            **{"encoding.past": 10**9}),
    _config("trials-huge-config", "learning.trials = 10^9",
            "learning.trials: expected at most 2,000,000", **{"learning.trials": 10**9}),
    _config("checkpoint-huge-config", "learning.checkpoint_every = 10^9",
            "learning.checkpoint_every: expected at most 2,000,000",
            **{"learning.checkpoint_every": 10**9}),
    _config("max-steps-huge-config", "task.max_steps = 10^9 (one trial of a billion steps)",
            "task.max_steps: expected at most 100,000", **{"task.max_steps": 10**9}),
    _config("goal-nan", "goal NaN", "task.goal[0]", **{"task.goal": [float("nan"), 1.0]}),
    _config("goal-inf", "goal inf", "task.goal[1]", **{"task.goal": [-1.0, float("inf")]}),
    _config("goal-at-start", "goal inside the start radius", "goal_radius",
            **{"task.goal": [0.2, 0.1]}),
    _config("goal-unreachable", "goal unreachable by the step cap", "max_steps",
            **{"task.goal": [-30.0, 30.0]}),
    _config("link-0", "robot.link_length = 0", "link_length", **{"robot.link_length": 0.0}),
    _config("link-neg", "robot.link_length < 0", "link_length", **{"robot.link_length": -0.2}),
    _config("radius-0", "robot.radius = 0", "radius", **{"robot.radius": 0.0}),
    _config("radius-half", "robot.radius ≥ link_length/2", "link_length/2",
            **{"robot.radius": 0.1}),
    _config("mass-0", "robot.mass = 0", "mass", **{"robot.mass": 0.0}),
    _config("limit-0", "robot.joint_limit_deg = 0", "joint_limit_deg",
            **{"robot.joint_limit_deg": 0.0}),
    _config("limit-180", "robot.joint_limit_deg = 180", "joint_limit_deg",
            **{"robot.joint_limit_deg": 180.0}),
    _config("task-limit-0", "task.joint_limit_deg = 0", "task.joint_limit_deg",
            **{"task.joint_limit_deg": 0}),
    _config("task-limit-180", "task.joint_limit_deg = 180", "task.joint_limit_deg",
            **{"task.joint_limit_deg": 180}),
    _config("task-limit-past-robot", "task.joint_limit_deg past the robot's", "robot's joint limit",
            **{"task.joint_limit_deg": 30}),
    _config("edges-not-increasing", "bin edges not increasing", "strictly increasing",
            **{"encoding.distance_edges": [0.0, 1.0, 0.5, 1.5, 2.0, 2.5]}),
    _config("regions-disagree", "region count ≠ edges", "encoding.distance_regions",
            **{"encoding.distance_regions": 5}),
    _config("friction-unknown", "unknown friction model", "friction",
            **{"physics.friction": "ice"}),
    _config("backend-unknown", "unknown backend", "backend", backend="gpu"),
    Case("cache-native", "--backend cached with native friction", _train("--backend", "cached"),
         {"bad.toml": tiny_toml(**{"physics.friction": "native"})}, expect="--backend continuous"),
    _config("key-typo", "unknown key (typo)", "did you mean 'trials'",
            **{"learning.trials": None, "learning.trails": 5}),
    _config("section-typo", "unknown section (typo)", "did you mean 'robot'",
            robt={"units": 2}),
    Case("config-missing", "config file missing", _train(), expect="does not exist"),
    Case("config-not-toml", "config file not TOML", _train(),
         {"bad.toml": "[robot\nunits = 2\n"}, expect="not valid TOML"),
    Case("config-type", "config value of the wrong type", _train(),
         {"bad.toml": tiny_toml(**{"task.goal": "far"})}, expect="task.goal"),
    # -- sizes that make the work unbounded (one control step must stay bounded) ---------
    _config("hz-huge", "physics.hz = 1e9 (years per step)", "hz: expected <= 10000",
            **{"physics.hz": 1e9}),
    _config("iterations-huge", "physics.solver_iterations = 10^6", "solver_iterations",
            **{"physics.solver_iterations": 1_000_000}),
    _config("control-dt-huge", "physics.control_dt = 1e6 s", "control_dt",
            **{"physics.control_dt": 1e6}),
    _config("settle-huge", "physics.settle_duration = 1e6 s", "settle_duration",
            **{"physics.settle_duration": 1e6}),
    # -- unit URDF -----------------------------------------------------------------------
    _config("unit-missing-config", "robot.unit_urdf missing", "does not exist",
            **{"robot.unit_urdf": "nowhere.urdf"}),
    *(
        Case(f"unit-{key.replace(' ', '-')}-config", f"robot.unit_urdf {key}", _train(),
             {"bad.toml": tiny_toml(**{"robot.unit_urdf": "unit.urdf"}),
              "unit.urdf": edit(_unit_text())}, expect="unit.urdf")
        for key, edit in UNIT_VARIANTS.items()
    ),
    # -- generate ------------------------------------------------------------------------
    _generate("gen-units-0", "generate: units 0", "--units", "--units", "0"),
    _generate("gen-units-huge", "generate: units 10^9", "argument --units: expected at most",
              "--units", HUGE),
    _generate("gen-link", "generate: link length ≤ 2 × radius", "link_length/2",
              "--units", "2", "--link-length", "0.05"),
    _generate("gen-radius", "generate: radius ≥ link_length/2", "radius",
              "--units", "2", "--radius", "0.1"),
    _generate("gen-radius-neg", "generate: radius ≤ 0", "--radius",
              "--units", "2", "--radius", "-0.01"),
    _generate("gen-mass", "generate: mass ≤ 0", "--mass", "--units", "2", "--mass", "0"),
    _generate("gen-limit-0", "generate: joint limit ≤ 0", "--joint-limit",
              "--units", "2", "--joint-limit", "0"),
    _generate("gen-limit-180", "generate: joint limit ≥ 180°", "joint_limit_deg",
              "--units", "2", "--joint-limit", "180"),
    _generate("gen-unit-missing", "generate: unit URDF missing", "does not exist",
              "--units", "2", "--unit", "nowhere.urdf"),
    *(
        _generate(f"gen-unit-{key.replace(' ', '-')}", f"generate: unit URDF {key}", "unit.urdf",
                  "--units", "2", "--unit", "unit.urdf", files={"unit.urdf": edit(_unit_text())})
        for key, edit in UNIT_VARIANTS.items()
    ),
    Case("gen-out-unwritable", "generate: --out cannot be created", ("generate", "--units",
         "2", "--out", f"{UNWRITABLE}/snake.urdf"), expect="cannot write"),
    Case("gen-out-dir", "generate: --out is a directory", ("generate", "--units", "2",
         "--out", "adir"), {"adir/keep": ""}, expect="Is a directory"),
    # -- rollout -------------------------------------------------------------------------
    Case("actions-char", "rollout: action string with 'x'", ("rollout", "--units", "3",
         "--actions", "+x-"), expect="'+' and '-'"),
    Case("actions-unicode", "rollout: typographic minus '−'", ("rollout", "--units", "3",
         "--actions", "+−"), expect="'+' and '-'"),
    Case("actions-limit", "rollout: action beyond the joint limit", ("rollout", "--units", "3",
         "--actions", "++++++"), expect="±25° limit"),
    Case("rollout-hz-huge", "rollout: --hz 1e9", ("rollout", "--units", "2", "--actions", "+",
         "--hz", "1e9"), expect="hz: expected <= 10000"),
    Case("rollout-units-huge", "rollout: --units 10^9", ("rollout", "--units", HUGE,
         "--actions", "+"), expect="argument --units: expected at most"),
    # -- markov-check and spaces ---------------------------------------------------------
    Case("markov-units-huge", "markov-check: --units 10^9", ("markov-check", "--units", HUGE,
         "--past", "1"), expect="argument --units: expected at most"),
    Case("markov-past-huge", "markov-check: --past 10^9 (its size estimate allocated masks "
         "per step of memory)", ("markov-check", "--units", "3", "--past", HUGE),
         expect="max(P, N - 1) <= 64"),
    Case("markov-samples-huge", "markov-check: --samples 10^9", ("markov-check", "--units", "6",
         "--past", "1", "--initial", "random", "--samples", HUGE),
         expect="at most 20,000,000 random starts"),
    Case("spaces-units-huge", "spaces: --units 10^9", ("spaces", "--units", HUGE),
         expect="units: expected at most 1000"),
    Case("rollout-gif-unwritable", "rollout: --gif cannot be created", ("rollout", "--units",
         "2", "--actions", "+", "--cache-dir", CACHE, "--gif", f"{UNWRITABLE}/r.gif"),
         expect="cannot write"),
    # -- sweep ---------------------------------------------------------------------------
    _sweep("sweep-units-0", "sweep: --units 0", "sweep units", "--out", "sweep", "--units",
           "0"),
    _sweep("sweep-past-neg", "sweep: --past -1", "sweep past", "--out", "sweep", "--past",
           "-1"),
    _sweep("sweep-range", "sweep: --units 5..3 (empty range)", "--units", "--out", "sweep",
           "--units", "5..3"),
    _sweep("sweep-seeds-0", "sweep: --seeds 0", "--seeds", "--out", "sweep", "--seeds", "0"),
    _sweep("sweep-jobs-huge", "sweep: --jobs 1000000 on the local executor", "--jobs",
           "--out", "sweep", "--jobs", "1000000"),
    _sweep("sweep-jobs-huge-ray", "sweep: --jobs 10^9 with --executor ray (a local Ray of a "
           "billion CPUs; the pre-fill's processes)", "4 per core", "--out", "sweep", "--jobs",
           HUGE, "--executor", "ray"),
    _sweep("sweep-ray-down", "sweep: --executor ray --address 127.0.0.1:1 (it pre-filled and "
           "wrote sweep.json, then ray.init hung)", f"--address {RAY_DOWN}: no Ray cluster",
           "--out", "sweep", "--executor", "ray", "--address", RAY_DOWN),
    _sweep("sweep-units-huge", "sweep: --units 10^9", "sweep units: expected at most 1000",
           "--out", "sweep", "--units", HUGE),
    _sweep("sweep-past-huge", "sweep: --past 10^9", "must fit int64", "--out", "sweep",
           "--past", HUGE),
    _sweep("sweep-seeds-huge", "sweep: --seeds 10^9", "argument --seeds: expected at most "
           "100,000", "--out", "sweep", "--seeds", HUGE),
    _sweep("sweep-trials-huge", "sweep: --trials 10^9", "argument --trials: expected at most",
           "--out", "sweep", "--trials", HUGE),
    _sweep("sweep-aliasing-huge", "sweep: --aliasing-episodes 10^9 (after every cell)",
           "argument --aliasing-episodes: expected at most", "--out", "sweep",
           "--aliasing-episodes", HUGE),
    _sweep("sweep-config", "sweep: config with physics.hz = 1e9", "hz: expected <= 10000",
           "--out", "sweep", "--config", "bad.toml",
           files={"bad.toml": tiny_toml(**{"physics.hz": 1e9})}),
    _sweep("sweep-out-unwritable", "sweep: --out cannot be created (cold cache)",
           "cannot write", "--out", f"{UNWRITABLE}/sweep"),
    _sweep("sweep-out-file", "sweep: --out is a file", "is a file", "--out", "afile",
           files={"afile": "x"}),
    # -- cache ---------------------------------------------------------------------------
    Case("cache-fill-unwritable", "cache fill: --cache-dir cannot be created", ("cache", "fill",
         "--units", "2", "--cache-dir", f"{UNWRITABLE}/cache"), expect="cannot write"),
    Case("cache-fill-jobs", "cache fill: --jobs 1000000", ("cache", "fill", "--units", "2",
         "--cache-dir", CACHE, "--jobs", "1000000"), expect="4 per core"),
    Case("cache-fill-config", "cache fill: config with physics.hz = 1e9", ("cache", "fill",
         "--config", "bad.toml", "--cache-dir", CACHE),
         {"bad.toml": tiny_toml(**{"physics.hz": 1e9})}, expect="hz: expected <= 10000"),
    Case("cache-fill-units-huge", "cache fill: --units 10^9", ("cache", "fill", "--units", HUGE,
         "--cache-dir", CACHE), expect="argument --units: expected at most"),
    Case("cache-info-units-huge", "cache info: --units 10^9", ("cache", "info", "--units", HUGE,
         "--cache-dir", CACHE), expect="argument --units: expected at most"),
    Case("cache-fill-shard-huge", "cache fill: --shard-size 10^9", ("cache", "fill", "--units",
         "2", "--cache-dir", CACHE, "--shard-size", HUGE),
         expect="argument --shard-size: expected at most 1,000,000"),
    Case("cache-fill-ray-down", "cache fill: --executor ray --address 127.0.0.1:1 (nothing "
         "listens; ray.init retried it without end, and Ctrl-C did not stop it)", ("cache",
         "fill", "--units", "5", "--cache-dir", CACHE, "--executor", "ray", "--address",
         RAY_DOWN), expect=f"--address {RAY_DOWN}: no Ray cluster answers there within 5 s"),
    Case("cache-info-file", "cache info: --cache-dir is a file", ("cache", "info", "--units",
         "2", "--cache-dir", "afile"), {"afile": "x"}, expect="is a file"),
    Case("cache-info-native", "cache info: native friction has no cache", ("cache", "info",
         "--config", "bad.toml", "--cache-dir", CACHE),
         {"bad.toml": tiny_toml(**{"physics.friction": "native"})}, expect="--backend continuous"),
    # -- baselines -----------------------------------------------------------------------
    Case("baselines-out-unwritable", "baselines: --out cannot be created", ("baselines",
         "--units", "2", "--trials", "5", "--cache-dir", CACHE, "--out",
         f"{UNWRITABLE}/b"), expect="cannot write"),
    Case("baselines-whole-body-9", "baselines: --whole-body-units 9 (table too large)",
         ("baselines", "--units", "2", "--trials", "5", "--cache-dir", CACHE, "--out", "b",
          "--whole-body-units", "9"), expect="--whole-body-units"),
    Case("baselines-units-huge", "baselines: --units 10^9", ("baselines", "--units", HUGE,
         "--trials", "5", "--cache-dir", CACHE, "--out", "b"),
         expect="argument --units: expected at most"),
    Case("baselines-trials-huge", "baselines: --trials 10^9", ("baselines", "--units", "2",
         "--trials", HUGE, "--cache-dir", CACHE, "--out", "b"),
         expect="argument --trials: expected at most"),
    Case("baselines-whole-body-trials-huge", "baselines: --whole-body-trials 10^9",
         ("baselines", "--units", "2", "--trials", "5", "--whole-body-trials", HUGE,
          "--cache-dir", CACHE, "--out", "b"), expect="argument --whole-body-trials"),
    # -- run directories -----------------------------------------------------------------
    Case("out-unwritable", "--out cannot be created (cold cache: refused before the fill)",
         (*_train()[:4], f"{UNWRITABLE}/run", "--cache-dir", CACHE),
         {"bad.toml": tiny_toml()}, expect="cannot write"),
    Case("out-proc", "--out where even root cannot write, though os.access says it can "
         "(cold cache: refused before the fill)", (*_train()[:4], f"{NO_MKDIR}/run",
         "--cache-dir", CACHE), {"bad.toml": tiny_toml()}, expect="No such file or directory"),
    Case("cache-dir-unwritable", "--cache-dir cannot be created",
         (*_train()[:6], f"{UNWRITABLE}/cache"), {"bad.toml": tiny_toml()},
         expect="cannot write"),
    Case("run-exists", "run directory exists, no --resume",
         ("train", "--config", "bad.toml", "--out", RUN, "--cache-dir", CACHE),
         {"bad.toml": tiny_toml()}, needs_run=True, expect="--resume"),
    Case("out-is-file", "--out is a file", (*_train()[:4], "afile", "--cache-dir", CACHE),
         {"bad.toml": tiny_toml(), "afile": "x"}, expect="is a file"),
    Case("out-under-file", "--out lies under a file",
         (*_train()[:4], "afile/run", "--cache-dir", CACHE),
         {"bad.toml": tiny_toml(), "afile": "x"}, expect="('afile' is a file)"),
    Case("cache-dir-file", "--cache-dir is a file", (*_train()[:6], "afile"),
         {"bad.toml": tiny_toml(), "afile": "x"}, expect="--cache-dir"),
    Case("resume-no-run", "--resume, directory missing",
         ("train", "--config", "bad.toml", "--out", "elsewhere", "--cache-dir", CACHE,
          "--resume"), {"bad.toml": tiny_toml()}, expect="checkpoint.sbc"),
    _resume("resume-no-checkpoint", "--resume, no checkpoint", "checkpoint.sbc",
            damage=("checkpoint.sbc", lambda p: p.unlink())),
    _resume("resume-flag-differs", "--resume with a different --past", "encoding.past",
            "--past", "2"),
    Case("resume-config-differs", "--resume with a different config file",
         ("train", "--config", "other.toml", "--out", RUN, "--cache-dir", CACHE, "--resume"),
         {"other.toml": tiny_toml(**{"learning.alpha": 0.3, "task.max_steps": 30})},
         needs_run=True, expect="learning.alpha, task.max_steps"),
    # -- corrupted files -----------------------------------------------------------------
    _resume("resume-truncated", "--resume, checkpoint.sbc truncated", "truncated",
            damage=("checkpoint.sbc", _truncate)),
    _resume("resume-bitflip", "--resume, checkpoint.sbc bit-flipped", "checksum",
            damage=("checkpoint.sbc", _flip_bit)),
    Case("evaluate-qtable-truncated", "evaluate, qtable.npz truncated",
         ("evaluate", "--run", RUN, "--cache-dir", CACHE), needs_run=True,
         damage=("qtable.npz", _truncate), expect="qtable.npz"),
    Case("evaluate-qtable-bitflip", "evaluate, qtable.npz bit-flipped",
         ("evaluate", "--run", RUN, "--cache-dir", CACHE), needs_run=True,
         damage=("qtable.npz", _flip_bit), expect="checksum"),
    Case("evaluate-gif-unwritable", "evaluate, --gif cannot be created",
         ("evaluate", "--run", RUN, "--cache-dir", CACHE, "--gif", f"{UNWRITABLE}/g.gif"),
         needs_run=True, expect="cannot write"),
    Case("evaluate-units-huge", "evaluate: --units 10^9 (transfer to a billion-joint body)",
         ("evaluate", "--run", RUN, "--cache-dir", CACHE, "--units", HUGE), needs_run=True,
         expect="argument --units: expected at most"),
    Case("evaluate-episodes-huge", "evaluate: --stochastic --episodes 10^9",
         ("evaluate", "--run", RUN, "--cache-dir", CACHE, "--stochastic", "--episodes", HUGE),
         needs_run=True, expect="argument --episodes: expected at most"),
    Case("evaluate-not-a-run", "evaluate, not a run directory",
         ("evaluate", "--run", "nothing", "--cache-dir", CACHE), expect="not a run directory"),
)  # fmt: skip


def prepare_run(folder: Path) -> Path:
    """A finished tiny run in ``folder/run`` with its filled cache in ``folder/cache``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.toml").write_text(tiny_toml(), encoding="utf-8")
    argv = ["train", "--config", "tiny.toml", "--out", RUN, "--cache-dir", CACHE, "--jobs", "1"]
    err = io.StringIO()
    with (
        _inside(folder),
        contextlib.redirect_stderr(err),
        contextlib.redirect_stdout(io.StringIO()),
    ):
        code = main(argv)
    if code != 0:
        raise RuntimeError(f"tiny run failed ({code}): {err.getvalue()}")
    (folder / "tiny.toml").unlink()
    return folder


@contextlib.contextmanager
def _inside(folder: Path) -> Iterator[None]:
    previous = Path.cwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(previous)


def set_up(case: Case, folder: Path, prepared: Path | None) -> None:
    """Write the case's inputs into ``folder`` (the finished run from ``prepared``)."""
    for name, text in case.files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(text, encoding="utf-8")
    if case.needs_run:
        if prepared is None:
            raise ValueError(f"case {case.name!r} needs a prepared run")
        shutil.copytree(prepared / RUN, folder / RUN)
        shutil.copytree(prepared / CACHE, folder / CACHE)
    if case.damage is not None:
        name, damage = case.damage
        damage(folder / RUN / name)


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path under ``folder`` with its bytes (``None`` for folders)."""
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }


def run_case(case: Case, folder: Path) -> tuple[int, str, str]:
    """Run one case in-process inside ``folder``: ``(exit code, stdout, stderr)``."""
    return run_argv(case.argv, folder)


def run_argv(argv: Sequence[str], folder: Path) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with _inside(folder), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as exc:  # argparse usage errors, --help
            code = int(exc.code or 0)
    return code, out.getvalue(), err.getvalue()


def run_process(case: Case, folder: Path) -> tuple[int, str, str]:
    """Run one case as a real ``python -m training.cli`` process inside ``folder``."""
    return process_argv(case.argv, folder)


def process_argv(argv: Sequence[str], folder: Path) -> tuple[int, str, str]:
    result = subprocess.run(
        [sys.executable, "-m", "training.cli", *argv],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=120,
        env=_process_env(),
    )
    return result.returncode, result.stdout, result.stderr


def _process_env() -> dict[str, str]:
    """The environment of a real process: this checkout first on the path (an installed
    copy elsewhere, such as another worktree's editable install, must not answer)."""
    paths = [str(Path(__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in paths if p)}
