#!/usr/bin/env bash
# Checkpoint and restart: a stop request (SIGUSR1 to mpirun, as Slurm sends it; SIGTERM to the ranks,
# as scancel does) checkpoints at the next epoch boundary and exits 75; resuming, with another rank
# count, ends bit-identical to an uninterrupted run. kill -9 of one rank leaves the last checkpoint
# valid. Truncated, foreign-scene and foreign-method checkpoints are refused.
source "$(dirname "$0")/lib/common.bash"
cd "$WORK"
scene="$SRC/config/scene1.toml"
photons=${HMCRAD_E2E_PHOTONS:-10000000}
common=(--photons "$photons" --epoch-photons 50000 -q)

mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out ref.h5 >/dev/null

# Waits for the checkpoint of a background mpirun, returns its exit code.
wait_rc() { set +e; wait "$1"; rc=$?; set -e; }  # sets rc (wait must run in this shell)

# 1. SIGUSR1 to mpirun, forwarded to the ranks.
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out int.h5 >/dev/null &
pid=$!
sleep 2
kill -USR1 $pid
wait_rc $pid
check "SIGUSR1 to mpirun exits with the checkpoint code 75" test "$rc" -eq 75
check "... leaving a checkpoint and no result" bash -c "test -s int.checkpoint.h5 && test ! -e int.h5"

# 2. Resume on 3 ranks, then SIGTERM straight to the ranks.
mpirun -np 3 "$HMCRAD" run "$scene" "${common[@]}" --out int.h5 --resume int.checkpoint.h5 >/dev/null &
pid=$!
sleep 2
pkill -TERM -P $pid || true
wait_rc $pid
check "SIGTERM to the ranks exits 75 after resuming on 3 ranks" test "$rc" -eq 75

# 3. Finish on 1 rank: the result equals the uninterrupted 2-rank run.
"$HMCRAD" run "$scene" "${common[@]}" --out int.h5 --resume int.checkpoint.h5 >/dev/null
check "stop, resume on 3 ranks, stop, resume on 1 rank == uninterrupted" same_result ref.h5 int.h5
check "the finished run removes its superseded checkpoint" test ! -e int.checkpoint.h5

# 4. kill -9 of one rank while periodic checkpoints are being written.
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out k.h5 --checkpoint-every 3 >/dev/null 2>&1 &
pid=$!
for _ in $(seq 100); do [[ -s k.checkpoint.h5 ]] && break; sleep 0.1; done
sleep 1
victim=$(pgrep -P $pid | tail -n 1)
kill -9 "$victim"
wait_rc $pid
check "kill -9 of a rank ends the job with an error" test "$rc" -ne 0
check "... no result is written" test ! -e k.h5
check "... the last checkpoint is a complete hmcrad checkpoint" bash -c "h5dump -a /filetype k.checkpoint.h5 | grep -q hmcrad-checkpoint"
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out k.h5 --resume k.checkpoint.h5 >/dev/null
check "the last checkpoint before kill -9 resumes to the uninterrupted result" same_result ref.h5 k.h5

# 5. Refusals.
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out c.h5 --checkpoint-every 2 >/dev/null &
pid=$!
for _ in $(seq 100); do [[ -s c.checkpoint.h5 ]] && break; sleep 0.1; done
kill -USR1 $pid; wait_rc $pid
size=$(stat -c %s c.checkpoint.h5)
head -c $((size / 2)) c.checkpoint.h5 > truncated.h5
set +e
err=$("$HMCRAD" run "$scene" "${common[@]}" --out t.h5 --resume truncated.h5 2>&1 >/dev/null); rc=$?
set -e
check "a truncated checkpoint is refused with exit 2" test "$rc" -eq 2
check "... naming the file" grep -q "truncated.h5" <<<"$err"
set +e
err=$("$HMCRAD" run "$scene" "${common[@]}" --method count --out t.h5 --resume c.checkpoint.h5 2>&1 >/dev/null); rc=$?
set -e
check "a checkpoint of another method is refused" bash -c "test $rc -eq 2 && grep -q 'method' <<<'$err'"
set +e
err=$("$HMCRAD" run "$SRC/config/scene2.toml" "${common[@]}" --out t.h5 --resume c.checkpoint.h5 2>&1 >/dev/null); rc=$?
set -e
check "a checkpoint of another scene is refused" bash -c "test $rc -eq 2 && grep -q 'another scene' <<<'$err'"
cp c.checkpoint.h5 future.h5
/usr/bin/python3 -c "import h5py; f = h5py.File('future.h5', 'r+'); f.attrs['format_version'] = 99"
set +e
err=$("$HMCRAD" run "$scene" "${common[@]}" --out t.h5 --resume future.h5 2>&1 >/dev/null); rc=$?
set -e
check "a checkpoint of another format version is refused" bash -c "test $rc -eq 2 && grep -q 'format version 99' <<<'$err'"
check "refusals write nothing" test ! -e t.h5
finish
