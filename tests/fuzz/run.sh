#!/usr/bin/env bash
# One fuzz target under ctest: every regression input once, then a bounded libFuzzer run from the seed
# corpus (a scratch copy, so the repository's corpus is not changed). Fails on any crash, hang (10 s per
# input), leak-free sanitizer report or out-of-memory; the input that did it is kept and its path
# printed, to be added to regressions/NAME/ once fixed.
#   run.sh FUZZER FUZZ_DIR NAME     (HMCRAD_FUZZ_SECONDS: the run's length, default 60)
set -euo pipefail
fuzzer=$1 dir=$2 name=$3
seconds=${HMCRAD_FUZZ_SECONDS:-60}
work=$(mktemp -d /tmp/hmcrad-fuzz-"$name".XXXXXX)
# Scene inputs name mesh files relative to the scene: the shipped config/ folder, with its meshes.
export HMCRAD_FUZZ_SCENE_DIR="$dir/../../config"
# The run-file target edits these results and checkpoints (its corpus holds edit lists, not files).
export HMCRAD_FUZZ_RUN_SEEDS="$dir/seeds/run_file"
# Leaks are not reported: HDF5 keeps what a refused file opened until the library closes.
export ASAN_OPTIONS="detect_leaks=0:allocator_may_return_null=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:${UBSAN_OPTIONS:-}"
common=(-seed=1 -timeout=10 -rss_limit_mb=4096 -malloc_limit_mb=4096 -artifact_prefix="$work/")
if compgen -G "$dir/regressions/$name/*" >/dev/null; then
  "$fuzzer" "${common[@]}" "$dir"/regressions/"$name"/*
fi
mkdir "$work/corpus"
if ! "$fuzzer" "${common[@]}" -max_total_time="$seconds" -print_final_stats=1 "$work/corpus" "$dir/corpus/$name"; then
  echo "fuzz.$name: a failing input is kept in $work (add it to tests/fuzz/regressions/$name/ with the fix)"
  exit 1
fi
rm -rf "$work"
