#!/usr/bin/env bash
# The whole test suite on a fresh machine: install what is missing, build, run every test under ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --test
bash scripts/build.sh release
source scripts/mpi-env.sh
ctest --test-dir build/release --output-on-failure -j2 --timeout 900
