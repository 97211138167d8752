#!/usr/bin/env bash
# Regenerates the README images in docs/images/: scene1 (the configured multichannel+multistage
# method, 10^6 photons) and scene2 are run on 2 ranks, then rendered at 640 x 512 through the scenes'
# camera: scene1 constant per leaf with the leaf edges drawn (as the paper's Figures 6/7), scene1
# interpolated, scene2 interpolated. Only the PNG previews are committed; the results and the linear
# OpenEXR images stay in results/images/ (ignored by git).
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
du -ch docs/images/*.png | tail -1 | sed 's/^/make-images: docs\/images total /' >&2
