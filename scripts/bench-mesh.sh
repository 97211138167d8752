#!/usr/bin/env bash
# Mesh benchmarks (printed figures, never timed tests): on the generated ~10^5-triangle office,
# load + BVH seconds and peak memory on one rank, photons/s per core as a ratio to scene1's in the same
# process, and the leaf count after PHOTONS (default 10^7) photons on one rank.
#   scripts/bench-mesh.sh [PHOTONS]        (run on an idle machine; build/release must be built)
set -euo pipefail
cd "$(dirname "$0")/.."
photons=${1:-10000000}
bin=build/release
work=$(mktemp -d /tmp/hmcrad-bench-mesh.XXXXXX)
trap 'rm -rf "$work"' EXIT
python3 scripts/make-office.py "$work"
"$bin/bench_mesh" "$work/office.toml" config/scene1.toml --photons 1000000 --repeats 3
# A whole run: the load in a fresh process, peak memory of the run (GNU time), its leaves.
/usr/bin/time -f "office run: %e s wall, peak memory %M KiB" \
  "$bin/hmcrad" run "$work/office.toml" --photons "$photons" --out "$work/office.h5" --quiet
echo "office leaves after $photons photons: $(h5ls "$work/office.h5/leaves/node" | sed -E 's/.*\{([0-9]+)\}.*/\1/')"
