#!/usr/bin/env bash
# Leaves, nodes and seconds per criterion on scene1 and scene2 (one rank, 10^6 photons by default):
# the figures the quad-tree issue reports. Printed, not asserted; run on an otherwise idle machine.
# Usage: scripts/bench-criteria.sh [photons=1000000] [extra 'hmcrad run' flags, e.g. --min-depth 2]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh release >/dev/null
photons=${1:-1000000}
shift || true
work=$(mktemp -d /tmp/hmcrad-criteria.XXXXXX)
trap 'rm -rf "$work"' EXIT
printf "%-8s %-26s %8s %8s %8s\n" scene method leaves nodes seconds
for scene in scene1 scene2; do
  for method in uniform count multichannel count+multistage multichannel+multistage variance variance+multistage; do
    build/release/hmcrad run "config/$scene.toml" --method "$method" --photons "$photons" --out "$work/r.h5" \
      --force -q "$@" > /dev/null
    /usr/bin/python3 - "$work/r.h5" "$scene" "$method" <<'PY'
import h5py, sys
f = h5py.File(sys.argv[1])
print(f"{sys.argv[2]:<8} {sys.argv[3]:<26} {len(f['leaves/node']):8d} {len(f['forest/parent']):8d} "
      f"{f['provenance'].attrs['seconds']:8.2f}")
PY
  done
done
