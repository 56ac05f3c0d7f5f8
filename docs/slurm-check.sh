#!/usr/bin/env bash
# Tests docs/slurm-tiles.sh on a local single-node Slurm: starts munge, slurmctld and slurmd
# on this machine with a private configuration (nothing under /etc/slurm is changed), runs a
# small frame as 5 tiles through the job array and the merge job, and checks that the
# merged files are byte for byte those of one `rsm reference` run. Not part of CI.
#
#   sudo apt-get install slurm-wlm      # Debian: slurmctld, slurmd, munge
#   docs/slurm-check.sh [RSM_BINARY]    # default: target/release/rsm (cargo build --release)
#
# Needs root (the daemons run as root here) or a user that may start them. Exits 0 when the
# merge is bit-identical, 1 when it is not, 2 when Slurm could not be started.
set -euo pipefail
cd "$(dirname "$0")/.."
rsm="$(realpath "${1:-target/release/rsm}")"
[ -x "$rsm" ] || { echo "no rsm binary at $rsm (cargo build --release)" >&2; exit 2; }
for tool in slurmctld slurmd sbatch squeue munged; do
    command -v "$tool" >/dev/null || { echo "$tool not found: install slurm-wlm" >&2; exit 2; }
done

work="$(mktemp -d)"
state="$work/slurm"
mkdir -p "$state/spool" "$state/d" "$state/log"
host="$(hostname -s)"
cpus="$(nproc)"
cat > "$state/slurm.conf" <<CONF
ClusterName=rsm-check
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
StateSaveLocation=$state/spool
SlurmdSpoolDir=$state/d
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
SlurmUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=check Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$state/slurm.conf"

pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    rm -rf "$work"
}
trap cleanup EXIT

if ! pgrep -x munged >/dev/null; then
    if [ ! -s /etc/munge/munge.key ]; then
        (command -v mungekey >/dev/null && mungekey --create) || \
            dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
        chmod 400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge
    munged --force || { echo "munged did not start" >&2; exit 2; }
    pids+=("$(pgrep -x munged | head -n 1)")
fi
slurmctld -D -f "$SLURM_CONF" >"$state/log/ctld.out" 2>&1 & pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$state/log/d.out" 2>&1 & pids+=($!)
for _ in $(seq 60); do
    if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then break; fi
    sleep 1
done
sinfo -h -o %T | grep -qE '^(idle|mixed|allocated)' || {
    echo "Slurm did not come up:" >&2
    tail -n 20 "$state"/log/*.log "$state"/log/*.out >&2 || true
    exit 2
}

options=(--width 64 --height 45 --spp 8)
"$rsm" reference "${options[@]}" --out "$work/whole" >/dev/null
RSM="$rsm" docs/slurm-tiles.sh - 5 "$work/run" "${options[@]}" | tee "$work/jobs"
merge_job="$(sed -n 's/.*merge: job \([0-9]*\).*/\1/p' "$work/jobs")"
for _ in $(seq 300); do
    if ! squeue -h -j "$merge_job" 2>/dev/null | grep -q .; then break; fi
    sleep 1
done
status=0
for f in reference.exr T.png U.png direct_traced.png; do
    if cmp -s "$work/whole/$f" "$work/run/merged/$f"; then
        echo "identical: $f"
    else
        echo "DIFFERS or missing: $f" >&2
        status=1
    fi
done
if [ "$status" != 0 ]; then
    tail -n 20 "$work"/run/logs/* >&2 || true
fi
exit "$status"
