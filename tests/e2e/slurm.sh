#!/usr/bin/env bash
# hmcrad on a real (throw-away, one-node) Slurm cluster: scripts/slurm/hmcrad.sbatch submitted with a
# 1-minute time limit gets SIGUSR1 before the limit, checkpoints, requeues itself, resumes and finishes;
# the result equals an uninterrupted mpirun run. Skipped (exit 77) when Slurm and munge are not installed
# and cannot be installed, or when not root. The cluster (munged, slurmctld, slurmd) lives in a temporary
# folder with its own munge key and socket and its own ports, and is always stopped and removed on exit.
# Takes 2-4 minutes: a photon count worth ~60 s of tracing on 2 ranks, twice (Slurm job and reference).
source "$(dirname "$0")/lib/common.bash"

HMCRAD=$(readlink -f "$HMCRAD") SRC=$(readlink -f "$SRC")  # the job runs elsewhere
skip() { echo "SKIP: $*"; exit 77; }
t0=$SECONDS
stamp() { echo "[$((SECONDS - t0)) s] $*"; }

# --- Slurm and munge, installed if missing ------------------------------------------------------------
[[ $(id -u) -eq 0 ]] || skip "the Slurm test runs a private cluster with SlurmUser=root: run it as root"
need=(munged munge unmunge slurmctld slurmd sbatch scontrol squeue sinfo scancel)
missing() { local c; for c in "${need[@]}"; do command -v "$c" >/dev/null || return 0; done; return 1; }
if missing; then
  echo "slurm: Slurm or munge missing; trying: apt-get install -y slurm-wlm munge"
  if ! DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge \
       >"$WORK/apt.log" 2>&1 || missing; then
    tail -n 5 "$WORK/apt.log" || true
    skip "slurmctld/slurmd/munged are not installed (or not on PATH) and 'apt-get install -y slurm-wlm munge' did not provide them"
  fi
fi
id munge >/dev/null 2>&1 || skip "the munge package is installed but there is no user 'munge'"

# --- the cluster ----------------------------------------------------------------------------------------
# Its own folder under /tmp, searchable by user munge (WORK is private to root).
CLUSTER=$(mktemp -d /tmp/hmcrad-slurm.XXXXXX)
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  bash "$SRC/scripts/slurm/stop-test-cluster.sh" "$CLUSTER/c" || true
  rm -rf "$CLUSTER" "$WORK"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
chmod 755 "$CLUSTER"
if ! bash "$SRC/scripts/slurm/start-test-cluster.sh" "$CLUSTER/c"; then
  fail "the test cluster starts (munged, slurmctld, slurmd) and its node becomes idle"
  finish; exit 1
fi
export SLURM_CONF=$CLUSTER/c/slurm.conf
pass "the test cluster starts and its node is idle: $(sinfo -h -o '%P %D %T %N')"
stamp "cluster up"

# --- photons for ~60 s of tracing on 2 ranks --------------------------------------------------------
# Slurm checks time limits about every 30 s: with --time=1 and --signal=B:USR1@50 the signal comes 10 to
# 40 s after the start, so the job must need clearly more than 40 s. Measure the rate now (2 ranks for
# ~4 s, stopped with SIGUSR1 like the real thing) rather than trusting a figure.
cd "$WORK"
scene="$SRC/config/scene1.toml"
target=${HMCRAD_E2E_SLURM_SECONDS:-60}
start=$(date +%s.%N)
mpirun -np 2 "$HMCRAD" run "$scene" --photons 100000000000 -q --out cal.h5 2>cal.err >/dev/null &
pid=$!
sleep 4
kill -USR1 $pid 2>/dev/null || true
set +e; wait $pid; rc=$?; set -e
elapsed=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')
done_photons=$(sed -n 's/.*stopped on request at \([0-9]*\) photons.*/\1/p' cal.err)
if [[ $rc -ne 75 || -z $done_photons ]]; then
  cat cal.err
  fail "calibration run (2 ranks, stopped by SIGUSR1) checkpoints with exit 75"
  finish; exit 1
fi
photons=$(awk -v n="$done_photons" -v t="$elapsed" -v s="$target" 'BEGIN { printf "%d", int(n / t * s / 100000) * 100000 }')
((photons < 2000000)) && photons=2000000
stamp "calibration: $done_photons photons in $(printf %.1f "$elapsed") s on 2 ranks -> $photons photons for ~$target s"

# --- the Slurm job ------------------------------------------------------------------------------------
mkdir -p job
job_state() { scontrol show job -o "$1" 2>/dev/null | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1; }

# run_job PHOTONS NAME: submits, watches until the job has ended; sets jobid, saw_checkpoint,
# max_restarts, final_state, final_exit.
run_job() {
  local n=$1 name=$2 deadline=$((SECONDS + 540)) state
  jobid=$(sbatch --parsable -n 2 --time=1 --signal=B:USR1@50 --chdir="$WORK/job" --output="$WORK/job/$name.log" \
            --export=ALL,HMCRAD_HOME="$SRC",HMCRAD_BIN="$HMCRAD" \
            "$SRC/scripts/slurm/hmcrad.sbatch" "$scene" "$name.h5" --photons "$n" -q)
  jobid=${jobid%%;*}
  stamp "submitted job $jobid: $n photons, sbatch -n 2 --time=1 --signal=B:USR1@50"
  saw_checkpoint=0 max_restarts=0 final_state= final_exit=
  local last=
  while ((SECONDS < deadline)); do
    [[ -s job/$name.checkpoint.h5 ]] && saw_checkpoint=1
    state=$(job_state "$jobid" JobState)
    local restarts
    restarts=$(job_state "$jobid" Restarts)
    ((${restarts:-0} > max_restarts)) && max_restarts=$restarts
    [[ $state != "$last" ]] && { stamp "job $jobid: ${state:-gone} (restarts ${restarts:-?})"; last=$state; }
    case $state in
      "") final_state=gone; return ;;  # purged (MinJobAge) before we looked
      # Only a job in one of Slurm's end states has ended. Anything else (PENDING, RUNNING, SIGNALING
      # while the batch shell takes --signal, COMPLETING, REQUEUED, STAGE_OUT, ...) is still on its way.
      BOOT_FAIL | CANCELLED | COMPLETED | DEADLINE | FAILED | NODE_FAIL | OUT_OF_MEMORY | PREEMPTED | \
        SPECIAL_EXIT | TIMEOUT)
        final_state=$state; final_exit=$(job_state "$jobid" ExitCode); return ;;
    esac
    sleep 1
  done
  final_state="not finished after 540 s"
  scancel "$jobid" || true
}

name=run
run_job "$photons" "$name"
if ! grep -q "stopped on request" "job/$name.log" && [[ $final_state == COMPLETED ]]; then
  # Faster than calibrated (e.g. another test just ended): the job finished before the signal. Once more
  # with twice the photons.
  stamp "the job finished before Slurm's signal; once more with twice the photons"
  photons=$((photons * 2)) name=run2
  run_job "$photons" "$name"
fi
log="job/$name.log"
echo "--- job log ($log)"; cat "$log"; echo "---"

check "the job completed (state $final_state, exit code ${final_exit:-?})" \
  bash -c "[[ '$final_state' == COMPLETED && '$final_exit' == 0:0 ]]"
check "the batch shell got SIGUSR1 before the time limit and forwarded it" grep -q "got SIGUSR1" "$log"
check "... hmcrad stopped on request at an epoch boundary" grep -q "hmcrad: stopped on request at" "$log"
check "... a checkpoint file appeared while the job ran" test "$saw_checkpoint" -eq 1
check "the job requeued itself (scontrol: Restarts=$max_restarts)" test "$max_restarts" -ge 1
check "... and started again (two starts in the log)" \
  bash -c "(( \$(grep -c 'hmcrad.sbatch: .* start (restart' '$log') >= 2 ))"
check "... resuming from the checkpoint" grep -q "resuming from $name.checkpoint.h5" "$log"
check "the result was written" test -s "job/$name.h5"
check "... and its checkpoint removed" test ! -e "job/$name.checkpoint.h5"

# --- against an uninterrupted run -----------------------------------------------------------------------
stamp "uninterrupted reference: mpirun -np 2, $photons photons"
mpirun -np 2 "$HMCRAD" run "$scene" --photons "$photons" -q --out ref.h5 >/dev/null
stamp "reference done"
check "Slurm run (signal, checkpoint, requeue, resume) == uninterrupted mpirun -np 2 run" \
  same_result ref.h5 "job/$name.h5"

# --- a finished job submitted again ---------------------------------------------------------------------
set +e
sbatch --wait -Q -n 1 --time=1 --chdir="$WORK/job" --output="$WORK/job/again.log" \
  --export=ALL,HMCRAD_HOME="$SRC",HMCRAD_BIN="$HMCRAD" \
  "$SRC/scripts/slurm/hmcrad.sbatch" "$scene" "$name.h5" --photons "$photons" -q
rc=$?
set -e
check "submitting a finished job again reports done and exits 0" \
  bash -c "test $rc -eq 0 && grep -q 'done: $name.h5 already exists' job/again.log"
stamp "total"
finish
