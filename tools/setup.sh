#!/usr/bin/env bash
# First README command: install the Debian dependencies (as root, or through sudo), build the
# release preset, run the main job (the embedded default study: Figs. 7-9 in seconds, the fast
# settings) into runs/default/ and draw its Fig. 9 into runs/default/figures/ (a rerun of this
# script replaces that folder's earlier run: --overwrite).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake --preset release
cmake --build --preset release -j "$(nproc)"
./build/release/cellspread run --out runs/default --overwrite
/usr/bin/python3 tools/plot_spreading.py runs/default/results.h5 runs/default/figures
echo "setup: done. Fig. 9 in runs/default/figures/, the run in runs/default/ (open results.xdmf in ParaView)."
echo "Next: bash tools/test.sh (the whole test suite); see README.md."
