#!/usr/bin/env bash
# The command line as a user meets it: help, bad flags, bad scenes, existing and unwritable outputs.
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"

out=$("$HMCRAD" --help); check "--help lists the run command" grep -q "run" <<<"$out"
out=$("$HMCRAD" run --help); check "run --help documents --photons" grep -q -- "--photons" <<<"$out"

set +e
err=$("$HMCRAD" run "$SRC/config/scene1.toml" --photons abc 2>&1 >/dev/null); rc=$?
set -e
check "a bad flag value exits 2" test $rc -eq 2
check "a bad flag value gets one line" test "$(wc -l <<<"$err")" -eq 1
check "a bad flag value names the flag" grep -q -- "--photons" <<<"$err"

set +e
err=$("$HMCRAD" run "$SRC/config/scene1.toml" --bogus 2>&1 >/dev/null); rc=$?
set -e
check "an unknown flag exits 2" test $rc -eq 2

# Values the program once accepted and should not have: each refused with exit 2, one line, the flag
# named, nothing written; the range is printed as written, never as a 310-digit double.
refuse() {  # refuse "description" expected-phrase args...
  local what=$1 phrase=$2; shift 2
  set +e
  err=$("$@" 2>&1 >/dev/null); rc=$?
  set -e
  check "$what: exit 2" test $rc -eq 2
  check "$what: one line naming '$phrase'" bash -c "test \$(wc -l <<<\"\$1\") -eq 1 && grep -qF -- \"\$2\" <<<\"\$1\"" _ "$err" "$phrase"
  check "$what: no digit run of 20 or more" bash -c "! grep -qE '[0-9]{20}[0-9]*\.' <<<\"\$1\"" _ "$err"
}
run1=("$HMCRAD" run "$SRC/config/scene1.toml" --out never.h5 -q)
refuse "--photons beyond 64 bits" "--photons: must be in 1.." "${run1[@]}" --photons 99999999999999999999999
refuse "--seed -1" "--seed: must be at least 0" "${run1[@]}" --seed -1
refuse "--checkpoint-seconds -1" "--checkpoint-seconds" "${run1[@]}" --checkpoint-seconds -1
refuse "--grid-depth 13" "--grid-depth: must be in 0..12" "${run1[@]}" --grid-depth 13
refuse "--confidence 1" "--confidence: must be in (0, 1)" "${run1[@]}" --confidence 1
refuse "a uniform grid beyond max_nodes" "more than max_nodes" "${run1[@]}" --method uniform --grid-depth 10
refuse "--reference closed-form on scene1" "closed-form is exact only" "${run1[@]}" --photons 1000 \
  --reference closed-form
refuse "an unknown command" "unknown command 'foo'" "$HMCRAD" foo
refuse "a misspelt command" "did you mean 'run'" "$HMCRAD" rn
check "refused inputs wrote nothing" test ! -e never.h5
"$HMCRAD" run "$SRC/config/open-floor.toml" --photons 1e4 --out e6.h5 -q >/dev/null
check "--photons 1e4 is accepted, as the scene file accepts 1e4" bash -c "h5dump -a /run/photons e6.h5 | grep -q '10000'"

printf '[[patch]]\nname = "floor"\norigin = [0,0,0]\nedge_u = [0,0,1]\nedge_v = [1,0,0]\nreflectance = [1.5, 0.5, 0.5]\n' > bad.toml
set +e
err=$("$HMCRAD" run bad.toml --out bad.h5 2>&1 >/dev/null); rc=$?
set -e
check "a bad scene exits 2" test $rc -eq 2
check "a bad scene error names FILE:LINE:COLUMN" grep -qE "bad.toml:[0-9]+:[0-9]+:" <<<"$err"
check "a bad scene writes nothing" test ! -e bad.h5

set +e
"$HMCRAD" run "$SRC/config/scene1.toml" --method nonsense --photons 1000 --out m.h5 -q 2>err.txt; rc=$?
set -e
check "an unknown method exits 2" test $rc -eq 2
check "an unknown method lists the accepted ones" grep -q "multichannel" err.txt
check "an unknown method writes nothing" test ! -e m.h5

"$HMCRAD" run "$SRC/config/scene1.toml" --photons 20000 --out r.h5 -q >/dev/null
check "a run writes its result" test -s r.h5
check "the result is a versioned hmcrad file" bash -c "h5dump -a /filetype r.h5 | grep -q hmcrad-result"
cp r.h5 before.h5
set +e
err=$("$HMCRAD" run "$SRC/config/scene1.toml" --photons 30000 --out r.h5 -q 2>&1 >/dev/null); rc=$?
set -e
check "an existing result is not replaced without --force (exit 2)" test $rc -eq 2
check "... and says how to replace it" grep -q -- "--force" <<<"$err"
check "... and the old result is untouched" cmp -s r.h5 before.h5
"$HMCRAD" run "$SRC/config/scene1.toml" --photons 30000 --out r.h5 -q --force >/dev/null
check "--force replaces it" bash -c "! cmp -s r.h5 before.h5"

mkdir ro && chmod 555 ro
set +e
err=$("$HMCRAD" run "$SRC/config/scene1.toml" --photons 1000 --out ro/x.h5 -q 2>&1 >/dev/null); rc=$?
set -e
# root ignores permission bits, so make the folder truly unusable for this check: a path under a file.
touch notadir
set +e
err2=$("$HMCRAD" run "$SRC/config/scene1.toml" --photons 1000 --out notadir/x.h5 -q 2>&1 >/dev/null); rc2=$?
set -e
check "an unwritable output folder exits 2" test $rc2 -eq 2
check "... with a message naming the path" grep -q "notadir/x.h5" <<<"$err2"
for cmd in "render r.h5 --out notadir/x.exr" "export r.h5 --ply notadir/x.ply"; do
  set +e
  # shellcheck disable=SC2086
  err=$("$HMCRAD" $cmd 2>&1 >/dev/null); rc=$?
  set -e
  check "an unwritable output of '${cmd%% *}' exits 2 before any work" test $rc -eq 2
  check "... naming the path" grep -q "notadir/x" <<<"$err"
done
check "no temporary files are left behind" bash -c "! ls *.tmp 2>/dev/null | grep -q ."
finish
