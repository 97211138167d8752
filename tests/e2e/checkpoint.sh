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

# Readiness, never a fixed sleep: a run is past its start-up once it has written a checkpoint (a new
# file at that path: checkpoints are renamed into place, so the inode changes). Waits up to 120 s.
inode() { stat -c %i "$1" 2>/dev/null || echo none; }
wait_new_file() {  # wait_new_file PATH OLD_INODE PID
  for _ in $(seq 1200); do
    [[ -s $1 && $(inode "$1") != "$2" ]] && return 0
    kill -0 "$3" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}

# 1. SIGUSR1 to mpirun, forwarded to the ranks.
mpirun -np 2 "$HMCRAD" run "$scene" "${common[@]}" --out int.h5 --checkpoint-every 1 >/dev/null &
pid=$!
check "the first run writes a checkpoint (its readiness signal)" wait_new_file int.checkpoint.h5 none $pid
kill -USR1 $pid
wait_rc $pid
check "SIGUSR1 to mpirun exits with the checkpoint code 75" test "$rc" -eq 75
check "... leaving a checkpoint and no result" bash -c "test -s int.checkpoint.h5 && test ! -e int.h5"

# A new run with the same --out must not touch the checkpoint: it is refused, naming the way on.
cp int.checkpoint.h5 keep.h5
set +e
err=$("$HMCRAD" run "$scene" --photons 100000 -q --out int.h5 2>&1 >/dev/null); rc=$?
set -e
check "a new run over an existing checkpoint is refused with exit 2" test "$rc" -eq 2
check "... saying how to continue it" grep -q -- "--resume int.checkpoint.h5" <<<"$err"
check "... and the checkpoint is untouched" cmp -s int.checkpoint.h5 keep.h5

# 2. Resume on 3 ranks, then SIGTERM straight to the ranks once the resumed run has checkpointed.
before=$(inode int.checkpoint.h5)
mpirun -np 3 "$HMCRAD" run "$scene" "${common[@]}" --out int.h5 --resume int.checkpoint.h5 --checkpoint-every 1 \
  >/dev/null &
pid=$!
check "the resumed run writes a checkpoint (its readiness signal)" wait_new_file int.checkpoint.h5 "$before" $pid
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
wait_new_file k.checkpoint.h5 none $pid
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
wait_new_file c.checkpoint.h5 none $pid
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
# Every setting that affects the result is checked by name (only photons may change on resume).
for change in "--epoch-photons 40000" "--max-nodes 100000" "--max-depth 10" "--min-depth 1" "--confidence 0.2" \
              "--seed 2" "--roulette-weight 0.2" "--max-path-length 50" "--absorption pattanaik"; do
  flag=${change%% *}; name=${flag#--}; name=${name//-/_}
  set +e
  # shellcheck disable=SC2086
  epochs=(--epoch-photons 50000); [[ $flag == --epoch-photons ]] && epochs=()
  err=$("$HMCRAD" run "$scene" --photons "$photons" -q "${epochs[@]}" $change --out t.h5 --resume c.checkpoint.h5 \
    2>&1 >/dev/null); rc=$?
  set -e
  check "a resume with $change is refused (exit 2), naming $name" \
    bash -c "test $rc -eq 2 && grep -q 'run with $name ' <<<'$err'"
done
sed 's/^\[run\]$/[run]\nstages = [[300, 0.3], [4800, 0.06]]/' "$scene" > staged.toml
grep -q '^stages' staged.toml
set +e
err=$("$HMCRAD" run staged.toml "${common[@]}" --out t.h5 --resume c.checkpoint.h5 2>&1 >/dev/null); rc=$?
set -e
check "a resume with another stage table (another scene text) is refused" bash -c "test $rc -eq 2"
cp c.checkpoint.h5 future.h5
/usr/bin/python3 -c "import h5py; f = h5py.File('future.h5', 'r+'); f.attrs['format_version'] = 99"
reseal future.h5
set +e
err=$("$HMCRAD" run "$scene" "${common[@]}" --out t.h5 --resume future.h5 2>&1 >/dev/null); rc=$?
set -e
check "a checkpoint of another format version is refused" bash -c "test $rc -eq 2 && grep -q 'format version 99' <<<'$err'"
check "refusals write nothing" test ! -e t.h5
finish
