#!/usr/bin/env bash
# Meshes from the command line: the tessellation-invariance target (open-floor with its floor as 2
# triangles and as a 100 x 100 grid of 20,000: leaf count and error within 15% at equal photons),
# a broken model refused with exit 2 and nothing written, a changed mesh file refused on resume and by
# the post-processing commands, naming the file, and the office generator (deterministic, ~10^5
# triangles, its shipped scene file current, runs).
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
photons=${HMCRAD_E2E_PHOTONS:-2000000}

# ---- the importer module: loaded only for meshes --------------------------------------------------
check "the program does not link assimp (its mesh importer is a module)" bash -c "! ldd '$HMCRAD' | grep -q libassimp"
check "a scene without meshes runs without the importer module" \
  env HMCRAD_IMPORTER=/nonexistent/hmcrad_assimp.so "$HMCRAD" run "$SRC/config/open-floor.toml" --photons 1000 --out nomesh.h5 -q
# A plain OBJ of triangles (open-floor-mesh's floor) is read without assimp (docs/meshes.md); the
# quads of scene1-mesh's room are not.
check "a plain OBJ scene runs without the importer module" \
  env HMCRAD_IMPORTER=/nonexistent/hmcrad_assimp.so "$HMCRAD" run "$SRC/config/open-floor-mesh.toml" --photons 1000 --out plainobj.h5 -q
HMCRAD_IMPORTER=/nonexistent/hmcrad_assimp.so "$HMCRAD" run "$SRC/config/scene1-mesh.toml" --photons 1000 \
  --out nomodule.h5 -q 2> nomodule.err && rc=0 || rc=$?
check "a mesh scene that needs assimp, without the module, exits 2" test "$rc" -eq 2
check "and says what is missing and how to fix it" grep -q "cannot load the mesh importer hmcrad_assimp.so.*HMCRAD_IMPORTER names /nonexistent.*set HMCRAD_IMPORTER" nomodule.err
check "and writes nothing" test ! -e nomodule.h5

# ---- tessellation invariance --------------------------------------------------------------------
# The floor of config/open-floor-mesh.toml as a 100 x 100 grid of quads, two triangles each, facing +y.
python3 - <<'EOF'
n = 100
with open("floor-20000.obj", "w") as f:
    for j in range(n + 1):
        for i in range(n + 1):
            f.write(f"v {-2 + 4 * i / n!r} 0 {-2 + 4 * j / n!r}\n")
    v = lambda i, j: j * (n + 1) + i + 1
    for j in range(n):
        for i in range(n):
            f.write(f"f {v(i, j)} {v(i, j + 1)} {v(i + 1, j + 1)}\nf {v(i, j)} {v(i + 1, j + 1)} {v(i + 1, j)}\n")
EOF
check "the fine floor has 20,000 triangles" test "$(grep -c '^f ' floor-20000.obj)" -eq 20000
cp "$SRC/config/meshes/floor-2.obj" .
for floor in floor-2 floor-20000; do
  sed -e "s#meshes/floor-2.obj#$floor.obj#" "$SRC/config/open-floor-mesh.toml" > "$floor.toml"
  "$HMCRAD" run "$floor.toml" --photons "$photons" --out "$floor.h5" -q
done

leaves() { h5ls "$1/leaves/node" | sed -E 's/.*\{([0-9]+)\}.*/\1/'; }
error_of() { "$HMCRAD" error "$1" --reference closed-form | awk '$1 == "constant" { print $5 }'; }
# within A B: |A - B| <= 15% of B
within() { python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); sys.exit(0 if abs(a - b) <= 0.15 * b else 1)" "$1" "$2"; }
not_within() { ! within "$1" "$2"; }

l2=$(leaves floor-2.h5) l20k=$(leaves floor-20000.h5)
e2=$(error_of floor-2.h5) e20k=$(error_of floor-20000.h5)
echo "tessellation invariance at $photons photons: leaves $l2 (2 triangles) vs $l20k (20,000); error $e2 vs $e20k"
check "leaf count within 15% (2 vs 20,000 triangles)" within "$l20k" "$l2"
check "error against the closed form within 15%" within "$e20k" "$e2"
# The comparison can fail: a tenth of the photons gives another leaf count and error.
"$HMCRAD" run floor-2.toml --photons $((photons / 10)) --out few.h5 -q
check "the leaf comparison rejects a run of a tenth of the photons" not_within "$(leaves few.h5)" "$l2"
check "the error comparison rejects it too" not_within "$(error_of few.h5)" "$e2"

# ---- a broken model ------------------------------------------------------------------------------
bad=/usr/share/assimp/models/glTF2/IndexOutOfRange/IndexOutOfRange.gltf
check "assimp's test models are installed (scripts/install-deps.sh --test)" test -f "$bad"
sed -e "s#meshes/floor-2.obj#$bad#" "$SRC/config/open-floor-mesh.toml" > bad.toml
set +e
err=$("$HMCRAD" run bad.toml --photons 1000 --out bad.h5 2>&1 >/dev/null); rc=$?
set -e
check "a broken model exits 2" test $rc -eq 2
check "... with one line" test "$(wc -l <<<"$err")" -eq 1
check "... naming the model file and what is wrong" grep -q "$bad: the importer had to repair the file (Some faces had out-of-range indices" <<<"$err"
check "... and writes nothing" bash -c "test ! -e bad.h5 && ! ls *.tmp 2>/dev/null | grep -q ."

# ---- a changed mesh file -------------------------------------------------------------------------
mkdir -p room/meshes
cp "$SRC/config/scene1-mesh.toml" room/
cp "$SRC"/config/meshes/scene1-room.* room/meshes/
"$HMCRAD" run room/scene1-mesh.toml --photons 20000 --out room.h5 -q
check "the result records the OBJ and its MTL with their SHA-256" \
  bash -c "h5dump -d /scene/mesh_files room.h5 | grep -q \"$(sha256sum room/meshes/scene1-room.mtl | cut -c1-64)  room/meshes/scene1-room.mtl\""
# A checkpoint: stop the run once its first periodic checkpoint exists (the readiness signal).
"$HMCRAD" run room/scene1-mesh.toml --photons 1000000000 --epoch-photons 20000 --checkpoint-every 1 --out ck.h5 -q &
pid=$!
while [[ ! -s ck.checkpoint.h5 ]] && kill -0 $pid 2>/dev/null; do sleep 0.1; done
kill -USR1 $pid
set +e; wait $pid; rc=$?; set -e
check "the mesh run stops at a checkpoint (75)" test $rc -eq 75
echo "# edited" >> room/meshes/scene1-room.mtl  # same geometry and colours, another file
set +e
err=$("$HMCRAD" run room/scene1-mesh.toml --photons 1000000000 --epoch-photons 20000 --out ck.h5 --resume ck.checkpoint.h5 -q 2>&1 >/dev/null); rc=$?
set -e
check "a resume with a changed mesh file exits 2" test $rc -eq 2
check "... naming the file" grep -q "mesh file room/meshes/scene1-room.mtl has changed" <<<"$err"
check "... and leaves the checkpoint" test -s ck.checkpoint.h5
set +e
err=$("$HMCRAD" export room.h5 --ply room.ply 2>&1 >/dev/null); rc=$?
set -e
check "export of a result whose mesh file changed exits 2, naming it" \
  bash -c "test $rc -eq 2 && grep -q 'scene1-room.mtl has changed' <<<\"$err\" && test ! -e room.ply"

# ---- the generated office -------------------------------------------------------------------------
python3 "$SRC/scripts/make-office.py" office-a > make-office.log
python3 "$SRC/scripts/make-office.py" office-b > /dev/null
check "the office generator is deterministic" cmp -s office-a/meshes/office.obj office-b/meshes/office.obj
check "config/office.toml is the generator's scene file" cmp -s office-a/office.toml "$SRC/config/office.toml"
triangles=$(grep -c '^f ' office-a/meshes/office.obj)
echo "office: $triangles triangles"
check "the office has about 10^5 triangles" test "$triangles" -ge 90000 -a "$triangles" -le 110000
"$HMCRAD" run office-a/office.toml --photons 20000 --out office.h5 -q
check "hmcrad runs the generated office" test -s office.h5
finish
