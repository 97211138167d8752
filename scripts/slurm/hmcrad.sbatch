#!/usr/bin/env bash
# hmcrad as a Slurm batch job that survives its time limit: it checkpoints shortly before the limit,
# requeues itself, and the requeued job resumes from the checkpoint, as often as needed, until the
# result is written. The finished result is identical to an uninterrupted run.
#
# Usage (from the repository, or with HMCRAD_HOME set):
#   sbatch -n 4 --time=2:00:00 scripts/slurm/hmcrad.sbatch SCENE.toml OUT.h5 [extra 'hmcrad run' flags]
#   sbatch -N 4 --ntasks-per-node=1 --cpus-per-task=64 scripts/slurm/hmcrad.sbatch SCENE.toml OUT.h5
#                   (hybrid: one rank per node, 64 tracing threads each, one forest per node)
#   HMCRAD_SCENE=SCENE.toml HMCRAD_OUT=OUT.h5 HMCRAD_ARGS="--photons 1000000000" sbatch -n 4 scripts/slurm/hmcrad.sbatch
# Relative paths are taken from the job's working folder (the submit folder, or sbatch --chdir); the
# log is hmcrad-JOBID.out there, appended to across requeues.
#
# Environment (sbatch passes the submitting shell's environment to the job):
#   HMCRAD_HOME     the repository (default: found from the submitted script's path, else SLURM_SUBMIT_DIR)
#   HMCRAD_BIN      the binary (default: $HMCRAD_HOME/build/release/hmcrad)
#   HMCRAD_MPI_ENV  file sourced before mpirun (default: $HMCRAD_HOME/scripts/mpi-env.sh, which allows
#                   running as root and oversubscription, picks shared memory + TCP, and spares every
#                   rank's start hwloc's GPU/display plugins and PMIx's shared-memory store; set it to an
#                   empty string on a cluster with a fast fabric, to keep the site's MPI settings)
#   HMCRAD_MPIRUN   launcher command (default: "mpirun -np $SLURM_NTASKS", plus "--map-by slot:PE=N"
#                   when the job has --cpus-per-task=N; OpenMPI takes the allocation from Slurm)
#
# The cycle: Slurm sends SIGUSR1 to this batch shell LEAD seconds before the time limit (--signal below;
# Slurm checks about every 30 s, so it arrives up to 30 s later than asked). The trap forwards it to
# mpirun, which forwards it to the ranks; hmcrad checkpoints at the next epoch boundary to
# OUT.checkpoint.h5 (or --checkpoint) and exits 75. This script then runs `scontrol requeue`: the job
# goes back to PENDING (Slurm holds a requeued job back for AuthInfo cred_expire, 120 s by default) and,
# when it starts again, the script finds the checkpoint and adds --resume. An existing OUT.h5 means the
# work is done: the script says so and exits 0 (unless --force is among the flags).
# The lead must exceed one epoch plus writing the checkpoint: automatic epochs grow to 1/16 of the
# photons done, so for long runs pass --epoch-photons (same value on every submission) to bound them.
# SIGTERM (scancel, or the time limit itself) is forwarded too; hmcrad then checkpoints if it can within
# KillWait, and the job is not requeued: submit the same command again to continue.
#
# Exit codes: 0 result written (or already there), 2 bad input (from hmcrad), 75 checkpointed but not
# requeued (SIGTERM, or scontrol requeue failed: resubmit), anything else an error.
#
#SBATCH --job-name=hmcrad
#SBATCH --output=hmcrad-%j.out
#SBATCH --open-mode=append
#SBATCH --requeue
#SBATCH --signal=B:USR1@300
set -uo pipefail

say() { echo "hmcrad.sbatch: $(date '+%F %T') job ${SLURM_JOB_ID:-none}: $*"; }
die() { say "error: $*"; exit 1; }

# --- where things are ---------------------------------------------------------------------------------
find_home() {
  [[ -n ${HMCRAD_HOME:-} ]] && { echo "$HMCRAD_HOME"; return; }
  local script=
  # Slurm runs a spooled copy of this script; the submitted path is in the job record.
  if [[ -n ${SLURM_JOB_ID:-} ]]; then
    script=$(scontrol show job "$SLURM_JOB_ID" 2>/dev/null | sed -n 's/^ *Command=\([^ ]*\).*/\1/p' | head -n 1)
  fi
  [[ -z $script ]] && script=${BASH_SOURCE[0]}
  local d
  for d in "$(dirname "$script")/../.." "${SLURM_SUBMIT_DIR:-$PWD}"; do
    while [[ -n $d && $d != / ]]; do
      [[ -f $d/scripts/mpi-env.sh ]] && { (cd "$d" && pwd); return; }
      d=$(dirname "$d")
    done
  done
}
HMCRAD_HOME=$(find_home)
[[ -n $HMCRAD_HOME && -d $HMCRAD_HOME ]] || die "cannot find the hmcrad repository: set HMCRAD_HOME"
HMCRAD_BIN=${HMCRAD_BIN:-$HMCRAD_HOME/build/release/hmcrad}
[[ -x $HMCRAD_BIN ]] || die "no hmcrad binary at $HMCRAD_BIN (build it: bash scripts/build.sh release, or set HMCRAD_BIN)"
mpi_env=${HMCRAD_MPI_ENV-$HMCRAD_HOME/scripts/mpi-env.sh}
if [[ -n $mpi_env ]]; then
  # shellcheck source=../mpi-env.sh
  source "$mpi_env" || die "cannot source $mpi_env"
fi

# --- what to run --------------------------------------------------------------------------------------
scene=${1:-${HMCRAD_SCENE:-}}
out=${2:-${HMCRAD_OUT:-}}
[[ -n $scene && -n $out ]] || die "usage: sbatch [options] hmcrad.sbatch SCENE.toml OUT.h5 [hmcrad run flags] (or set HMCRAD_SCENE, HMCRAD_OUT)"
shift $(( $# >= 2 ? 2 : $# ))
extra=("$@")
if (( ${#extra[@]} == 0 )) && [[ -n ${HMCRAD_ARGS:-} ]]; then
  read -r -a extra <<<"$HMCRAD_ARGS"
fi

# The checkpoint hmcrad writes: --checkpoint X, else OUT with its extension replaced by .checkpoint.h5.
checkpoint= force=0 resume_given=0
for ((i = 0; i < ${#extra[@]}; i++)); do
  case ${extra[i]} in
    --checkpoint) checkpoint=${extra[i + 1]:-} ;;
    --checkpoint=*) checkpoint=${extra[i]#--checkpoint=} ;;
    --force) force=1 ;;
    --resume | --resume=*) resume_given=1 ;;
  esac
done
if [[ -z $checkpoint ]]; then
  base=${out##*/}
  [[ ${base:1} == *.* ]] && base=${base%.*}
  checkpoint=$base.checkpoint.h5
  [[ $out == */* ]] && checkpoint=${out%/*}/$checkpoint
fi

restarts=${SLURM_RESTART_COUNT:-0}
say "start (restart $restarts) on ${SLURM_JOB_NODELIST:-$(hostname -s)}, ${SLURM_NTASKS:-1} tasks: $scene -> $out"
if [[ -e $out && $force -eq 0 ]]; then
  say "done: $out already exists (pass --force to compute it again)"
  exit 0
fi
resume=()
if [[ $resume_given -eq 0 && -s $checkpoint ]]; then
  resume=(--resume "$checkpoint")
  say "resuming from $checkpoint"
fi

# --- run, forwarding stop signals ---------------------------------------------------------------------
# Hybrid jobs (--cpus-per-task=C): each rank gets C cores and as many tracing threads.
default_launcher="mpirun -np ${SLURM_NTASKS:-1}"
# Hybrid jobs (--cpus-per-task=N): one rank per task, its N cores given to it, so that its --threads
# (default: the cores it may use) share one scene and one forest.
if [[ ${SLURM_CPUS_PER_TASK:-1} -gt 1 ]]; then
  default_launcher+=" --map-by slot:PE=$SLURM_CPUS_PER_TASK"
fi
if [[ -n ${SLURM_CPUS_PER_TASK:-} && ${SLURM_CPUS_PER_TASK} -gt 1 ]]; then
  default_launcher+=" --map-by slot:pe=$SLURM_CPUS_PER_TASK"
  [[ " ${extra[*]} " == *" --threads "* ]] || extra+=(--threads "$SLURM_CPUS_PER_TASK")
fi
read -r -a launcher <<<"${HMCRAD_MPIRUN:-$default_launcher}"
stop_signal=
forward() {  # forward SIG: ask the ranks (through mpirun) to checkpoint and stop
  stop_signal=$1
  say "got SIG$1: asking hmcrad to checkpoint at the next epoch boundary"
  [[ -n ${pid:-} ]] && kill -"$1" "$pid" 2>/dev/null
}
trap 'forward USR1' USR1
trap 'forward TERM' TERM
pid=
started=$(date +%s)
"${launcher[@]}" "$HMCRAD_BIN" run "$scene" --out "$out" "${extra[@]}" "${resume[@]}" &
pid=$!
# A signal that came while mpirun was being started would be lost: pass it on now.
[[ -n $stop_signal ]] && kill -"$stop_signal" "$pid" 2>/dev/null
while :; do
  wait "$pid"
  rc=$?
  # wait returns >128 when a trapped signal interrupts it; the launcher is still running then.
  if (( rc > 128 )) && kill -0 "$pid" 2>/dev/null; then continue; fi
  break
done
trap - USR1 TERM

case $rc in
  0)
    say "done: $out written"
    exit 0 ;;
  75)
    if [[ $stop_signal == USR1 && -n ${SLURM_JOB_ID:-} ]]; then
      say "checkpointed to $checkpoint; requeueing the job to resume from it"
      if scontrol requeue "$SLURM_JOB_ID"; then
        # Slurm ends this instance of the job now; the next one resumes.
        exit 0
      fi
      say "scontrol requeue failed: submit the same command again to resume from $checkpoint"
    else
      say "checkpointed to $checkpoint after SIG${stop_signal:-?}; not requeued: submit the same command again to resume"
    fi
    exit 75 ;;
  *)
    # mpirun exits 1 on SIGTERM, possibly before the ranks (which got SIGTERM too) have written their
    # checkpoint: give them until Slurm's KillWait would end them anyway.
    fresh() { [[ -s $checkpoint ]] && (( $(stat -c %Y "$checkpoint") >= started )); }
    if [[ -n $stop_signal ]]; then
      for _ in $(seq 50); do fresh && break; sleep 0.5; done
    fi
    if [[ -n $stop_signal ]] && fresh; then
      say "stopped by SIG$stop_signal (launcher exit code $rc) with a fresh checkpoint $checkpoint; not requeued: submit the same command again to resume"
      exit 75
    fi
    say "hmcrad failed with exit code $rc${stop_signal:+ (after SIG$stop_signal)}"
    exit "$rc" ;;
esac
