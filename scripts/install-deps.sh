#!/usr/bin/env bash
# Installs the Debian 12 packages hmcrad needs, only those missing (fast when all are there).
# Usage: scripts/install-deps.sh [--test]   (--test adds what the test suite needs: Slurm, munge, assimp's test models, clang and libFuzzer)
set -euo pipefail
packages=(cmake ninja-build g++ pkg-config libembree-dev libopenmpi-dev openmpi-bin libhdf5-dev hdf5-tools
          libopenexr-dev libcereal-dev libgtest-dev librandom123-dev libtomlplusplus-dev libcli11-dev libpng-dev
          libassimp-dev libssl-dev
          time python3-matplotlib python3-h5py python3-numpy python3-pytest)
if [[ "${1:-}" == "--test" ]]; then packages+=(slurm-wlm munge assimp-testmodels clang-14 libfuzzer-14-dev); fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then exit 0; fi
echo "install-deps: installing ${missing[*]}" >&2
if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; else SUDO=; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
