#!/usr/bin/env bash
# Stop the cluster of start.sh: cancel its remaining jobs, then end slurmd, slurmctld and munged
# by the PIDs recorded in $STATE/pids (each checked to still be that daemon), and put back any
# /etc/slurm/slurm.conf that start.sh kept aside. Safe to run twice.
set -uo pipefail
export PATH="$PATH:/usr/sbin:/sbin"
STATE="${STATE:-/tmp/fakirplane-slurm}"
ETC_CONF=/etc/slurm/slurm.conf
pids_file="$STATE/pids"

say() { echo "slurm stop: $*" >&2; }
recorded_pid() { awk -v n="$1" '$1 == n {print $2}' "$pids_file" 2>/dev/null || true; }

# stop_pid NAME PID: TERM, up to 10 s of grace, then KILL; only if PID still runs NAME.
stop_pid() {
  local name="$1" pid="$2" i
  [ -n "$pid" ] && [ -r "/proc/$pid/comm" ] || return 0
  [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ] || {
    say "PID $pid is no longer $name; left alone"
    return 0
  }
  kill -TERM "$pid" 2>/dev/null || return 0
  for i in $(seq 50); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.2
  done
  say "$name ($pid) ignored TERM for 10 s; killing it"
  kill -KILL "$pid" 2>/dev/null || true
}

if [ -f "$pids_file" ]; then
  ctld="$(recorded_pid slurmctld)"
  if [ -n "$ctld" ] && kill -0 "$ctld" 2>/dev/null; then
    # Jobs left by an interrupted run: cancel them by id while the controller still answers.
    jobs="$(SLURM_CONF="$STATE/slurm.conf" squeue -h -o %i 2>/dev/null | tr '\n' ' ')"
    if [ -n "${jobs// /}" ]; then
      say "cancelling jobs $jobs"
      # shellcheck disable=SC2086
      SLURM_CONF="$STATE/slurm.conf" scancel $jobs 2>/dev/null || true
      sleep 2
    fi
  fi
  stop_pid slurmd "$(recorded_pid slurmd)"
  stop_pid slurmctld "$ctld"
  stop_pid munged "$(recorded_pid munged)"
  rm -f "$pids_file"
fi

if [ -f "$STATE/etc-slurm.conf.orig" ]; then
  rm -f "$ETC_CONF"
  mv "$STATE/etc-slurm.conf.orig" "$ETC_CONF"
elif [ -L "$ETC_CONF" ] && [ "$(readlink "$ETC_CONF")" = "$STATE/slurm.conf" ]; then
  rm -f "$ETC_CONF"
fi
exit 0
