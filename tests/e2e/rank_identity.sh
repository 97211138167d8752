#!/usr/bin/env bash
# Identical results for any rank count: -np 1, 2, 3, 4 write the same datasets for every method on
# scene1 and scene2 (photon i draws from (seed, i), epochs are global, tallies are exact integers).
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
photons=${HMCRAD_E2E_PHOTONS:-60000}
for scene in scene1 scene2; do
  for method in uniform count multichannel count+multistage multichannel+multistage variance variance+multistage; do
    for np in 1 2 3 4; do
      mpirun -np $np "$HMCRAD" run "$SRC/config/$scene.toml" --method "$method" --photons "$photons" \
        --epoch-photons 5000 --out "$scene-$method-$np.h5" -q >/dev/null
    done
    for np in 2 3 4; do
      check "$scene $method: -np $np equals -np 1" same_result "$scene-$method-1.h5" "$scene-$method-$np.h5"
    done
  done
done
check "the comparison can fail: another seed differs" bash -c \
  "'$HMCRAD' run '$SRC/config/scene1.toml' --photons $photons --epoch-photons 5000 --seed 7 --out other.h5 -q >/dev/null &&
   ! h5diff -q --exclude-path /provenance scene1-multichannel+multistage-1.h5 other.h5"
finish
