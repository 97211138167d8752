# No file in the repository points outside it (another checkout's folders, this machine's paths) or
# names a tracker item. Run: bash tests/e2e/hygiene.sh HMCRAD SOURCE_DIR
source "$(dirname "$0")/lib/common.bash"
# Each alternative is written in two quoted halves that the shell joins, so that this file does not
# itself hold what it looks for and the search covers every file, this one included.
pattern='\.\./shar''ed|/wor''k/|iss''ue [0-9]'
if ! git -C "$SRC" rev-parse --git-dir >/dev/null 2>&1; then
  echo "SKIP: $SRC is not a git checkout"
  exit 77
fi
hits=$(git -C "$SRC" grep -nE "$pattern" -- . || true)
[[ -n $hits ]] && echo "$hits"
check "no file points outside the repository or names a tracker item" test -z "$hits"
# The search finds what it looks for: one sample of each alternative, joined the same way, must hit.
for sample in 'see ../shar''ed/notes' 'cd /wor''k/main' 'fixes iss''ue 12'; do
  check "(the search finds '$sample')" grep -qE "$pattern" <<<"$sample"
done
finish
