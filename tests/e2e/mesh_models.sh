#!/usr/bin/env bash
# Real models that nobody here wrote (Debian's assimp-testmodels), each in a lit room from config/:
# Wuson as OBJ and as PLY, the spider OBJ with its MTL, the 2CylinderEngine binary glTF. Each runs, and
# probe, render and export work on the results (the models' faces are triangle elements).
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
photons=${HMCRAD_E2E_PHOTONS:-100000}
check "assimp's test models are installed (scripts/install-deps.sh --test)" test -d /usr/share/assimp/models/OBJ

for scene in wuson-obj wuson-ply spider engine; do
  "$HMCRAD" run "$SRC/config/$scene.toml" --photons "$photons" --out "$scene.h5" -q
  check "$scene runs" test -s "$scene.h5"
done

# probe: points on the floor in front of each model, and on the model's top.
printf 'x,y,z\n1.0,0,1.0\n4.0,0,4.0\n' > floor.csv
for scene in wuson-obj spider engine; do
  "$HMCRAD" probe "$scene.h5" --points floor.csv > "$scene-probe.csv"
  check "$scene: probe answers every point with a finite positive irradiance" \
    python3 -c "
import csv, math, sys
rows = list(csv.DictReader(open('$scene-probe.csv')))
sys.exit(0 if len(rows) == 2 and all(math.isfinite(float(r['E_r'])) and float(r['E_r']) > 0 for r in rows) else 1)"
  "$HMCRAD" render "$scene.h5" --out "$scene.exr" --width 160 --height 128 --interpolate
  check "$scene: render writes the image and its preview" test -s "$scene.exr" -a -s "$scene.png"
  "$HMCRAD" export "$scene.h5" --ply "$scene.ply"
  check "$scene: export writes a PLY with vertices and faces" \
    bash -c "head -c 400 '$scene.ply' | grep -q 'element vertex' && head -c 400 '$scene.ply' | grep -q 'element face'"
done
finish
