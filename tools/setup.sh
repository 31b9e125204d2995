#!/usr/bin/env bash
# First README command: install the Debian dependencies (as root, or through sudo), build the
# release preset, and run the main job on the embedded default study into runs/default/ (a rerun
# of this script replaces that folder's earlier run: --overwrite).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake --preset release
cmake --build --preset release -j "$(nproc)"
./build/release/cellspread run --out runs/default --overwrite
echo "setup: done. Next: bash tools/test.sh (the whole test suite); see README.md."
