"""Every bad input the CLI refuses, timed: the table of ``tests/bad_input_cases.py``.

``tests/test_reliability.py`` runs the same table (exit code 2, exactly one line on
stderr, no traceback, nothing in the folder created or changed).  This script prints
it as markdown for ``docs/reliability.md``::

    python benchmarks/bad_inputs.py > table.md                # in-process, ~10 s
    python benchmarks/bad_inputs.py --subprocess > table.md   # real processes, ~90 s

``--signals`` runs only :func:`sigterm_during_fill`: a real ``cache fill`` sent
SIGTERM once its first primitive is journaled (so part-way, whatever the machine's
speed) must exit 143 with at most one line and no leaked semaphores.

``--subprocess`` runs every case as ``python -m training.cli ...``, so the
stderr is exactly what a user sees (a C library printing to fd 2 would show).
It exits 1 if any case does not give exit code 2 and one line on stderr,
changes its folder, or takes more than ``--max-cpu-s`` (1) CPU seconds beyond a
reference workload run the same way first (``snake-bullet --help``: in a real
process, the interpreter and the CLI's imports).  The last line on stderr gives
the slowest case next to that reference, so it reads as a ratio on a machine whose
speed drifts.
"""

from __future__ import annotations

import argparse
import fnmatch
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import _cli
from bad_input_cases import (
    CACHE,
    CASES,
    UNWRITABLE,
    _process_env,
    prepare_run,
    process_argv,
    run_argv,
    run_case,
    run_process,
    set_up,
    snapshot,
)

from training.cli._types import positive_float


def cpu_seconds(subprocess_mode: bool) -> float:
    """CPU time so far of this process (in-process) or of its finished children."""
    if subprocess_mode:
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        return usage.ru_utime + usage.ru_stime
    return time.process_time()


def _cell(text: str) -> str:
    text = text.replace(UNWRITABLE, "UNWRITABLE")  # 256 characters, named in the doc
    return text.replace("|", "\\|").replace("`", "'")


#: A fill long enough to be interrupted in the middle: N = 7 on two worker processes, 550
#: primitives, about 30 s on a loaded 2-core machine; its first journaled primitive comes
#: after about 3 s, so the signal lands with most of the fill still to do.
SIGTERM_FILL = ("cache", "fill", "--units", "7", "--jobs", "2", "--cache-dir", CACHE)


def journaled_bytes(cache_dir: Path) -> int:
    """Record bytes in the primitive cache's journal so far (0 before the first record)."""
    for path in cache_dir.glob("*.journal"):
        raw = path.read_bytes()
        newline = raw.find(b"\n")  # the header line, then fixed-size records
        if newline >= 0:
            return len(raw) - newline - 1
    return 0


def sigterm_during_fill(folder: Path, limit_s: float = 120.0) -> tuple[bool, str]:
    """SIGTERM a real ``cache fill`` as soon as its first primitive is journaled.

    The signal is sent at a point the benchmark sees, not after a fixed delay (a quiet
    machine finished the old N = 5 fill in 2.2-2.7 s, before its 5 s signal), and only
    while the fill is still running; if it was not (it finished, or never journaled
    within ``limit_s``), the row fails and says so.  Passes with exit code 143, at most
    one line on stderr, and neither a traceback nor multiprocessing's leaked-semaphore
    warning.  Returns ``(ok, markdown row)``.
    """
    proc = subprocess.Popen(
        [sys.executable, "-m", "training.cli", *SIGTERM_FILL],
        cwd=folder,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=_process_env(),
    )
    start, signalled = time.perf_counter(), None
    while proc.poll() is None and time.perf_counter() - start < limit_s:
        if journaled_bytes(folder / CACHE) > 0:
            proc.send_signal(signal.SIGTERM)
            signalled = time.perf_counter() - start
            break
        time.sleep(0.01)
    if signalled is None and proc.poll() is None:
        proc.kill()
    _, err = proc.communicate(timeout=120)
    lines = [line for line in err.splitlines() if line.strip()]
    ok = (
        signalled is not None
        and proc.returncode == 143
        and len(lines) <= 1
        and "Traceback" not in err
        and "leaked" not in err
    )
    if signalled is None:
        shown = f"not signalled: the fill ended or journaled nothing within {limit_s:g} s"
    elif not lines:
        shown = "(nothing)"
    else:
        shown = lines[-1] if len(lines) == 1 else f"{len(lines)} lines, the last: {lines[-1]}"
    when = f"{signalled:.1f} s in" if signalled is not None else "never"
    command = " ".join(["snake-bullet", *SIGTERM_FILL])
    return ok, (
        f"| SIGTERM at the first journaled primitive ({when}) | `{command}` | "
        f"{proc.returncode}{'' if ok else ' **FAIL**'} | `{_cell(shown.strip())}` |"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _cli.parser(__doc__, __file__)
    parser.add_argument("--subprocess", action="store_true", help="one real process per case")
    parser.add_argument(
        "--max-cpu-s",
        type=positive_float,
        default=1.0,
        help="a case taking this many CPU seconds more than the reference fails (default 1)",
    )
    parser.add_argument(
        "--rows",
        help="only the cases whose name matches one of these comma-separated shell "
        "patterns, e.g. '*-huge*,*ray*'",
    )
    parser.add_argument(
        "--signals",
        action="store_true",
        help="only SIGTERM a real cache fill part-way (exit 143, no leaked semaphores)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    return _cli.main(build_parser(), _body, argv)


def _body(args: argparse.Namespace) -> int:
    if args.signals:
        with tempfile.TemporaryDirectory() as tmp:
            ok, row = sigterm_during_fill(Path(tmp))
        print("| signal | command | exit | stderr |\n|---|---|---|---|\n" + row)
        return 0 if ok else 1
    runner = run_process if args.subprocess else run_case
    failures = 0
    times: list[tuple[float, float, str]] = []
    rows = [
        "| bad input | command | exit | message (stderr, one line) | CPU-s | wall s |",
        "|---|---|---|---|---|---|",
    ]
    cases = [
        c
        for c in CASES
        if not args.rows or any(fnmatch.fnmatch(c.name, p) for p in args.rows.split(","))
    ]
    with tempfile.TemporaryDirectory() as tmp:
        prepared = prepare_run(Path(tmp) / "prepared")
        # The reference workload, timed the same way: parsing `--help` (imports included
        # in a real process), so a case's time reads as a ratio to it.
        (Path(tmp) / "reference").mkdir()
        cpu, wall = cpu_seconds(args.subprocess), time.perf_counter()
        (process_argv if args.subprocess else run_argv)(["--help"], Path(tmp) / "reference")
        reference = (cpu_seconds(args.subprocess) - cpu, time.perf_counter() - wall)
        for case in cases:
            folder = Path(tmp) / case.name
            folder.mkdir()
            set_up(case, folder, prepared if case.needs_run else None)
            before = snapshot(folder)
            cpu, wall = cpu_seconds(args.subprocess), time.perf_counter()
            try:
                code, out, err = runner(case, folder)
            except Exception as exc:  # a gap: report it instead of stopping the table
                code, out, err = -1, "", f"uncaught {type(exc).__name__}: {exc}\n"
            times.append(
                (cpu_seconds(args.subprocess) - cpu, time.perf_counter() - wall, case.name)
            )
            ok = (
                code == 2
                and out == ""
                and err.count("\n") == 1
                and case.expect in err
                and snapshot(folder) == before
                and times[-1][0] - reference[0] <= args.max_cpu_s
            )
            failures += not ok
            command = " ".join(["snake-bullet", *case.argv])
            rows.append(
                f"| {case.what} | `{_cell(command)}` | {code}{'' if ok else ' **FAIL**'} "
                f"| `{_cell(err.strip())}` | {times[-1][0]:.2f} | {times[-1][1]:.2f} |"
            )
    print("\n".join(rows))
    slow_cpu, slow_wall, slow_name = max(times)
    print(
        f"{len(cases)} cases; slowest {slow_name!r}: {slow_cpu:.2f} CPU-s, {slow_wall:.2f} s "
        f"wall; median {statistics.median(t[0] for t in times):.2f} CPU-s; reference "
        f"'snake-bullet --help': {reference[0]:.2f} CPU-s, {reference[1]:.2f} s wall "
        f"({'real processes' if args.subprocess else 'in-process'})",
        file=sys.stderr,
    )
    if failures:
        print(f"{failures} case(s) failed", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
