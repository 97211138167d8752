#!/usr/bin/env bash
# hmcrad reference --points as a user meets it: the table, its determinism over threads, and bad input.
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"

printf 'x,y,z\n0,0,0\n1.5,0,-1.2\n-0.3,0,1.9\n' > pts.csv
"$HMCRAD" reference "$SRC/config/open-floor.toml" --points pts.csv --paths 500 --threads 1 --out a.csv -q
check "the table has probe's columns, then standard errors, paths and area" \
  test "$(head -1 a.csv)" = "x,y,z,patch,E_r,E_g,E_b,B_r,B_g,B_b,E_se_r,E_se_g,E_se_b,paths,area"
check "one row per point" test "$(wc -l < a.csv)" -eq 4
check "every point has a positive irradiance and standard error" \
  awk -F, 'NR > 1 && !($5 > 0 && $11 > 0 && $14 == 500) { bad = 1 } END { exit bad }' a.csv
# The light is centred over the floor: the centre gets more than a far corner.
check "the centre is brighter than near the edge" awk -F, 'NR == 2 { c = $5 } NR == 4 { e = $5 } END { exit !(c > e) }' a.csv
"$HMCRAD" reference "$SRC/config/open-floor.toml" --points pts.csv --paths 500 --threads 2 -q > b.csv
check "threads do not change the table" cmp -s a.csv b.csv
"$HMCRAD" reference "$SRC/config/open-floor.toml" --points pts.csv --paths 500 --seed 7 -q > c.csv
check "... and the comparison could see a difference (another seed)" bash -c "! cmp -s a.csv c.csv"

"$HMCRAD" reference "$SRC/config/scene1.toml" --area-points 40 --paths 50 --out area.csv -q
check "--area-points: about that many points" bash -c "n=\$((\$(wc -l < area.csv) - 1)); ((n >= 35 && n <= 50))"
check "... whose areas add up to the scene's diffuse area (5 m room, 5 box faces: 130 + 7 m^2)" \
  awk -F, 'NR > 1 { a += $15 } END { exit !(a > 136.999 && a < 137.001) }' area.csv
"$HMCRAD" run "$SRC/config/scene1.toml" --photons 20000 --out r.h5 -q >/dev/null
check "... and probe reads the table as its points" bash -c "\"$HMCRAD\" probe r.h5 --points area.csv | wc -l | grep -qx \$(wc -l < area.csv)"

cp a.csv before.csv
set +e
err=$("$HMCRAD" reference "$SRC/config/open-floor.toml" --points pts.csv --paths 100 --out a.csv 2>&1 >/dev/null); rc=$?
set -e
check "an existing table is not replaced without --force (exit 2)" test $rc -eq 2
check "... says how" grep -q -- "--force" <<<"$err"
check "... and is untouched" cmp -s a.csv before.csv

printf 'x,y,z\n0,0,0\n0,1,0\n' > off.csv
set +e
err=$("$HMCRAD" reference "$SRC/config/open-floor.toml" --points off.csv --out off-out.csv 2>&1 >/dev/null); rc=$?
set -e
check "a point on no patch exits 2" test $rc -eq 2
check "... with one line naming FILE:LINE" bash -c "[[ \$(wc -l <<<\"\$1\") -eq 1 ]] && grep -q 'off.csv:3:' <<<\"\$1\"" _ "$err"
check "... and writes nothing" test ! -e off-out.csv

set +e
"$HMCRAD" reference "$SRC/config/open-floor.toml" --points pts.csv --depth 5 >/dev/null 2>&1; rc=$?
set -e
check "--depth (a grid's) with --points exits 2" test $rc -eq 2
check "no temporary files are left behind" bash -c "! ls *.tmp 2>/dev/null | grep -q ."

# The study's targets' rows (scripts/study targets = scripts/point-study), on a tiny open-floor study.
/usr/bin/python3 "$SRC/scripts/study" targets --scenes open-floor --seeds 2 --budgets 1e4,1e5 --uniform 3 \
  --points 100 --paths 2000 --jobs 2 --estimators levels,leaves --hmcrad "$HMCRAD" --out study > targets.md
check "scripts/study targets prints the targets' rows" grep -q '^| open-floor | default | <= 0.5% at 10^7 photons |' targets.md
check "... for both estimators, with the uniform-grid comparison" \
  bash -c "grep -q '^| open-floor | default/leaves | lower error than every uniform grid depth 3-3' targets.md"
run=$(ls study/runs/open-floor-default-s1-n100000.h5)
"$HMCRAD" probe "$run" --points study/reference-open-floor-n100-p2000.csv --interpolate > levels.csv
"$HMCRAD" probe "$run" --points study/reference-open-floor-n100-p2000.csv --interpolate --estimator leaves > leaves.csv
check "probe's default estimator (levels) differs from the leaves' own values" bash -c "! cmp -s levels.csv leaves.csv"
finish
