#!/usr/bin/env bash
# Builds the libFuzzer targets (the `fuzz` preset: clang, -fsanitize=fuzzer,address,undefined)
# and runs each for a bounded time, starting from its seed corpus tests/fuzz/corpus/.
#   bash tools/fuzz.sh [SECONDS]     (default 60 s per target)
# New corpus entries go to build/fuzz/corpus/<target>/ (the seeds stay untouched); a crashing
# input is written to build/fuzz/artifacts/<target>/ and the script exits non-zero.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
targets=(fuzz_study)

cmake --preset fuzz
cmake --build --preset fuzz -j "$(nproc)"

status=0
for target in "${targets[@]}"; do
  corpus="build/fuzz/corpus/${target}"
  artifacts="build/fuzz/artifacts/${target}"
  mkdir -p "${corpus}" "${artifacts}"
  echo "fuzz: ${target} for ${seconds} s"
  if ! ASAN_OPTIONS="detect_leaks=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
      "build/fuzz/fuzz/${target}" -max_total_time="${seconds}" -timeout=25 -rss_limit_mb=2048 \
      -max_len=8192 -print_final_stats=1 -artifact_prefix="${artifacts}/" \
      "${corpus}" tests/fuzz/corpus; then
    echo "fuzz: ${target} FAILED: crashing input in ${artifacts}/" >&2
    status=1
  fi
done
exit "${status}"
