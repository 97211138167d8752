#!/usr/bin/env bash
# Faults on 2 ranks, each bounded in time: a full disk while writing a checkpoint and while writing the
# result, kill -9 of the root while a checkpoint is being written, SIGTERM (twice) during the final
# result write and during a checkpoint, a rank killed in the middle of the reduce, a byte flipped in a
# checkpoint. In each,
# every process has exited within 10 s of the fault with a clear message, and the last good checkpoint
# resumes to the uninterrupted result. Processes are held at the fault with HMCRAD_FAULT_HOLD
# (include/hmcrad/fault.hpp), never by sleeping; the disk is a 2.6 MB tmpfs (skips without root).
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
scene="$SRC/config/scene1.toml"
common=(--photons 600000 --epoch-photons 20000 -q)
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out ref.h5 >/dev/null

wait_rc() { set +e; wait "$1"; rc=$?; set -e; }
# Waits (up to 120 s) for FILE to exist while PID lives.
wait_for() {
  for _ in $(seq 1200); do [[ -e $1 ]] && return 0; kill -0 "$2" 2>/dev/null || return 1; sleep 0.1; done
  return 1
}
# Waits up to 10 s for PID to exit; rc = its exit code, or 124 if it was still running (then killed).
exits_within_10s() {
  for _ in $(seq 100); do kill -0 "$1" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$1" 2>/dev/null; then kill -9 "$1"; wait_rc "$1"; rc=124; else wait_rc "$1"; fi
}
# The hmcrad rank with MPI rank R under mpirun PID.
rank_pid() {
  local p
  for p in $(pgrep -P "$1"); do
    grep -qz "^OMPI_COMM_WORLD_RANK=$2$" "/proc/$p/environ" 2>/dev/null && { echo "$p"; return; }
  done
}
# No `hmcrad run ... --out OUT` is left that runs in this test's directory (the same test run from
# another checkout at the same time has its own directory, and its processes are not ours).
no_processes_left() {
  local p
  for p in $(pgrep -f "hmcrad run .*--out $1"); do [[ /proc/$p/cwd -ef $WORK ]] && return 1; done
  return 0
}
# start_held POINT:N NAME OUT ERR [ARGS...]: a 2-rank run in the background, held at fault POINT:N
# until the file NAME is removed (HMCRAD_FAULT_HOLD); returns once it is held. pid = mpirun's.
start_held() {
  local spec=$1 name=$2 out=$3 err=$4
  shift 4
  HMCRAD_FAULT_HOLD=$spec:$WORK/$name mpirun -np 2 -x HMCRAD_FAULT_HOLD "$HMCRAD" run "$scene" "${common[@]}" \
    "$@" >"$out" 2>"$err" &
  pid=$!
  wait_for "$name" $pid
}

mkdir small
if ! mount -t tmpfs -o size=2600k tmpfs small 2>/dev/null; then echo "FAIL: cannot mount a tmpfs (run the suite as root, as CI does)"; exit 1; fi
trap 'umount -l "$WORK/small" 2>/dev/null; rm -rf "$WORK"' EXIT
fill() { dd if=/dev/zero of=small/filler bs=4k 2>/dev/null || true; }  # until the disk is full

# 1. Disk full while writing a checkpoint: the root is held as its first checkpoint (into the tmpfs)
#    is written but not yet renamed; the disk is filled meanwhile, so the second one fails.
start_held write:1 hold1 out1.txt err1.txt --out d1.h5 --checkpoint small/d1.checkpoint.h5 --checkpoint-every 1
fill
rm -f hold1
exits_within_10s $pid
check "disk full during a checkpoint: every rank exits within 10 s, non-zero" bash -c "test $rc -ne 0 -a $rc -ne 124"
check "... the root's message names the checkpoint and the full disk" \
  bash -c "grep -q 'd1.checkpoint.h5' err1.txt && grep -qi 'no space left\|disk full' err1.txt"
check "... no temporary file is left" bash -c "! ls small/*.tmp 2>/dev/null | grep -q ."
check "... no process is left" no_processes_left d1.h5
rm -f small/filler
"$HMCRAD" run "$scene" "${common[@]}" --out d1.h5 --checkpoint small/d1.checkpoint.h5 --resume small/d1.checkpoint.h5 \
  >/dev/null
check "... the last good checkpoint resumes to the uninterrupted result" same_result ref.h5 d1.h5

# 2. Disk full while writing the result (checkpoints go elsewhere and stay).
fill
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out small/d2.h5 --checkpoint d2.checkpoint.h5 \
  --checkpoint-every 5 >/dev/null 2>err2.txt &
pid=$!
wait_rc $pid
check "disk full during the result write: exits non-zero" test "$rc" -ne 0
check "... with a message naming the result and the full disk" \
  bash -c "grep -q 'small/d2.h5' err2.txt && grep -qi 'no space left\|disk full' err2.txt"
check "... no result and no temporary file are left" bash -c "test ! -e small/d2.h5 && ! ls small/*.tmp 2>/dev/null | grep -q ."
check "... the last checkpoint is kept" test -s d2.checkpoint.h5
rm -f small/filler
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out d2.h5 --checkpoint d2.checkpoint.h5 \
  --resume d2.checkpoint.h5 >/dev/null
check "... and resumes to the uninterrupted result" same_result ref.h5 d2.h5

# 3. kill -9 of the root while it writes its third checkpoint (held after the data, before the rename).
start_held write:3 hold3 /dev/null err3.txt --out k.h5 --checkpoint-every 1
kill -9 "$(rank_pid $pid 0)"
exits_within_10s $pid
check "kill -9 of the root mid-checkpoint: every process exits within 10 s, non-zero" \
  bash -c "test $rc -ne 0 -a $rc -ne 124"
check "... mpirun names the rank that was killed" grep -q "rank 0 .*signal 9" err3.txt
check "... no process is left" no_processes_left k.h5
check "... no result is written" test ! -e k.h5
rm -f hold3
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out k.h5 --resume k.checkpoint.h5 >/dev/null
check "... the checkpoint before it resumes to the uninterrupted result" same_result ref.h5 k.h5
check "... and the stale temporary file is cleaned" test ! -e k.checkpoint.h5.tmp

# 4. SIGTERM, twice, to every rank while the root writes the final result.
start_held write:1 hold4 /dev/null err4.txt --out t.h5
pkill -TERM -P $pid || true
pkill -TERM -P $pid || true
rm -f hold4
exits_within_10s $pid
check "SIGTERM twice during the final write: the run still ends within 10 s with exit 0" test "$rc" -eq 0
check "... and its result equals the uninterrupted one" same_result ref.h5 t.h5
check "... no temporary file is left" bash -c "! ls ./*.tmp 2>/dev/null | grep -q ."

# 4b. SIGTERM twice to every rank while the root writes a periodic checkpoint: one stop, at the next
#     epoch boundary, with a checkpoint that resumes to the uninterrupted result.
start_held write:2 hold4b /dev/null err4b.txt --out tt.h5 --checkpoint-every 1
pkill -TERM -P $pid || true
pkill -TERM -P $pid || true
rm -f hold4b
exits_within_10s $pid
check "SIGTERM twice mid-run: exits within 10 s with the checkpoint code 75" test "$rc" -eq 75
check "... saying where the checkpoint is" grep -q "stopped on request.*tt.checkpoint.h5" err4b.txt
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out tt.h5 --resume tt.checkpoint.h5 >/dev/null
check "... and resumes to the uninterrupted result" same_result ref.h5 tt.h5

# 5. A rank killed while the root waits in the reduce (rank 1 held just before its 10th reduce).
start_held reduce:10 hold5 /dev/null err5.txt --out r.h5 --checkpoint-every 3
kill -9 "$(rank_pid $pid 1)"
exits_within_10s $pid
check "a rank killed mid-reduce: every process exits within 10 s, non-zero" bash -c "test $rc -ne 0 -a $rc -ne 124"
check "... mpirun names the rank that was killed" grep -q "rank 1 .*signal 9" err5.txt
check "... no process is left" no_processes_left r.h5
rm -f hold5
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out r.h5 --resume r.checkpoint.h5 >/dev/null
check "... the last checkpoint resumes to the uninterrupted result" same_result ref.h5 r.h5

# 6. A byte flipped anywhere in a checkpoint is refused on resume, naming the file. The checkpoint:
#    a stop requested while the first periodic one is being written.
start_held write:1 hold6 /dev/null /dev/null --out f.h5 --checkpoint-every 2
kill -USR1 $pid
rm -f hold6
wait_rc $pid
check "a stop during a checkpoint exits 75 with a checkpoint" bash -c "test $rc -eq 75 && test -s f.checkpoint.h5"
size=$(stat -c %s f.checkpoint.h5)
for offset in 3 100 600 $((size / 3)) $((size / 2)) $((size - 10)); do
  cp f.checkpoint.h5 flip.h5
  byte=$(od -An -tu1 -j "$offset" -N1 flip.h5 | tr -d ' ')
  printf "$(printf '\\%03o' $(((byte + 1) % 256)))" | dd of=flip.h5 bs=1 seek="$offset" conv=notrunc 2>/dev/null
  set +e
  err=$("$HMCRAD" run "$scene" "${common[@]}" --out flip-out.h5 --checkpoint flip.h5 --resume flip.h5 2>&1 >/dev/null)
  rc=$?
  set -e
  check "a byte flipped at $offset of $size is refused with exit 2, naming the file" \
    bash -c "test $rc -eq 2 && grep -q 'flip.h5' <<<'$err'"
done
finish
