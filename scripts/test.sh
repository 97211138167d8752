#!/usr/bin/env bash
# The whole test suite on a fresh machine: install what is missing, build, run every test under ctest;
# then the unit tests and the fuzz targets again under AddressSanitizer + UBSan (clang, the sanitize
# preset), building only those programs. HMCRAD_FUZZ_SECONDS sets each fuzz run's length (default 60).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --test
bash scripts/build.sh release
source scripts/mpi-env.sh
ctest --test-dir build/release --output-on-failure -j2 --timeout 900

# Leak checks are off (OpenMPI's plugins leak at exit); test discovery runs the programs at build time.
export ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
if [[ ! -f build/sanitize/build.ninja ]]; then cmake --preset sanitize >/dev/null; fi
targets=(hmcrad fuzz_scene fuzz_points_csv fuzz_run_file)
for t in tests/test_*.cpp; do targets+=("$(basename "$t" .cpp)"); done
cmake --build build/sanitize -j"$(nproc)" --target "${targets[@]}"
ctest --preset sanitize -j2 --timeout 900
