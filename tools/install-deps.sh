#!/usr/bin/env bash
# Installs cellspread's build and plot dependencies from Debian 12's own packages.
# Idempotent: when every package is already present it does nothing and exits 0.
# Must run as root (or through sudo) when something is missing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev        # fixed-size small-matrix algebra in every kernel
  libgsl-dev           # adaptive quadrature that verifies psi(s) (Eq. 10-11)
  libhdf5-dev          # results and checkpoints (HDF5 + XDMF)
  libcli11-dev         # the command line
  libtomlplusplus-dev  # study files: TOML with line numbers for every value
  libgtest-dev         # unit tests
  libbenchmark-dev     # kernel benchmarks
  libomp-dev clang     # OpenMP runtime for clang and the libFuzzer build
  python3-matplotlib python3-h5py python3-numpy   # plots, with Debian's /usr/bin/python3
  slurmctld slurmd slurm-client munge   # the SLURM tests: a one-node cluster (tools/slurm-cluster.sh)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "install-deps: missing ${missing[*]}; run this as root (su -c 'bash tools/install-deps.sh') or install sudo" >&2
    exit 2
  fi
  sudo_cmd=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
