#!/usr/bin/env bash
# The budget-matched p >= N-1 study (docs/results.md#the-budget-matched-study), stage by stage.
#
#   benchmarks/matched_study.sh [STAGE ...]     (default: every stage, in this order)
#
# Stages: fill n9 n11 n13 n15 n15cap pybullet9 pybullet11 pybullet13 fixed13 fixed15 fixedlow
# cap2m report
# (n15cap: N = 15, p = 14..15 again with the cap at 1,000,000 trials, into OUT/n15_cap1m;
# fixedlow: the fixed goal at N = 13, 15 below p = N - 4; cap2m: every group a lower cap
# decided, and p = N + 1 at N = 13 (fixed goal) and 15, with the cap at 2,000,000, into
# OUT/cap2m; report takes cap2m's groups over n15_cap1m's over the study's).
# Each stage is one resumable sweep: rerun a stage and it skips its finished cells; a
# killed stage loses only the cells that were running.  Each prints its wall time and load.
# OUT (default runs/matched) holds study/ (reduced engine) and pybullet/ (the engine check).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-runs/matched}
C=training/configs/matched_study.toml
P=training/configs/matched_study_pybullet.toml
common=(--seeds 5 --encodings paper,exact --trials 400000 --budget plateau --jobs 2 --no-plots)
stamp() { echo "stage $1: $(( $(date +%s) - $2 )) s, load $(cut -d' ' -f1-3 /proc/loadavg)"; }
stage() {
    local t0; t0=$(date +%s)
    case $1 in
        fill) for n in 11 13 15; do snake-bullet cache fill --config $C --units $n --jobs 2; done ;;
        n9) snake-bullet sweep --config $C "${common[@]}" --past matched --units 9 --goals body --out "$OUT/study" ;;
        n11) snake-bullet sweep --config $C "${common[@]}" --past matched --units 11 --goals body,fixed --out "$OUT/study" ;;
        n13) snake-bullet sweep --config $C "${common[@]}" --past matched --units 13 --goals body --out "$OUT/study" ;;
        n15) snake-bullet sweep --config $C "${common[@]}" --past 7..15 --units 15 --goals body --out "$OUT/study" ;;
        n15cap) snake-bullet sweep --config $C "${common[@]/400000/1000000}" --past 14..15 --units 15 --goals body --out "$OUT/n15_cap1m" ;;
        pybullet9) snake-bullet sweep --config $P "${common[@]}" --past 6..10 --units 9 --goals body --out "$OUT/pybullet" ;;
        pybullet11) snake-bullet sweep --config $P "${common[@]}" --past 8..12 --units 11 --goals body --out "$OUT/pybullet" ;;
        pybullet13) snake-bullet sweep --config $P "${common[@]}" --past 10..14 --units 13 --goals body --out "$OUT/pybullet" ;;
        fixed13) snake-bullet sweep --config $C "${common[@]}" --past 9..13 --units 13 --goals fixed --out "$OUT/study" ;;
        fixed15) snake-bullet sweep --config $C "${common[@]}" --past 11..15 --units 15 --goals fixed --out "$OUT/study" ;;
        fixedlow)
            snake-bullet sweep --config $C "${common[@]}" --past 6..8 --units 13 --goals fixed --out "$OUT/study"
            snake-bullet sweep --config $C "${common[@]}" --past 7..10 --units 15 --goals fixed --out "$OUT/study" ;;
        cap2m)
            snake-bullet sweep --config $C "${common[@]/400000/2000000}" --past 14 --units 13 --goals body,fixed --out "$OUT/cap2m"
            snake-bullet sweep --config $C "${common[@]/400000/2000000}" --past 15..16 --units 15 --goals body --out "$OUT/cap2m"
            snake-bullet sweep --config $C "${common[@]/400000/2000000}" --past 14..16 --units 15 --goals fixed --out "$OUT/cap2m" ;;
        report)
            snake-bullet report matched "$OUT/study/results.csv" --replace "$OUT/n15_cap1m/results.csv" \
                --replace "$OUT/cap2m/results.csv" --figures docs/figures
            snake-bullet report matched "$OUT/study/results.csv" --compare "$OUT/pybullet/results.csv" ;;
        *) echo "matched_study.sh: unknown stage '$1'" >&2; exit 2 ;;
    esac
    stamp "$1" "$t0" >&2
}
for s in "${@:-fill n9 n11 n13 n15 n15cap pybullet9 pybullet11 pybullet13 fixed13 fixed15 fixedlow cap2m report}"; do
    for one in $s; do stage "$one"; done
done
