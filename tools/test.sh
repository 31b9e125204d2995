#!/usr/bin/env bash
# Second README command (and what CI runs after the installer): build the release preset and
# run the whole CTest suite (labels: unit, verification, reliability, slurm). Extra arguments go
# to ctest, e.g.
#   bash tools/test.sh -L verification
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset release
cmake --build --preset release -j "$(nproc)"
ctest --preset release "$@"
