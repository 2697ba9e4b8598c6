#!/usr/bin/env bash
# Install the Debian packages of a one-node SLURM cluster (slurm-wlm, munge) when missing.
# Exit status: 0 installed or already present; 3 installing is impossible here (not root, no
# apt-get, or the package index cannot be reached), with the reason on stderr.
set -euo pipefail

have_all() {
  for cmd in munged slurmctld slurmd sbatch squeue scontrol srun; do
    command -v "$cmd" >/dev/null 2>&1 || PATH="$PATH:/usr/sbin:/sbin" command -v "$cmd" \
      >/dev/null 2>&1 || return 1
  done
}

if have_all; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "slurm install: slurm-wlm and munge are missing and this user is not root" >&2
  exit 3
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "slurm install: slurm-wlm and munge are missing and there is no apt-get" >&2
  exit 3
fi
export DEBIAN_FRONTEND=noninteractive
log="$(mktemp)"
if ! apt-get update -qq >"$log" 2>&1; then
  echo "slurm install: 'apt-get update' failed (no network?):" >&2
  tail -5 "$log" >&2
  exit 3
fi
# policy-rc.d on containers refuses to start services from postinst; start.sh starts them.
if ! apt-get install -y -qq --no-install-recommends slurm-wlm munge >"$log" 2>&1; then
  echo "slurm install: 'apt-get install slurm-wlm munge' failed:" >&2
  tail -5 "$log" >&2
  exit 3
fi
rm -f "$log"
have_all || { echo "slurm install: packages installed but commands still missing" >&2; exit 1; }
