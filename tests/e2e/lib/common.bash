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

# Rewrites the checksum block of a result or checkpoint edited on purpose (docs/results-format.md,
# "Checksum"), so that what hmcrad then refuses is the edit itself, not the changed bytes.
reseal() {
  /usr/bin/python3 - "$1" <<'PY'
import hashlib, sys
with open(sys.argv[1], "r+b") as f:
    f.seek(512)
    digest = hashlib.sha256(f.read()).hexdigest()
    f.seek(0)
    f.write(("hmcrad-sha256 " + digest + "\n").encode().ljust(512, b"\0"))
PY
}
