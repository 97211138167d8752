# The reduced speed-against-accuracy study (config/study-ci.toml: 5 seeds, budgets up to 10^6, depth-6
# references) and the qualitative results the full study supports (README, "Speed against accuracy
# (study)" and "Stability where methods fail"). Run: bash tests/e2e/study_ci.sh HMCRAD SOURCE_DIR
source "$(dirname "$0")/lib/common.bash"

PY=/usr/bin/python3
if ! $PY -c 'import numpy, h5py, matplotlib' 2>/dev/null; then
  # A failure, not a skip: scripts/install-deps.sh installs them, and a skipped test would pass unseen.
  echo "FAIL: $PY lacks numpy/h5py/matplotlib: run scripts/install-deps.sh --test"
  exit 1
fi

OUT=$WORK/study
check "the CI study runs" "$PY" "$SRC/scripts/study" --ci --hmcrad "$HMCRAD" --out "$OUT" --cache "$WORK/reference" --charts ""

q() {  # q PYTHON-EXPRESSION: true if it holds on the study's summary (S) and stability (T) tables
  "$PY" - "$OUT" "$1" <<'EOF'
import csv, sys, statistics
out, expr = sys.argv[1], sys.argv[2]
def rows(name):
    with open(f"{out}/{name}") as f:
        return list(csv.DictReader(f))
S, T = rows("summary.csv"), rows("stability.csv")
def err(scene, crit, photons, rep="interpolated"):
    for r in S:
        if r["scene"] == scene and r["criterion"] == crit and int(r["photons"]) == photons:
            return float(r[f"error_{rep}_corrected_mean"])
    raise KeyError((scene, crit, photons))
def stab(scene, crit, key):
    return [float(r[key]) for r in T if r["scene"] == scene and r["criterion"] == crit]
def median(v):
    return statistics.median(v)
def reached(scene, crit, d):  # photons until the caustic point is at depth d; never = infinity
    return [x if x >= 0 else float("inf") for x in stab(scene, crit, f"caustic_d{d}_photons")]
ok = eval(expr)
print(f"  {expr} -> {ok}")
sys.exit(0 if ok else 1)
EOF
}

if [[ -f $OUT/summary.csv ]]; then
  check "tidy table and summary written" test -s "$OUT/study.csv" -a -s "$OUT/study.h5" -a -s "$OUT/summary.csv"
  # multistage: lower mean interpolated error than single-stage at the same photons (scene1, 5 seeds)
  for n in 100000 300000; do
    check "scene1: count+multistage below count at $n photons" q "err('scene1', 'count+multistage', $n) < err('scene1', 'count', $n)"
  done
  # multichannel sees scene2's colour boundaries that count cannot
  check "scene2: multichannel below count at 1e6 photons" q "err('scene2', 'multichannel', 1000000) < 0.5 * err('scene2', 'count', 1000000)"
  check "scene2: count hardly refines (< 100 leaves at 1e6), multichannel does (> 500)" \
    q "max(stab('scene2', 'count', 'leaves')) < 100 and min(stab('scene2', 'multichannel', 'leaves')) > 500"
  # multistage resolves the sphere's caustic with fewer photons
  check "scene1: caustic at depth 5 sooner with multistage" q "median(reached('scene1', 'count+multistage', 5)) < median(reached('scene1', 'count', 5))"
  # the centred light lights the open floor's four quadrants equally: hit counting never splits it
  check "open-floor: count never splits the floor" q "max(stab('open-floor', 'count', 'leaves')) == 1"
  # the sealed floor under the occluder gets no photons: multistage splits its edge early, and the leaves
  # inside never receive a hit, so they are never tested again (never "stable")
  check "scene1: leaves inside the sealed floor under the box have no hit" \
    q "max(stab('scene1', 'count', 'floor_under_box_hits_max') + stab('scene1', 'count+multistage', 'floor_under_box_hits_max')) == 0 and min(stab('scene1', 'count+multistage', 'floor_under_box_leaves')) > 0"
fi
finish
