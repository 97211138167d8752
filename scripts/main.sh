#!/usr/bin/env bash
# The main job on a fresh machine: install what is missing, build, run scene1 on all cores.
# Usage: scripts/main.sh [extra 'hmcrad run' flags, e.g. --photons 2000000]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh release
source scripts/mpi-env.sh
mkdir -p results
ranks=$(nproc)
echo "main: running config/scene1.toml on $ranks ranks" >&2
if [[ -e results/scene1.h5 ]]; then
  mv results/scene1.h5 results/scene1.previous.h5
  echo "main: kept the previous result as results/scene1.previous.h5" >&2
fi
mpirun -np "$ranks" build/release/hmcrad run config/scene1.toml --out results/scene1.h5 "$@"
echo "main: results in $(pwd)/results/scene1.h5 (layout: docs/results-format.md)"
