#!/usr/bin/env bash
# Installs the Debian 12 packages hmcrad needs, only those missing (fast when all are there), and the
# npm packages of viewer/package.json (three.js, compiled into `hmcrad view`; with --test also the glTF
# validator).
# Usage: scripts/install-deps.sh [--test]   (--test adds what the test suite needs: Slurm, munge,
# assimp's test models, chromium, pip and venv for `pip install ./python`, clang and libFuzzer)
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(cmake ninja-build g++ pkg-config libembree-dev libopenmpi-dev openmpi-bin libhdf5-dev hdf5-tools
          libopenexr-dev libcereal-dev libgtest-dev librandom123-dev libtomlplusplus-dev libcli11-dev libpng-dev
          libassimp-dev libssl-dev
          time python3-matplotlib python3-h5py python3-numpy python3-pytest help2man)
if [[ "${1:-}" == "--test" ]]; then packages+=(slurm-wlm munge assimp-testmodels chromium python3-venv python3-pip clang-14 libfuzzer-14-dev); fi
# npm may come with a nodejs from elsewhere; Debian's only when there is none.
command -v npm >/dev/null || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} > 0)); then
  echo "install-deps: installing ${missing[*]}" >&2
  if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; else SUDO=; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The exact versions of viewer/package-lock.json.
need=(viewer/node_modules/three/build/three.min.js)
if [[ "${1:-}" == "--test" ]]; then need+=(viewer/node_modules/gltf-validator/package.json); fi
for f in "${need[@]}"; do
  if [[ ! -e $f ]]; then
    echo "install-deps: npm ci in viewer/" >&2
    npm ci --prefix viewer --no-audit --no-fund --loglevel=error >/dev/null
    break
  fi
done
