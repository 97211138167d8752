#!/usr/bin/env bash
# Every bad input kind (scripts/bad-inputs.sh: scene files, flags, points CSV, HDF5 results and
# checkpoints): each refused with exit 2 and one line; 0 crashes, 0 hangs, 0 silent acceptances.
set -euo pipefail
bash "$2/scripts/bad-inputs.sh" "$1"
