#!/usr/bin/env bash
# Triangle elements end to end, on config/scene2-triangles.toml (scene2 as triangle patches and lights):
# identical results for 1 and 2 ranks (uniform and adaptive), probe, render and export on triangle
# hierarchies, and a check that the rank comparison can fail.
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
scene="$SRC/config/scene2-triangles.toml"
photons=${HMCRAD_E2E_PHOTONS:-60000}
for method in uniform variance+multistage; do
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
finish
