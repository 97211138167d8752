#!/usr/bin/env bash
# Every bad input tried, run against the built program: scene files, flags, points CSV files and HDF5
# results/checkpoints. Each must be refused with exit 2 and one line, within 60 s. Counts crashes
# (killed by a signal or a sanitizer report), hangs (timeout) and silent acceptances (exit 0), prints a
# Markdown table (the README's) and exits non-zero if any of the three is not 0.
#   scripts/bad-inputs.sh [HMCRAD] [--table]
set -uo pipefail
SRC=$(cd "$(dirname "$0")/.." && pwd)
HMCRAD=$(realpath "${1:-$SRC/build/release/hmcrad}")
TABLE=${2:-}
WORK=$(mktemp -d /tmp/hmcrad-bad.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
floor=$(sed -n '/^\[\[patch\]\]/,$p' "$SRC/config/open-floor.toml")  # geometry without [run]
"$HMCRAD" run "$SRC/config/open-floor.toml" --photons 20000 --out good.h5 -q >/dev/null || { echo "cannot make good.h5"; exit 1; }
printf 'x,y,z\n0,0,0\n' > good.csv

total=0 crashes=0 hangs=0 silent=0 rows=""
try() {  # try "description" command... (expects exit 2 and a one-line message)
  local what=$1; shift
  total=$((total + 1))
  rm -f out.h5 out.exr out.png out.ply
  timeout -k 5 60 "$@" >stdout.txt 2>stderr.txt
  local rc=$? verdict
  local first; first=$(grep -v '^$' stderr.txt | head -n 1 | cut -c1-150 | tr '|' '/')
  first=${first//$SRC\//}  # paths relative to the source tree
  if [[ $rc -eq 124 || $rc -eq 137 ]]; then verdict=HANG; hangs=$((hangs + 1))
  elif [[ $rc -ge 128 ]] || grep -q "Sanitizer\|runtime error:" stderr.txt; then verdict=CRASH; crashes=$((crashes + 1))
  elif [[ $rc -eq 0 ]]; then verdict=ACCEPTED; silent=$((silent + 1))
  elif [[ $rc -eq 2 && $(grep -vc '^$' stderr.txt) -eq 1 ]]; then verdict="refused, exit 2"
  else verdict="exit $rc"; silent=$((silent + 1))
  fi
  rows+="| $total | $what | $verdict | \`${first//\`/\'}\` |"$'\n'
  [[ -z $TABLE ]] && printf '%3d %-16s %s\n' "$total" "$verdict" "$what"
}
scene() {  # scene "description" "toml text": a run of that scene file
  printf '%s\n' "$2" > s.toml
  try "scene: $1" "$HMCRAD" run s.toml --photons 1000 --out out.h5 -q
}

# ---- scene files ---------------------------------------------------------------------------------
scene "empty file" ""
scene "TOML syntax error" "[run"$'\n'"$floor"
scene "unterminated string" "x = \"abc"
scene "binary garbage" "$(head -c 200 /dev/urandom | tr -d '\0')"
scene "no light" "$(sed '/^\[\[light\]\]/,$d' <<<"$floor")"
scene "no patch" "$(sed -n '/^\[\[light\]\]/,$p' <<<"$floor")"
scene "unknown top-level table" "[camra]"$'\n'"$floor"
scene "run key at top level" "photons = 10"$'\n'"$floor"
scene "[run] as array of tables" "[[run]]"$'\n'"$floor"
scene "[[patch]] as a table" "[patch]"$'\n'"name = \"a\""
for kv in "photons = 0" "photons = -5" "photons = 1.5" "photons = \"many\"" "photons = 1e16" "photons = 99999999999999999999" \
          "seed = -1" "seed = 1.5" "method = \"nonsense\"" "method = \"\"" "method = 3" "method = \"count+count\"" \
          "method = \"multistage+multistage\"" "method = \"count+\"" "grid_depth = 13" "grid_depth = -1" \
          "max_depth = 21" "min_depth = 9" "min_depth = 5"$'\n'"max_depth = 3" "max_nodes = 0" \
          "max_nodes = 3000000000" "roulette_weight = 0" "roulette_weight = 1.5" "roulette_weight = nan" \
          "roulette = \"yes\"" "absorption = \"patanaik\"" "max_path_length = 0" "confidence = 0" "confidence = 1" \
          "confidence = inf" "retest_after_last_stage = 1" "epoch_photons = -1" "stages = [[300, 0.3], [300, 0.2]]" \
          "stages = [[0, 0.5]]" "stages = [[300, -0.1]]" "stages = [[300, 0.3, 1]]" "stages = 5" "photon = 10" \
          "method = \"uniform\""$'\n'"grid_depth = 12"; do
  scene "[run] ${kv//$'\n'/, }" "[run]"$'\n'"$kv"$'\n'"$floor"
done
patch() { scene "[[patch]] $1" "[[patch]]"$'\n'"$2"$'\n'"$(sed -n '/^\[\[light\]\]/,$p' <<<"$floor")"; }
patch "no name" 'origin = [0,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [0.5,0.5,0.5]'
patch "empty name" 'name = ""'$'\n''origin = [0,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [0.5,0.5,0.5]'
patch "reflectance > 1" 'name = "a"'$'\n''origin = [0,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [1.5,0.5,0.5]'
patch "reflectance NaN" 'name = "a"'$'\n''origin = [0,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [nan,0.5,0.5]'
patch "reflectance 2 values" 'name = "a"'$'\n''origin = [0,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [0.5,0.5]'
patch "origin inf" 'name = "a"'$'\n''origin = [inf,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [0.5,0.5,0.5]'
patch "origin a string" 'name = "a"'$'\n''origin = "here"'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [0.5,0.5,0.5]'
patch "zero edge" 'name = "a"'$'\n''origin = [0,0,0]'$'\n''edge_u = [0,0,0]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [0.5,0.5,0.5]'
patch "parallel edges" 'name = "a"'$'\n''origin = [0,0,0]'$'\n''edge_u = [1,0,0]'$'\n''edge_v = [2,0,0]'$'\n''reflectance = [0.5,0.5,0.5]'
patch "misspelt key" 'name = "a"'$'\n''origin = [0,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectence = [0.5,0.5,0.5]'
patch "duplicate name" 'name = "light"'$'\n''origin = [0,0,0]'$'\n''edge_u = [0,0,1]'$'\n''edge_v = [1,0,0]'$'\n''reflectance = [0.5,0.5,0.5]'
light() { scene "[[light]] $1" "$(sed '/^\[\[light\]\]/,$d' <<<"$floor")"$'\n'"[[light]]"$'\n'"$2"; }
light "zero power" 'name = "l"'$'\n''origin = [0,2,0]'$'\n''edge_u = [1,0,0]'$'\n''edge_v = [0,0,1]'$'\n''power = [0,0,0]'
light "negative power" 'name = "l"'$'\n''origin = [0,2,0]'$'\n''edge_u = [1,0,0]'$'\n''edge_v = [0,0,1]'$'\n''power = [-1,1,1]'
light "infinite power" 'name = "l"'$'\n''origin = [0,2,0]'$'\n''edge_u = [1,0,0]'$'\n''edge_v = [0,0,1]'$'\n''power = [inf,1,1]'
light "no power" 'name = "l"'$'\n''origin = [0,2,0]'$'\n''edge_u = [1,0,0]'$'\n''edge_v = [0,0,1]'
light "degenerate" 'name = "l"'$'\n''origin = [0,2,0]'$'\n''edge_u = [1,0,0]'$'\n''edge_v = [1,0,0]'$'\n''power = [1,1,1]'
scene "[[sphere]] zero radius" "$floor"$'\n''[[sphere]]'$'\n''name = "s"'$'\n''centre = [0,1,0]'$'\n''radius = 0'
scene "[[sphere]] negative radius" "$floor"$'\n''[[sphere]]'$'\n''name = "s"'$'\n''centre = [0,1,0]'$'\n''radius = -1'
scene "[[sphere]] ior below 1" "$floor"$'\n''[[sphere]]'$'\n''name = "s"'$'\n''centre = [0,1,0]'$'\n''radius = 0.1'$'\n''ior = 0.5'
scene "[[box]] max below min" "$floor"$'\n''[[box]]'$'\n''name = "b"'$'\n''min = [0,0,0]'$'\n''max = [1,-1,1]'$'\n''reflectance = [0.5,0.5,0.5]'
scene "[[box]] unknown face" "$floor"$'\n''[[box]]'$'\n''name = "b"'$'\n''min = [0,0,0]'$'\n''max = [1,1,1]'$'\n''reflectance = [0.5,0.5,0.5]'$'\n''omit = ["botom"]'
scene "[camera] eye = look_at" "$floor"$'\n''[camera]'$'\n''eye = [0,1,0]'$'\n''look_at = [0,1,0]'
scene "[camera] vfov 180" "$floor"$'\n''[camera]'$'\n''eye = [0,1,5]'$'\n''look_at = [0,1,0]'$'\n''vfov = 180'
scene "[camera] width 0" "$floor"$'\n''[camera]'$'\n''eye = [0,1,5]'$'\n''look_at = [0,1,0]'$'\n''width = 0'
scene "[camera] up parallel" "$floor"$'\n''[camera]'$'\n''eye = [0,1,5]'$'\n''look_at = [0,1,0]'$'\n''up = [0,0,-1]'
scene "[[mesh]] missing file" "$floor"$'\n''[[mesh]]'$'\n''name = "m"'$'\n''file = "nope.obj"'$'\n''reflectance = [0.5,0.5,0.5]'
printf 'not an obj\x00\x01' > junk.obj
scene "[[mesh]] garbage file" "$floor"$'\n''[[mesh]]'$'\n''name = "m"'$'\n''file = "junk.obj"'$'\n''reflectance = [0.5,0.5,0.5]'
try "scene: a folder" "$HMCRAD" run "$SRC/config" --out out.h5 -q
try "scene: missing file" "$HMCRAD" run nope.toml --out out.h5 -q

# ---- flags ---------------------------------------------------------------------------------------
of=("$HMCRAD" run "$SRC/config/open-floor.toml" --out out.h5 -q)
try "no command" "$HMCRAD"
try "unknown command" "$HMCRAD" foo
try "misspelt command" "$HMCRAD" rn
try "run without a scene" "$HMCRAD" run
try "unknown flag" "${of[@]}" --bogus
for f in "--photons 99999999999999999999999" "--photons 0" "--photons -1" "--photons abc" "--photons 1.5" "--photons 1e16" \
         "--seed -1" "--seed 1e30" "--grid-depth 13" "--max-depth 21" "--min-depth 9" "--max-nodes 0" "--confidence 1" \
         "--confidence 0" "--roulette-weight 2" "--roulette maybe" "--absorption foo" "--max-path-length 0" \
         "--epoch-photons -1" "--method nonsense" "--method uniform --grid-depth 12" "--min-depth 8 --max-depth 4" \
         "--checkpoint-seconds -1" "--checkpoint-seconds nan" "--checkpoint-every -1" "--seed 1 --seed 2" \
         "--reference nope.h5" "--resume nope.h5" "--resume good.csv" \
         "--resume good.h5" "--out /nonexistent/x.h5" "--checkpoint /nonexistent/c.h5"; do
  # shellcheck disable=SC2086
  try "flag: run $f" "${of[@]}" $f
done
try "flag: run over an existing result" "$HMCRAD" run "$SRC/config/open-floor.toml" --photons 1000 --out good.h5 -q
cp good.h5 ck.checkpoint.h5
try "flag: run over an existing checkpoint" "$HMCRAD" run "$SRC/config/open-floor.toml" --photons 1000 --out ck.h5 -q
try "flag: scene1 with --reference closed-form" "$HMCRAD" run "$SRC/config/scene1.toml" --photons 1000 --out out.h5 -q --reference closed-form
try "flag: render to a missing folder" "$HMCRAD" render good.h5 --out /nonexistent/x.exr
try "flag: render to a non-.exr name" "$HMCRAD" render good.h5 --out x.png
try "flag: render --spp 0" "$HMCRAD" render good.h5 --out out.exr --spp 0
try "flag: render --width 0" "$HMCRAD" render good.h5 --out out.exr --width 0
try "flag: render --threads -1" "$HMCRAD" render good.h5 --out out.exr --threads -1
try "flag: export to a missing folder" "$HMCRAD" export good.h5 --ply /nonexistent/x.ply
try "flag: reference --depth 0" "$HMCRAD" reference "$SRC/config/open-floor.toml" --depth 0
try "flag: error --sample-depth 1" "$HMCRAD" error good.h5 --reference closed-form --sample-depth 1
try "flag: error against a missing reference" "$HMCRAD" error good.h5 --reference nope.h5

# ---- points CSV ----------------------------------------------------------------------------------
csv() { printf "$2" > p.csv; try "csv: $1" "$HMCRAD" probe good.h5 --points p.csv; }
csv "empty file" ""
csv "no header" "0,0,0\n"
csv "header without z" "x,y\n0,0\n"
csv "x named twice" "x,x,y,z\n0,0,0,0\n"
csv "too few columns" "x,y,z\n0,0\n"
csv "not a number" "x,y,z\n0,abc,0\n"
csv "NaN" "x,y,z\n0,nan,0\n"
csv "infinity" "x,y,z\n0,inf,0\n"
csv "a point on no patch" "x,y,z\n0,5,0\n"
csv "binary garbage" "\x00\x01\x02\xff\n"
try "csv: missing file" "$HMCRAD" probe good.h5 --points nope.csv

# ---- HDF5 results and checkpoints ------------------------------------------------------------------
size=$(stat -c %s good.h5)
h5() { try "hdf5: $1" "$HMCRAD" probe bad.h5 --points good.csv; }
head -c $((size / 2)) good.h5 > bad.h5; h5 "truncated to half"
head -c 600 good.h5 > bad.h5; h5 "truncated to 600 bytes"
: > bad.h5; h5 "empty file"
cp good.csv bad.h5; h5 "a CSV file"
for offset in 0 20 511 520 1000 $((size / 4)) $((size / 2)) $((size - 1)); do
  cp good.h5 bad.h5
  /usr/bin/python3 -c "import sys; f = open('bad.h5', 'r+b'); f.seek($offset); b = f.read(1)[0]; f.seek($offset); f.write(bytes([b ^ 0xff]))"
  h5 "byte $offset of $size inverted"
done
/usr/bin/python3 - <<'PY' 2>/dev/null && h5 "another program's HDF5 file"
import h5py; h5py.File("bad.h5", "w").create_dataset("x", data=[1, 2, 3])
PY
# Edited in place with h5py and resealed (a new checksum block), so that what refuses them is the
# reader's own checks of what it reads, not the checksum.
reseal() {
  /usr/bin/python3 - "$1" <<'PY'
import hashlib, sys
with open(sys.argv[1], "r+b") as f:
    f.seek(512); digest = hashlib.sha256(f.read()).hexdigest(); f.seek(0)
    f.write(("hmcrad-sha256 " + digest + "\n").encode().ljust(512, b"\0"))
PY
}
for edit in "f.attrs['format_version'] = 99" "f.attrs['filetype'] = 'other'" "del f.attrs['filetype']" \
            "del f['forest/parent']" "f['forest/parent'][1] = 100000" "f['forest/parent'][0] = 3" \
            "f['forest/depth'][2] = 40" "f['forest/first_child'][0] = -7" "f['forest/patch'][0] = 99" \
            "f['forest/role'][0] = 9" "f['forest/start_photon'][1] = 2**62" \
            "d = f['forest/hits'][:]; del f['forest/hits']; f['forest/hits'] = d[:-1]" \
            "f['run'].attrs['photons_done'] = 10**12" "f['run'].attrs['watts_per_weight'] = float('nan')" \
            "f['run'].attrs['watts_per_weight'] = -1.0" "f['run'].attrs['photons_done'] = -5" \
            "f['run'].attrs['method'] = 'nonsense'" "del f['scene/text']" \
            "del f['scene/text']; f['scene/text'] = '[run'" \
            "d = f['stats/exact'][:]; del f['stats/exact']; f['stats/exact'] = d[:-1]" \
            "d = f['refine/report'][:]; del f['refine/report']; f['refine/report'] = d[:2]" \
            "f['forest/cell'][0] = 200"; do
  cp good.h5 bad.h5
  /usr/bin/python3 -c "import h5py; f = h5py.File('bad.h5', 'r+'); exec(\"\"\"$edit\"\"\"); f.close()" 2>/dev/null &&
    reseal bad.h5 && h5 "edited: $edit"
done
for found in "$SRC"/tests/fuzz/regressions/hdf5-files/*.h5; do  # damaged files the fuzzer found
  cp "$found" bad.h5; h5 "found by fuzzing: $(basename "$found")"
done
try "hdf5: resume from a result, not a checkpoint" "$HMCRAD" run "$SRC/config/open-floor.toml" --out out.h5 -q --resume good.h5

if [[ -n $TABLE ]]; then
  echo "| # | input | result | first line of the message |"
  echo "|---|---|---|---|"
  printf '%s' "$rows"
fi
echo "$total bad inputs: $crashes crashes, $hangs hangs, $silent silent acceptances (or other exit codes)"
[[ $crashes -eq 0 && $hangs -eq 0 && $silent -eq 0 ]]
