#!/usr/bin/env bash
# The main job on a fresh machine: install what is missing, build, run scene1 on all cores.
# Usage: scripts/main.sh [extra 'hmcrad run' flags, e.g. --photons 2000000]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh release
# The Python package of this checkout on Debian's python3 path (a .pth file naming python/), so that
# `python3 -c "import hmcrad"` works; a hmcrad.pth that names another folder is left as it is.
site=$(/usr/bin/python3 -c "import sysconfig; print(sysconfig.get_path('purelib'))")
if [[ ! -e $site/hmcrad.pth ]]; then
  mkdir -p "$site" && echo "$(pwd)/python" > "$site/hmcrad.pth"
  echo "main: python3 imports hmcrad from $(pwd)/python ($site/hmcrad.pth)" >&2
elif [[ $(cat "$site/hmcrad.pth") != "$(pwd)/python" ]]; then
  echo "main: $site/hmcrad.pth names $(cat "$site/hmcrad.pth"), left as it is" >&2
fi
source scripts/mpi-env.sh
mkdir -p results
ranks=$(nproc)
echo "main: running config/scene1.toml on $ranks ranks" >&2
if [[ -e results/scene1.h5 ]]; then  # kept under the first free name: no earlier result is replaced
  keep=results/scene1.previous.h5 k=1
  while [[ -e $keep ]]; do keep=results/scene1.previous-$((++k)).h5; done
  mv results/scene1.h5 "$keep"
  echo "main: kept the previous result as $keep" >&2
fi
mpirun -np "$ranks" build/release/hmcrad run config/scene1.toml --out results/scene1.h5 "$@"
echo "main: results in $(pwd)/results/scene1.h5 (layout: docs/results-format.md)"
