#!/usr/bin/env bash
# Identical results for any rank count: -np 1, 2, 3, 4 write the same datasets (the linear moments
# among them) for every method on scene1 and scene2 (photon i draws from (seed, i), epochs are global, tallies are exact integers).
# Also for any ranks x threads (1x2, 2x2), with one rank slowed down (the load balance gives it fewer
# photons, the result stays), and with Embree's kernels for other CPU types (sse4.2, avx2).
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
photons=${HMCRAD_E2E_PHOTONS:-60000}
for scene in scene1 scene2; do
  for method in uniform count multichannel count+multistage multichannel+multistage variance variance+multistage variance+multistage+linear; do
    for np in 1 2 3 4; do
      mpirun -np $np "$HMCRAD" run "$SRC/config/$scene.toml" --method "$method" --photons "$photons" \
        --epoch-photons 5000 --out "$scene-$method-$np.h5" -q >/dev/null
    done
    for np in 2 3 4; do
      check "$scene $method: -np $np equals -np 1" same_result "$scene-$method-1.h5" "$scene-$method-$np.h5"
    done
  done
done
# Ranks x threads: 1x2 and 2x2 against 1x1, for the default method and the uniform grid.
for scene in scene1 scene2; do
  for method in uniform variance+multistage; do
    for layout in "1 2" "2 2"; do
      read -r np threads <<<"$layout"
      mpirun -np $np "$HMCRAD" run "$SRC/config/$scene.toml" --method "$method" --photons "$photons" \
        --epoch-photons 5000 --threads $threads --out "$scene-$method-${np}x$threads.h5" -q >/dev/null
      check "$scene $method: $np rank(s) x $threads threads equals 1 x 1" \
        same_result "$scene-$method-1.h5" "$scene-$method-${np}x$threads.h5"
    done
  done
done

# A slowed rank: rank 1 sleeps 200 us per photon it takes (a photon costs ~1 us here), so the shared
# counter hands it fewer chunks; the result is still the 1-rank one.
mpirun -np 2 -x HMCRAD_TEST_SLOW_RANK=1:200 "$HMCRAD" run "$SRC/config/scene1.toml" --method variance+multistage \
  --photons "$photons" --epoch-photons 5000 --threads 1 --out slowed.h5 -q > slowed.log
check "a slowed rank: 2 ranks equal 1 rank" same_result scene1-variance+multistage-1.h5 slowed.h5
read -r fast slow < <(sed -n 's/.*per rank ([0-9]* thread(s) each): *//p' slowed.log)
echo "photons traced: rank 0 $fast, rank 1 (slowed) $slow"
check "... and the slowed rank traced fewer photons" test "${slow:-0}" -lt "${fast:-0}"
check "... which add up to the run's" test $((fast + slow)) -eq "$photons"

# Embree's kernels for other CPU types give the same result: only which shape a ray hit comes from
# Embree, the hit is recomputed in double. Embree's verbose report shows the kernels it chose, so the
# check also sees that the configuration reached it (an unknown ISA would silently fall back to SSE2).
for scene in scene1 scene2; do
  for isa in sse4.2 avx2; do
    HMCRAD_EMBREE_CONFIG="isa=$isa,verbose=1" "$HMCRAD" run "$SRC/config/$scene.toml" --method variance+multistage \
      --photons "$photons" --epoch-photons 5000 --threads 1 --out "$scene-$isa.h5" -q > "$scene-$isa.log"
    check "$scene: Embree isa=$isa equals the default kernels" same_result "$scene-variance+multistage-1.h5" "$scene-$isa.h5"
  done
done
check "Embree ran SSE4.2 kernels when asked" bash -c \
  "grep -E '^ +ISA +:' scene1-sse4.2.log | tail -n 1 | grep -q 'SSE4.2' && ! grep -E '^ +ISA +:' scene1-sse4.2.log | tail -n 1 | grep -q AVX"
check "Embree ran AVX2 kernels when asked" bash -c \
  "grep -E '^ +ISA +:' scene1-avx2.log | tail -n 1 | grep -q 'AVX2' && ! grep -E '^ +ISA +:' scene1-avx2.log | tail -n 1 | grep -q AVX512"

check "the comparison can fail: another seed differs" bash -c \
  "'$HMCRAD' run '$SRC/config/scene1.toml' --photons $photons --epoch-photons 5000 --seed 7 --out other.h5 -q >/dev/null &&
   ! h5diff -q --exclude-path /provenance scene1-multichannel+multistage-1.h5 other.h5"
finish
