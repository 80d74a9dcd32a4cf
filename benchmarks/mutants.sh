#!/usr/bin/env bash
# Mutation testing of the core modules with mutmut 3 (a benchmark, not a CI step).
#
#   benchmarks/mutants.sh [MODULE ...]     # default: every module in the map below
#   MUTANTS_OUT=dir MUTANTS_TIMEOUT=s BUDGET_PY=path benchmarks/mutants.sh
#
# Each module runs on its own: the tree (tracked and untracked, not ignored files) is copied
# to a scratch folder, [tool.mutmut] there gets only_mutate = the module and
# pytest_add_cli_args_test_selection = the test files of the map, and `mutmut run` runs
# niced, one child at a time, under a timeout.  mutmut then narrows further by itself: each
# mutant runs only the selected tests that called its function in the stats run.  A line
# per module (killed, survived, no tests, timeout, ... of its mutants) is appended to
# $MUTANTS_OUT/summary.tsv, and each module's survivors to $MUTANTS_OUT/<module>.survivors.
#
# numba's on-disk cache.  mutmut 3 does not rewrite a file per mutant: it rewrites every
# function of the module once into a trampoline that picks the original or a mutant from
# $MUTANT_UNDER_TEST at call time, and it leaves decorated functions (every @njit kernel)
# and module constants alone.  So no compiled function's source ever differs between
# mutants, and a cache entry compiled in one mutant's child is the right code for every
# other.  What can be stale is a cache from another version of the tree, so each module's
# run gets a fresh NUMBA_CACHE_DIR, removed afterwards.  The same fact is a limit: the
# compiled bodies themselves (kernel.run_kernel, _distance_region, ...) get no mutants
# from mutmut; the kernel's Python half (CompiledLoop, distance_keys, direction_keys) does.
# NUMBA_DISABLE_JIT=1 would not change that (the decorators are still there when mutmut
# reads the source), and the kernel's bit-for-bit tests check the compiled code against
# the readable loop, so it keeps its JIT here.  The compiled lines the hand audits found
# have their own tests (tests/test_goal_radius_exact.py, tests/test_kernel.py).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUT=${MUTANTS_OUT:-$ROOT/runs/mutants}
# Wall-clock limit (s) per module's mutmut run.
TIMEOUT=${MUTANTS_TIMEOUT:-3600}
# The budget rule (overridable: BUDGET_PY=...).
BUDGET_PY=${BUDGET_PY:-training/study/sweep/budget.py}

# module path -> the test files that cover it (space-separated).
declare -A TESTS=(
    [training/learner/task.py]="tests/test_task_table.py tests/test_goal_radius_exact.py tests/test_trainer.py tests/test_env.py tests/test_metrics.py"
    [snake_bullet/sim/engines.py]="tests/test_engine_seam_edges.py tests/test_engine_registry.py tests/test_engine_start.py tests/test_engine_seam.py tests/test_provenance.py"
    [snake_bullet/sim/body.py]="tests/test_body_edges.py tests/test_engine_start.py tests/test_engine_registry.py"
    [$BUDGET_PY]="tests/test_budget.py tests/test_budget_edges.py"
    [snake_bullet/propagation.py]="tests/test_propagation_edges.py tests/test_propagation.py tests/test_markov.py tests/test_one_home.py"
    [snake_bullet/cache/store.py]="tests/test_primitives.py tests/test_cache_manage.py tests/test_reliability.py tests/test_fill.py"
    [snake_bullet/cache/memo.py]="tests/test_primitives.py tests/test_urdf_memo.py tests/test_reliability.py tests/test_fill.py tests/test_cache_manage.py"
    [snake_bullet/cache/sources.py]="tests/test_primitives.py tests/test_cache_manage.py tests/test_fill.py"
    [training/learner/encoding.py]="tests/test_encoding.py tests/test_kernel_shortcuts.py tests/test_properties.py tests/test_qtable.py"
    [training/learner/assembly.py]="tests/test_trainer.py tests/test_env.py tests/test_one_home.py tests/test_baselines.py"
    [training/learner/kernel.py]="tests/test_kernel.py tests/test_goal_radius_exact.py tests/test_kernel_shortcuts.py"
    [training/learner/trainer.py]="tests/test_trainer.py tests/test_kill_resume.py tests/test_run_checked.py"
    [training/run.py]="tests/test_kill_resume.py tests/test_run_checked.py tests/test_train_cli.py"
)
# The default order: the smallest and most valuable first.
ORDER=(
    training/learner/task.py snake_bullet/sim/body.py snake_bullet/sim/engines.py "$BUDGET_PY"
    snake_bullet/propagation.py snake_bullet/cache/store.py snake_bullet/cache/sources.py
    snake_bullet/cache/memo.py training/learner/encoding.py training/learner/assembly.py
    training/learner/kernel.py training/learner/trainer.py training/run.py
)
[ $# -gt 0 ] && ORDER=("$@")

command -v mutmut >/dev/null || { echo "mutants.sh: mutmut is not installed (pip install 'snake-bullet[dev]')" >&2; exit 2; }
for module in "${ORDER[@]}"; do
    [ -n "${TESTS[$module]:-}" ] || { echo "mutants.sh: no tests mapped for $module" >&2; exit 2; }
    [ -f "$ROOT/$module" ] || { echo "mutants.sh: no such module: $module" >&2; exit 2; }
done

mkdir -p "$OUT"
SCRATCH=$(mktemp -d)
NUMBA_DIR=""
cleanup() { rm -rf "$SCRATCH" ${NUMBA_DIR:+"$NUMBA_DIR"}; }
trap cleanup EXIT
trap 'exit 130' INT TERM  # so that the EXIT trap removes the scratch copies
unset DISPLAY

for module in "${ORDER[@]}"; do
    name=${module//\//.}
    work=$SCRATCH/$name
    mkdir -p "$work"
    (cd "$ROOT" && git ls-files -co --exclude-standard -z | tar --null -cf - -T -) | tar -xf - -C "$work"
    python - "$work/pyproject.toml" "$module" ${TESTS[$module]} <<'EOF'
import sys, tomllib, tomli_w
path, module, tests = sys.argv[1], sys.argv[2], sys.argv[3:]
data = tomllib.loads(open(path, encoding="utf-8").read())
data["tool"]["mutmut"].update(only_mutate=[module], pytest_add_cli_args_test_selection=tests)
open(path, "wb").write(tomli_w.dumps(data).encode())
EOF
    NUMBA_DIR=$(mktemp -d)
    start=$(date +%s)
    load0=$(cut -d' ' -f1 /proc/loadavg)
    rc=0
    (cd "$work" && env -u PYTHONPATH NUMBA_CACHE_DIR="$NUMBA_DIR" \
        timeout --signal=INT --kill-after=60 "$TIMEOUT" nice -n 10 mutmut run --max-children 1) \
        >"$OUT/$name.log" 2>&1 || rc=$?
    secs=$(( $(date +%s) - start ))
    (cd "$work" && env -u PYTHONPATH mutmut results --all true) >"$OUT/$name.results" 2>&1 || true
    python - "$OUT/$name.results" "$module" "$secs" "$rc" "$load0" "$(cut -d' ' -f1 /proc/loadavg)" \
        >>"$OUT/summary.tsv" <<'EOF'
import collections, sys
results, module, secs, rc, load0, load1 = sys.argv[1:]
counts = collections.Counter()
for line in open(results, encoding="utf-8"):
    if ": " in line and "__mutmut_" in line:
        counts[line.rsplit(": ", 1)[1].strip()] += 1
total = sum(counts.values())
killed = counts["killed"]
pct = f"{100 * killed / total:.1f}" if total else "-"
rest = " ".join(f"{k}={v}" for k, v in sorted(counts.items()) if k != "killed")
print(f"{module}\t{killed}/{total}\t{pct}%\t{rest}\t{secs}s\trc={rc}\tload {load0}->{load1}")
EOF
    : >"$OUT/$name.survivors"
    grep "__mutmut_" "$OUT/$name.results" | grep -v ": killed$\|: not checked$" | while read -r mutant status; do
        echo "## ${mutant%:} ($status)"
        (cd "$work" && env -u PYTHONPATH mutmut show "${mutant%:}" </dev/null) || true
    done >>"$OUT/$name.survivors" 2>&1 || true  # no survivor: the greps find nothing
    tail -n 1 "$OUT/summary.tsv"
    rm -rf "$NUMBA_DIR" "$work"
    NUMBA_DIR=""
done
