#!/usr/bin/env bash
# Start a one-node SLURM cluster on 127.0.0.1: munged, slurmctld and slurmd, each in the
# background, their PIDs recorded in $STATE/pids for stop.sh. Needs root and the packages of
# install.sh. Idempotent: a cluster already started from the same state folder is left running.
#
#   STATE   state folder (default /tmp/fakirplane-slurm): config, spool, logs, PIDs
#
# The rendered configuration is $STATE/slurm.conf. /etc/slurm/slurm.conf points to it too,
# because the executor plugin's job step strips SLURM_CONF before its inner srun, which then
# reads the default path. A pre-existing /etc/slurm/slurm.conf is kept aside and put back by
# stop.sh.
set -euo pipefail
export PATH="$PATH:/usr/sbin:/sbin"
here="$(cd "$(dirname "$0")" && pwd)"
STATE="${STATE:-/tmp/fakirplane-slurm}"
CTLD_PORT="${CTLD_PORT:-6817}"
SLURMD_PORT="${SLURMD_PORT:-6818}"
MARKER="fakirplane-local-slurm"
ETC_CONF=/etc/slurm/slurm.conf

say() { echo "slurm start: $*" >&2; }
alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }
recorded_pid() { awk -v n="$1" '$1 == n {print $2}' "$STATE/pids" 2>/dev/null || true; }
port_busy() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

fail() {
  say "$*"
  for f in "$STATE"/log/*; do
    [ -f "$f" ] && { echo "--- $f (last lines)" >&2; tail -n 15 "$f" >&2; }
  done
  STATE="$STATE" "$here/stop.sh" || true
  exit 1
}

# wait_for SECONDS COMMAND...: poll every 0.2 s until COMMAND succeeds.
wait_for() {
  local deadline=$(($(date +%s) + $1))
  shift
  until "$@" >/dev/null 2>&1; do
    [ "$(date +%s)" -lt "$deadline" ] || return 1
    sleep 0.2
  done
}

[ "$(id -u)" -eq 0 ] || { say "must run as root (the daemons and /etc/slurm)"; exit 1; }

if [ -f "$STATE/pids" ] && alive "$(recorded_pid slurmctld)" && alive "$(recorded_pid slurmd)"; then
  say "already running from $STATE"
  exit 0
fi
for port in "$CTLD_PORT" "$SLURMD_PORT"; do
  port_busy "$port" && { say "port $port on 127.0.0.1 is in use (another SLURM?)"; exit 1; }
done

mkdir -p "$STATE/ctld" "$STATE/spool" "$STATE/log"
: >"$STATE/pids"

# --- configuration --------------------------------------------------------------------------
cpus="$(nproc)"
mem_kb="$(awk '/^MemTotal:/ {print $2}' /proc/meminfo)"
real_memory_mb=$((mem_kb / 1024 * 8 / 10)) # leave a fifth to the system
sed -e "s|@STATE_DIR@|$STATE|g" -e "s|@CPUS@|$cpus|g" \
  -e "s|@REAL_MEMORY_MB@|$real_memory_mb|g" -e "s|@CTLD_PORT@|$CTLD_PORT|g" \
  -e "s|@SLURMD_PORT@|$SLURMD_PORT|g" "$here/slurm.conf.in" >"$STATE/slurm.conf"
mkdir -p /etc/slurm
if [ -e "$ETC_CONF" ] && ! grep -q "$MARKER" "$ETC_CONF" 2>/dev/null; then
  cp -a "$ETC_CONF" "$STATE/etc-slurm.conf.orig"
fi
ln -sfn "$STATE/slurm.conf" "$ETC_CONF"
export SLURM_CONF="$STATE/slurm.conf"

# --- munge ----------------------------------------------------------------------------------
if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  say "reusing the munged already running"
else
  if [ ! -s /etc/munge/munge.key ]; then
    mungekey --create --keyfile=/etc/munge/munge.key
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
  fi
  # munged refuses a socket directory that others cannot traverse: 0755, owned by munge.
  install -d -m 0755 -o munge -g munge /run/munge
  install -d -m 0700 -o munge -g munge /var/log/munge /var/lib/munge
  # setpriv execs (no fork), so $! is munged itself.
  setpriv --reuid=munge --regid=munge --init-groups /usr/sbin/munged --foreground \
    </dev/null >"$STATE/log/munged.out" 2>&1 &
  echo "munged $!" >>"$STATE/pids"
  wait_for 15 bash -c 'munge -n | unmunge' || fail "munged did not answer within 15 s"
fi

# --- slurmctld ------------------------------------------------------------------------------
# -c: start from a clean job state, so jobs of an earlier run are not resurrected.
slurmctld -D -c -f "$STATE/slurm.conf" </dev/null >"$STATE/log/slurmctld.out" 2>&1 &
echo "slurmctld $!" >>"$STATE/pids"
wait_for 30 bash -c 'scontrol ping | grep -q UP' || fail "slurmctld did not come up within 30 s"

# --- slurmd ---------------------------------------------------------------------------------
# -N: the node is called localhost whatever the machine's host name is.
slurmd -D -N localhost -f "$STATE/slurm.conf" </dev/null >"$STATE/log/slurmd.out" 2>&1 &
echo "slurmd $!" >>"$STATE/pids"
node_idle() { sinfo -h -n localhost -o %t | grep -Eq '^(idle|mix|alloc)'; }
if ! wait_for 30 node_idle; then
  scontrol update nodename=localhost state=resume >/dev/null 2>&1 || true
  wait_for 10 node_idle || fail "node localhost not idle: $(sinfo -h -N -o '%N %t %E')"
fi
say "cluster up (state $STATE, $cpus CPUs, ${real_memory_mb} MB): $(tr '\n' ' ' <"$STATE/pids")"
