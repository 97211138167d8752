#!/usr/bin/env bash
# Regenerates the README images in docs/images/: scene1 and scene2 (the scene files' method, 10^6
# photons) are run on 2 ranks, then rendered at 640 x 512 through the scenes' camera, tone-mapped (ACES):
# scene1 constant per leaf with the leaf edges drawn, scene1 interpolated, scene2 interpolated, the
# caustic from above; the equivalents of the paper's Figures 6-9 (scene1 at 1.25 x 10^5 photons with
# count, without and with multistage, leaf edges drawn; the final count+multistage mesh at 10^6 photons
# and its interpolated triangulation); and a screenshot of `hmcrad view` in headless Chromium. Only the
# PNGs are committed; the results and the linear OpenEXR images stay in results/images/ (ignored by git).
# Usage: scripts/make-images.sh [extra 'hmcrad run' flags, e.g. --seed 2]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh release
source scripts/mpi-env.sh
hmcrad=build/release/hmcrad
work=results/images
mkdir -p "$work" docs/images

for scene in scene1 scene2; do
  echo "make-images: running config/$scene.toml (10^6 photons, 2 ranks)" >&2
  mpirun -np 2 "$hmcrad" run "config/$scene.toml" --photons 1000000 --out "$work/$scene.h5" --force -q "$@"
done

render() {  # render RESULT NAME [flags...]
  local result=$1 name=$2
  shift 2
  "$hmcrad" render "$work/$result.h5" --out "$work/$name.exr" --width 640 --height 512 --force "$@"
  cp "$work/$name.png" "docs/images/$name.png"
}
render scene1 scene1-constant-mesh --show-mesh
render scene1 scene1-interpolated --interpolate
render scene2 scene2-interpolated --interpolate
# The scene camera does not frame the caustic: this view looks down at it and the sphere's shadow.
render scene1 scene1-caustic --interpolate --eye 2.5 3.8 4.9 --look-at 3.4 0 3.0
# A real model nobody here wrote: assimp's 2CylinderEngine glTF (110,336 triangle elements) in a lit room.
"$hmcrad" run config/engine.toml --photons 1000000 --out "$work/engine.h5" --force -q "$@"
render engine engine-interpolated --interpolate

# The paper's Figures 6-9, its method and budget: count from the root, 1.25 x 10^5 photons without and
# with multistage; then the multistage mesh at 10^6 photons and its triangulation.
for m in count count+multistage; do
  "$hmcrad" run config/scene1.toml --method "$m" --min-depth 0 --photons 125000 --out "$work/fig-$m.h5" --force -q "$@"
done
"$hmcrad" run config/scene1.toml --method count+multistage --min-depth 0 --photons 1000000 --out "$work/fig-final.h5" --force -q "$@"
render fig-count paper-figure6-count-125k --show-mesh
render fig-count+multistage paper-figure7-multistage-125k --show-mesh
render fig-final paper-figure8-final-mesh --show-mesh
render fig-final paper-figure9-interpolated --interpolate

# The viewer, from the scene camera with its panel (headless Chromium renders WebGL with SwiftShader).
if command -v chromium >/dev/null; then
  "$hmcrad" view "$work/scene1.h5" --out "$work/view" --force -q
  chromium --headless --no-sandbox --disable-gpu --use-gl=swiftshader --enable-unsafe-swiftshader --hide-scrollbars \
    --window-size=640,512 --virtual-time-budget=8000 --screenshot="$PWD/docs/images/viewer.png" \
    "file://$PWD/$work/view/index.html?mode=interpolated&pick=330,470" 2>/dev/null
fi
du -ch docs/images/*.png | tail -1 | sed 's/^/make-images: docs\/images total /' >&2
