# Shared by the end-to-end tests: $1 = the hmcrad binary, $2 = the source tree.
set -euo pipefail
HMCRAD=$1
SRC=$2
source "$SRC/scripts/mpi-env.sh"
WORK=$(mktemp -d /tmp/hmcrad-e2e.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
failures=0
passes=0

pass() { passes=$((passes + 1)); echo "ok: $*"; }
fail() { failures=$((failures + 1)); echo "FAIL: $*"; }
check() {  # check "description" command...
  local what=$1; shift
  if "$@"; then pass "$what"; else fail "$what"; fi
}
finish() {
  echo "$passes passed, $failures failed"
  [[ $failures -eq 0 ]]
}

# Result files equal dataset by dataset, except what legitimately differs (rank count, timings).
same_result() {
  h5diff -q --exclude-path /provenance "$1" "$2"
}
