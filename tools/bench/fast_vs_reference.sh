#!/usr/bin/env bash
# The fast-settings benchmark, both runs in one go on this machine: the reference run of
# the Figs. 7-9 scene (studies/fig7_9_reference.toml: paper meshes, all physics, to 0.8 t0)
# and the fast settings (studies/fig7_9_fast.toml), side by side, one thread each, then the
# comparison of A(t) at the Fig. 7 instants and of their costs (fast_vs_reference.py); then the
# fast settings once more alone, on one thread and on two (the machine otherwise idle).
#   bash tools/bench/fast_vs_reference.sh [OUT_DIR]     (default runs/fast_vs_reference)
# Needs the release build (build/release/cellspread). About 40 min wall on the 2-core machine
# of BENCHMARKS.md (the reference's length); the fast run finishes first. A rerun starts both
# runs afresh (a benchmark measures whole runs).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/fast_vs_reference}
bin=build/release/cellspread
[[ -x $bin ]] || { echo "fast_vs_reference: $bin not found: build the release preset first" >&2; exit 2; }
mkdir -p "$out"
rm -rf "$out"/{reference,fast,fast_alone,fast_2threads} "$out"/{reference,fast,fast_alone,fast_2threads}.{time,log}
# One thread each for the side-by-side pair (no team, so the wait policy plays no part). The
# two-thread run alone, on an otherwise idle machine, keeps libgomp's default (spinning) wait, as a
# user's run does: OMP_WAIT_POLICY=passive cost it 34.8 s against 22-24 s with the default
# (BENCHMARKS.md, "Threads").
export OMP_NUM_THREADS=1
run() {  # name study: bash's time writes "wall_s user_s" to OUT/name.time, the run's errors go to OUT/name.log
  local TIMEFORMAT='%R %U'
  { time "$bin" run "$2" -o "$out/$1" --quiet 2> "$out/$1.log"; } 2> "$out/$1.time"
}
run reference studies/fig7_9_reference.toml &
reference=$!
run fast studies/fig7_9_fast.toml &
fast=$!
status=0
wait "$fast" || status=$?
wait "$reference" || status=$?
# Then the fast settings alone (the machine otherwise idle): the wall a user sees, on one thread
# and on both cores.
run fast_alone studies/fig7_9_fast.toml || status=$?
OMP_NUM_THREADS=2 run fast_2threads studies/fig7_9_fast.toml || status=$?
/usr/bin/python3 tools/bench/fast_vs_reference.py "$out" || status=$?
exit "$status"
