#!/usr/bin/env bash
# Throughput and scaling benchmarks (printed figures, not tests). Whole processes, paired and
# alternated, medians; the machine's load average is printed beside each set, since other work on the
# machine moves every figure.
#   1. scene1, 10^7 photons: 2 ranks vs 1 rank, and 1 rank x 2 threads vs 1 x 1; exchange share
#   2. the 2006-patch scene (scripts/make-boxes-scene.py), 3 x 10^6 photons: 2 ranks vs 1; exchange share
#   3. the office scene (scripts/make-office.py), same photons as the boxes: 2 ranks vs 1; exchange share;
#      the root's end of its 1-rank result on 1 and 2 threads (bench_result)
#   4. start-up: a 1-photon run of open-floor outside mpirun
#   5. the raw exchange cost (bench_reduce) and the tracer against bare Embree (bench_throughput)
# and, beside each scene's pair, the machine's own ceiling for it: two independent 1-rank jobs at once
# against one alone.
# Usage: scripts/bench-scaling.sh [repeats=3] [scene1 photons=1e7] [boxes photons=3e6]
# On a machine others are using, give the benchmark the cores: as root,
#   echo 0 > /proc/sys/kernel/sched_autogroup_enabled; nice -n -20 scripts/bench-scaling.sh
# (with autogroups on, nice only orders processes within one terminal session).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh release >/dev/null
source scripts/mpi-env.sh
bin=build/release/hmcrad
repeats=${1:-3}
photons=${2:-10000000}
box_photons=${3:-3000000}
work=$(mktemp -d /tmp/hmcrad-bench.XXXXXX)
# HMCRAD_BENCH_KEEP=DIR keeps the results (for scripts/cost-model.py, which fits the 1-rank runs).
trap 'if [[ -n ${HMCRAD_BENCH_KEEP:-} ]]; then mkdir -p "$HMCRAD_BENCH_KEEP" && cp "$work"/*.h5 "$HMCRAD_BENCH_KEEP"/; fi; rm -rf "$work"' EXIT
py=/usr/bin/python3
load() { echo "(load average $(cut -d' ' -f1-3 /proc/loadavg))"; }

# pair NAME SCENE PHOTONS "LAYOUT_A" "LAYOUT_B": LAYOUT = "ranks threads"; runs A and B alternately,
# `repeats` times, and prints the medians, the speed-up and B's exchange share.
pair() {
  local name=$1 scene=$2 n=$3 a=$4 b=$5
  echo "== $name: $n photons, $a vs $b (ranks threads), $repeats alternating pairs $(load)"
  for rep in $(seq "$repeats"); do
    for layout in "$a" "$b"; do
      read -r np threads <<<"$layout"
      # --bind-to none: Open MPI binds each rank to one core by default (for 2 ranks or fewer), which
      # would put a rank's threads on one core.
      local out="$work/$name-${np}x$threads-$rep" t0 t1
      t0=$(date +%s.%N)
      mpirun --bind-to none -np "$np" $bin run "$scene" --photons "$n" --threads "$threads" \
        --out "$out.h5" -q >"$out.log"
      t1=$(date +%s.%N)
      awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.3f\n", b - a}' >"$out.wall"  # the whole job: mpirun, start-up, epochs, the result written
      sed -n 's/.*each)://p' "$out.log" >"$out.ranks"
      sed -n 's/.*timeline[^:]*:\(.*\)/\1/p' "$out.log" >"$out.timeline"
    done
  done
  $py - "$work" "$name" "$a" "$b" "$repeats" <<'PY'
import h5py, sys, statistics
w, name, a, b, reps = sys.argv[1], sys.argv[2], sys.argv[3].split(), sys.argv[4].split(), int(sys.argv[5])
def files(l): return [h5py.File(f"{w}/{name}-{l[0]}x{l[1]}-{r}.h5") for r in range(1, reps + 1)]
def wall(f): return f["provenance"].attrs["seconds"]
fa, fb = files(a), files(b)
ta, tb = statistics.median(map(wall, fa)), statistics.median(map(wall, fb))
print(f"{a[0]} rank(s) x {a[1]} thread(s): median {ta:.2f} s; {b[0]} x {b[1]}: median {tb:.2f} s; "
      f"speed-up {ta / tb:.2f}x (pairs: {', '.join(f'{wall(x) / wall(y):.2f}' for x, y in zip(fa, fb))}) "
      "[the run's recorded seconds: its epochs]")
# The whole job as a user times it: mpirun's start, MPI and the scene on every rank, the epochs, and
# the root's results file (the serial part a run's recorded seconds leave out).
def job(l): return [float(open(f"{w}/{name}-{l[0]}x{l[1]}-{r}.wall").read()) for r in range(1, reps + 1)]
ja, jb = job(a), job(b)
print(f"whole job: {a[0]} x {a[1]} median {statistics.median(ja):.2f} s; {b[0]} x {b[1]} median {statistics.median(jb):.2f} s; "
      f"speed-up {statistics.median(ja) / statistics.median(jb):.2f}x (pairs: {', '.join(f'{x / y:.2f}' for x, y in zip(ja, jb))})")
for l in (a, b):
    t = open(f"{w}/{name}-{l[0]}x{l[1]}-1.timeline").read().strip()
    print(f"timeline of {l[0]} x {l[1]}, first run (s since each rank's start; per rank: scene and MPI ready, "
          f"tracer ready, first epoch closed, last epoch closed):{t}")
for label, fs in ((f"{b[0]}x{b[1]}", fb),):
    shares = []
    for f in fs:
        p = f["provenance"].attrs
        ex = p["reduce_seconds"] + p["decide_seconds"] + p["broadcast_seconds"]
        shares.append((ex / p["seconds"], p["reduce_seconds"], p["decide_seconds"], p["broadcast_seconds"], p["seconds"]))
    s = sorted(shares)[len(shares) // 2]
    f = fs[0]
    epochs = len(f["history/photons"])
    print(f"exchange on {label} (median run): reduce {s[1]:.3f} s (includes waiting for the slowest rank), "
          f"decide {s[2]:.3f} s, broadcast+apply {s[3]:.3f} s: {100 * s[0]:.1f}% of {s[4]:.2f} s wall; "
          f"{epochs} epochs, {f['provenance'].attrs['bytes_reduced'] / epochs / 1e6:.2f} MB in per epoch, "
          f"{f['history/nodes'][-1]} nodes at the end")
    # Which rank traced what: chunks are taken at run time, so a faster (or less busy) rank takes more.
    shares = [open(f"{w}/{name}-{b[0]}x{b[1]}-{r}.ranks").read().split() for r in range(1, reps + 1)]
    if len(b) and int(b[0]) > 1:
        print("photons per rank:", "; ".join(" / ".join(s) for s in shares))
PY
}

# ceiling NAME SCENE PHOTONS: the speed-up the machine itself allows for two ranks of this scene. One
# 1-rank job alone, then two independent 1-rank jobs started together (the same settings, nothing
# shared), alternated `repeats` times: 2 x alone / (the later of the two) is what two cores give two
# such processes, memory bandwidth and shared caches included, without any of hmcrad's exchange.
ceiling() {
  local name=$1 scene=$2 n=$3
  echo "== $name: the machine's ceiling, two independent 1-rank jobs at once vs one alone $(load)"
  for rep in $(seq "$repeats"); do
    local t0 t1 t2
    t0=$(date +%s.%N)
    $bin run "$scene" --photons "$n" --threads 1 --out "$work/$name-alone.h5" --force -q >/dev/null
    t1=$(date +%s.%N)
    $bin run "$scene" --photons "$n" --threads 1 --out "$work/$name-both-a.h5" --force -q >/dev/null &
    $bin run "$scene" --photons "$n" --threads 1 --out "$work/$name-both-b.h5" --force -q >/dev/null
    wait
    t2=$(date +%s.%N)
    awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN {printf "%.3f %.3f\n", b - a, c - b}'
  done | awk '{printf "%.4f %.2f %.2f\n", 2 * $1 / $2, $1, $2}' | sort -n |
    awk '{r[NR] = $1; line = line sprintf("%s%.2f (%.2f / %.2f s)", NR > 1 ? ", " : "", $1, $2, $3)}
      END {printf "ceiling: median %.2fx (sorted pairs: %s; alone / both)\n", r[int((NR + 1) / 2)], line}'
}

pair scene1 config/scene1.toml "$photons" "1 1" "2 1"
ceiling scene1 config/scene1.toml "$photons"
pair scene1-threads config/scene1.toml "$photons" "1 1" "1 2"
$py scripts/make-boxes-scene.py "$work/boxes.toml"
pair boxes "$work/boxes.toml" "$box_photons" "1 1" "2 1"
ceiling boxes "$work/boxes.toml" "$box_photons"
$py scripts/make-office.py "$work" >/dev/null
pair office "$work/office.toml" "$box_photons" "1 1" "2 1"
ceiling office "$work/office.toml" "$box_photons"
# The root's serial end of that office run (the display solution and the results file), on 1 thread
# and on the 2 that a 2-rank job gives it (docs/performance.md, "The end on every core of the job").
echo "== the root's end: bench_result on the first 1 x 1 office result $(load)"
build/release/bench_result "$work/office-1x1-1.h5" --threads 2 --repeats "$((2 * repeats + 1))"

echo "== start-up: hmcrad run config/open-floor.toml --photons 1, outside mpirun, 11 runs $(load)"
for k in $(seq 11); do
  /usr/bin/time -f "%e" $bin run config/open-floor.toml --photons 1 --out "$work/one.h5" --force -q 2>&1 >/dev/null
done | sort -n | awk '{t[NR] = $1} END {printf "median %.3f s, best %.3f s wall\n", t[int((NR + 1) / 2)], t[1]}'

echo "== raw exchange cost (bench_reduce, 2 ranks) $(load)"
mpirun -np 2 build/release/bench_reduce
echo "== tracer against bare Embree (bench_throughput 1e6, scene1) $(load)"
build/release/bench_throughput 1000000 --repeats "$repeats" | grep -E "^==|rays/s|ratio|\(best\)" || true

# The epoch size against error at equal photons (needs a 2 x 10^7-photon reference; set HMCRAD_BENCH_EPOCHS=1).
if [[ ${HMCRAD_BENCH_EPOCHS:-0} == 1 ]]; then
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
fi
