# No file in the repository points outside it (another checkout's folders, this machine's paths) or
# names a tracker item. Run: bash tests/e2e/hygiene.sh HMCRAD SOURCE_DIR
source "$(dirname "$0")/lib/common.bash"
pattern='\.\./shared|/work/|issue [0-9]'
if ! git -C "$SRC" rev-parse --git-dir >/dev/null 2>&1; then
  echo "SKIP: $SRC is not a git checkout"
  exit 77
fi
# The pattern itself lives in this file only; excluding it by name keeps the check honest.
hits=$(git -C "$SRC" grep -nE "$pattern" -- . ':!tests/e2e/hygiene.sh' || true)
[[ -n $hits ]] && echo "$hits"
check "no file points outside the repository or names a tracker item" test -z "$hits"
# The search finds what it looks for: this file holds the pattern, so grepping it must hit.
check "(the search finds the pattern where it is)" git -C "$SRC" grep -qE "$pattern" -- tests/e2e/hygiene.sh
finish
