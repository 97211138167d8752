#!/usr/bin/env bash
# Triangle elements end to end, on config/scene2-triangles.toml (scene2 as triangle patches and lights):
# identical results for 1 and 2 ranks (uniform and every criterion), probe, render and export on triangle
# hierarchies, and a check that the rank comparison can fail.
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
scene="$SRC/config/scene2-triangles.toml"
photons=${HMCRAD_E2E_PHOTONS:-60000}
for method in uniform count multichannel+multistage variance+multistage; do
  for np in 1 2; do
    mpirun -np $np "$HMCRAD" run "$scene" --method "$method" --photons "$photons" --epoch-photons 5000 \
      --out "$method-$np.h5" -q >/dev/null
  done
  check "triangles $method: -np 2 equals -np 1" same_result "$method-1.h5" "$method-2.h5"
done
check "the comparison can fail: another seed differs" bash -c \
  "'$HMCRAD' run '$scene' --photons $photons --epoch-photons 5000 --seed 7 --out other.h5 -q >/dev/null &&
   ! h5diff -q --exclude-path /provenance variance+multistage-1.h5 other.h5"
r=variance+multistage-1.h5
check "the result stores triangle leaves (cell 1 and 2)" bash -c \
  "h5dump -d /leaves/cell $r | grep -q ' 1' && h5dump -d /leaves/cell $r | grep -q ' 2'"
check "adaptive refinement split triangles" bash -c "test \$(h5dump -d /leaves/cell $r | grep -o '[0-9]' | wc -l) -gt 100"

# Probe: a point on the floor under the lights and one on the far wall, both in the floor's two halves.
printf 'x,y,z\n1.5,0,2.5\n3.5,0,2.5\n2.5,2,0\n' > points.csv
"$HMCRAD" probe "$r" --points points.csv > probe.csv
check "probe finds every point on a triangle patch" test "$(wc -l < probe.csv)" -eq 4
check "probe gives positive irradiance on the floor" \
  awk -F, 'NR > 1 && NR < 4 { if (!($5 > 0)) bad = 1 } END { exit bad }' probe.csv
check "probe names the triangle patches" grep -q "floor.a\|floor.b" probe.csv

"$HMCRAD" probe "$r" --points points.csv --interpolate > probe-i.csv
check "interpolated probe gives positive irradiance on the floor" \
  awk -F, 'NR > 1 && NR < 4 { if (!($5 > 0)) bad = 1 } END { exit bad }' probe-i.csv

"$HMCRAD" render "$r" --out view.exr --width 64 --height 48 --spp 1 >/dev/null
check "render writes the image and its preview" bash -c "test -s view.exr && test -s view.png"
"$HMCRAD" render "$r" --out mesh-view.exr --width 64 --height 48 --spp 1 --interpolate --show-mesh >/dev/null
check "interpolated render with the leaf edges writes its image" test -s mesh-view.png
"$HMCRAD" export "$r" --ply mesh.ply >/dev/null
check "export writes a PLY mesh with faces" bash -c "grep -aq 'element face' mesh.ply && test \$(grep -a 'element face' mesh.ply | cut -d' ' -f3) -gt 100"
"$HMCRAD" export "$r" --ply smooth.ply --interpolate >/dev/null
check "interpolated export has more faces than leaves (fans)" bash -c \
  "test \$(grep -a 'element face' smooth.ply | cut -d' ' -f3) -gt \$(grep -a 'element face' mesh.ply | cut -d' ' -f3)"

# Start depth follows patch size: a 20 x 20 m room with 400 small boxes (2000 faces of 0.25 m^2, 2006
# patches) starts with 16 leaves on each of the floor and ceiling, 4 on each 20 x 4 m wall (its cells
# closest to the floor's) and one on each box face: 2048 leaves, not 16 x 2006 = 32,096. After 200
# photons nothing has split yet (no node reaches the first stage's hits).
python3 - <<'PY' > boxes.toml
print('[run]\nphotons = 2000\n')
walls = [((0, 0, 0), (0, 0, 20), (20, 0, 0)), ((0, 4, 0), (20, 0, 0), (0, 0, 20)),
         ((0, 0, 0), (0, 4, 0), (0, 0, 20)), ((20, 0, 0), (0, 0, 20), (0, 4, 0)),
         ((0, 0, 0), (20, 0, 0), (0, 4, 0)), ((0, 0, 20), (0, 4, 0), (20, 0, 0))]
for k, (o, u, v) in enumerate(walls):
    print(f'[[patch]]\nname = "room{k}"\norigin = {list(o)}\nedge_u = {list(u)}\nedge_v = {list(v)}\nreflectance = [0.5, 0.5, 0.5]\n')
for i in range(20):
    for j in range(20):
        x, z = 0.5 + i, 0.5 + j
        print(f'[[box]]\nname = "b{i}-{j}"\nmin = [{x - 0.25}, 0, {z - 0.25}]\nmax = [{x + 0.25}, 0.5, {z + 0.25}]\n'
              'reflectance = [0.5, 0.5, 0.5]\nomit = ["bottom"]\n')
print('[[light]]\nname = "lamp"\norigin = [9, 3.99, 9]\nedge_u = [2, 0, 0]\nedge_v = [0, 0, 2]\npower = [100, 100, 100]')
PY
"$HMCRAD" run boxes.toml --photons 200 --epoch-photons 200 --out boxes.h5 -q >/dev/null
leaves=$(h5dump -d /leaves/patch boxes.h5 | grep -o 'DATASPACE  SIMPLE { ( [0-9]*' | grep -o '[0-9]*$')
check "400 boxes start with 2048 leaves, not 32,096 (got $leaves)" test "$leaves" -eq 2048
finish
