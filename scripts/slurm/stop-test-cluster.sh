#!/usr/bin/env bash
# Stops the test cluster started by start-test-cluster.sh DIR: cancels its jobs, waits for them to end,
# then stops slurmd, slurmctld and munged by the pids in their pid files (nothing else is signalled).
# Safe to call when the cluster is half started or already stopped. DIR itself is left for the caller.
# Usage: scripts/slurm/stop-test-cluster.sh DIR
set -uo pipefail
dir=${1:?usage: stop-test-cluster.sh DIR}
[[ -d $dir ]] || exit 0
if [[ ! -f $dir/slurm.conf && ! -f $dir/munge/munged.pid ]]; then
  echo "stop-test-cluster: $dir holds no test cluster (no slurm.conf, no munged.pid)" >&2
  exit 0
fi
export SLURM_CONF="$dir/slurm.conf"

alive() { [[ -n $1 ]] && kill -0 "$1" 2>/dev/null; }
pid_of() { [[ -s $1 ]] && cat "$1" 2>/dev/null || true; }
stop_pid() {  # stop_pid PID: TERM, wait up to 10 s, then KILL
  local pid=$1
  alive "$pid" || return 0
  kill -TERM "$pid" 2>/dev/null
  for _ in $(seq 100); do alive "$pid" || return 0; sleep 0.1; done
  kill -KILL "$pid" 2>/dev/null
  for _ in $(seq 20); do alive "$pid" || return 0; sleep 0.1; done
}

ctld=$(pid_of "$dir/run/slurmctld.pid")
slurmd=$(pid_of "$dir/run/slurmd.pid")
munged=$(pid_of "$dir/munge/munged.pid")

# Cancel the jobs while the daemons still run, so slurmstepd kills the job processes.
if [[ -f $SLURM_CONF ]] && alive "$ctld"; then
  scancel --full --quiet --hurry -u root 2>/dev/null || true
  for _ in $(seq 150); do
    [[ -z $(squeue -h -t all -o '%i %T' 2>/dev/null | grep -vE 'COMPLETED|CANCELLED|FAILED|TIMEOUT|PREEMPTED|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE') ]] && break
    sleep 0.2
  done
fi
# Job step daemons of this cluster (their spool folder is ours) that outlived the cancel.
for pid in $(pgrep -x slurmstepd 2>/dev/null); do
  if tr '\0' '\n' < "/proc/$pid/environ" 2>/dev/null | grep -qx "SLURM_CONF=$SLURM_CONF" ||
     [[ $(readlink "/proc/$pid/cwd" 2>/dev/null) == "$dir"/* ]]; then
    stop_pid "$pid"
  fi
done
stop_pid "$slurmd"
stop_pid "$ctld"
stop_pid "$munged"
exit 0
