#!/usr/bin/env bash
# Issue-4 benchmarks (printed figures, not tests): 1 rank vs 2 ranks on scene1 with 10^7 photons, the
# share of wall time in the epoch exchange (reduce + decide + broadcast), bytes per epoch, the raw
# reduce/broadcast cost on this machine, and the effect of the epoch size on error at equal photons.
# Usage: scripts/bench-scaling.sh [photons=1e7]   (run on an otherwise idle machine; repeat, compare within one run)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh release >/dev/null
source scripts/mpi-env.sh
bin=build/release/hmcrad
photons=${1:-10000000}
work=$(mktemp -d /tmp/hmcrad-bench.XXXXXX)
trap 'rm -rf "$work"' EXIT
py=/usr/bin/python3

echo "== raw exchange cost (bench_reduce, 2 ranks)"
mpirun -np 2 build/release/bench_reduce

echo "== scaling: scene1, $photons photons, default epochs (alternating, 2 repetitions)"
for rep in 1 2; do
  for np in 1 2; do
    mpirun -np $np $bin run config/scene1.toml --photons "$photons" --out "$work/np$np-$rep.h5" -q >/dev/null
  done
done
$py - "$work" <<'PY'
import h5py, sys, statistics
w = sys.argv[1]
t = {np: [h5py.File(f"{w}/np{np}-{r}.h5")["provenance"].attrs["seconds"] for r in (1, 2)] for np in (1, 2)}
print(f"1 rank: {min(t[1]):.2f} s (best of 2), 2 ranks: {min(t[2]):.2f} s; speed-up {min(t[1]) / min(t[2]):.2f}x")
f = h5py.File(f"{w}/np2-1.h5")
p = f["provenance"].attrs
epochs = len(f["history/photons"])
ex = p["reduce_seconds"] + p["decide_seconds"] + p["broadcast_seconds"]
print(f"exchange on 2 ranks: reduce {p['reduce_seconds']:.3f} s (includes waiting for the slower rank), "
      f"decide {p['decide_seconds']:.3f} s, broadcast+apply {p['broadcast_seconds']:.3f} s = "
      f"{ex:.3f} s, {100 * ex / p['seconds']:.1f}% of {p['seconds']:.2f} s wall")
nodes = f["history/nodes"][:]
print(f"{epochs} epochs; bytes reduced per epoch: mean {p['bytes_reduced'] / epochs / 1e6:.2f} MB, "
      f"last {nodes[-2] * 56 / 1e6:.2f} MB ({nodes[-2]} nodes x 7 x 8 B); "
      f"broadcast per epoch: mean {p['bytes_broadcast'] / epochs:.0f} B")
PY

echo "== epoch size against error: scene1, 10^6 photons, multichannel+multistage, 3 seeds"
ref=results/reference/scene1-d6-n20000000.h5
[[ -f $ref ]] || mpirun -np 2 $bin reference config/scene1.toml --depth 6 --photons 20000000 -q >/dev/null
for e in 0 10000 100000 1000000; do
  for seed in 1 2 3; do
    $bin run config/scene1.toml --photons 1000000 --seed $seed --epoch-photons $e --out "$work/e$e-$seed.h5" -q >/dev/null &
    [[ $seed == 2 ]] && wait
  done
  wait
  for seed in 1 2 3; do $bin error "$work/e$e-$seed.h5" --reference $ref --csv | awk -F, -v e=$e '/interpolated/ {print e, $5}'; done
done | awk '{s[$1] += $2; n[$1]++} END {for (e in s) printf "epoch_photons %8s (0 = growing): mean interpolated error %.4f over %d seeds\n", e, s[e] / n[e], n[e]}' | sort -k2 -n
