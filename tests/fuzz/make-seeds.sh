#!/usr/bin/env bash
# Remakes the seed files of fuzz_run_file (tests/fuzz/seeds/run_file/) with a built program: a small
# result and a small checkpoint of open-floor, one uniform and one adaptive. Run it when the results
# format changes, so that the fuzzer starts from files the reader accepts.
#   tests/fuzz/make-seeds.sh [HMCRAD]
set -euo pipefail
dir=$(cd "$(dirname "$0")" && pwd)
hmcrad=$(realpath "${1:-$dir/../../build/release/hmcrad}")
scene=$dir/../../config/open-floor.toml
out=$dir/seeds/run_file
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
# Relative names only (they are stored in the files): the scene copied here, the program from PATH.
cp "$scene" open-floor.toml
scene=open-floor.toml
PATH=$(dirname "$hmcrad"):$PATH
hmcrad=hmcrad
"$hmcrad" run "$scene" -q --photons 3000 --epoch-photons 1000 --max-depth 3 --out adaptive.h5
"$hmcrad" run "$scene" -q --photons 2000 --method uniform --grid-depth 1 --out uniform.h5
# A checkpoint: the run is held while writing its first one (include/hmcrad/fault.hpp), asked to stop,
# and released; it stops at the next epoch boundary.
HMCRAD_FAULT_HOLD=write:1:$work/hold "$hmcrad" run "$scene" -q --photons 3000 --epoch-photons 1000 --max-depth 3 \
  --checkpoint-every 1 --out stopped.h5 &
pid=$!
until [[ -e hold ]]; do kill -0 $pid; sleep 0.1; done
kill -TERM $pid
rm hold
wait $pid || [[ $? -eq 75 ]]
mkdir -p "$out"
cp adaptive.h5 "$out/result-adaptive.h5"
cp uniform.h5 "$out/result-uniform.h5"
cp stopped.checkpoint.h5 "$out/checkpoint.h5"
ls -l "$out"
