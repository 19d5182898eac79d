#!/usr/bin/env bash
# A one-node Slurm cluster of its own in a folder, to try `arson sweep --slurm` on one machine
# (what tests/slurm.rs starts for itself): munged with its own key and socket, slurmctld and
# slurmd with their own slurm.conf (ProctrackType=proctrack/linuxproc, TaskPlugin=task/none,
# this machine's CPUs, free ports), all as root.
#
#   scripts/slurm-local.sh start DIR     # then: export SLURM_CONF=DIR/slurm.conf
#   scripts/slurm-local.sh stop DIR
#
# Needs Debian's slurmctld, slurmd, slurm-client and munge (scripts/test.sh installs them).
set -euo pipefail

usage() {
    sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
}
[ $# -eq 2 ] || usage
action=$1
dir=$2

stop() {
    for pidfile in "$dir/run/slurmd.pid" "$dir/run/slurmctld.pid" "$dir/run/munged.pid"; do
        if [ -f "$pidfile" ]; then
            kill "$(cat "$pidfile")" 2>/dev/null || true
            rm -f "$pidfile"
        fi
    done
}

case "$action" in
    stop)
        stop
        echo "slurm-local: stopped the cluster in $dir"
        ;;
    start)
        for program in munged mungekey slurmctld slurmd sinfo; do
            command -v "$program" >/dev/null || {
                echo "slurm-local: $program is missing: apt-get install slurmctld slurmd slurm-client munge" >&2
                exit 2
            }
        done
        mkdir -p "$dir"
        dir=$(cd "$dir" && pwd)
        mkdir -p "$dir"/{munge,run,spool-ctld,spool-d,log}
        chmod 700 "$dir/munge"
        [ -f "$dir/munge/munge.key" ] || mungekey -c -b 1024 -k "$dir/munge/munge.key"
        munged -f --socket="$dir/run/munge.socket" --key-file="$dir/munge/munge.key" \
            --log-file="$dir/log/munged.log" --pid-file="$dir/run/munged.pid" \
            --seed-file="$dir/munge/seed"
        free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
        host=$(cat /proc/sys/kernel/hostname)
        cat >"$dir/slurm.conf" <<EOF
ClusterName=arsonlocal
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
AuthInfo=socket=$dir/run/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/spool-ctld
SlurmdSpoolDir=$dir/spool-d
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SchedulerParameters=sched_interval=2,bf_interval=1
MinJobAge=3600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=arson Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
        export SLURM_CONF="$dir/slurm.conf"
        slurmctld -f "$SLURM_CONF"
        slurmd -f "$SLURM_CONF"
        for _ in $(seq 1 60); do
            if [ "$(sinfo -h -o %T 2>/dev/null)" = idle ]; then
                echo "slurm-local: one node up ($(nproc) CPUs); export SLURM_CONF=$SLURM_CONF"
                exit 0
            fi
            sleep 1
        done
        echo "slurm-local: the node did not come up within 60 s; see $dir/log" >&2
        stop
        exit 1
        ;;
    *) usage ;;
esac
