#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the cluster tests and for
# trying studies/cluster/slurm by hand. Needs root and Debian's slurmctld,
# slurmd, slurm-client and munge (Slurm 22.05).
#
#   eval "$(tests/cluster/slurm-up.sh start DIR)"   # exports SLURM_CONF
#   sinfo; sbatch …
#   tests/cluster/slurm-up.sh stop DIR              # stops what start started
#
# Facts this relies on (checked on this kind of machine): as root, Slurm runs
# with ProctrackType=proctrack/linuxproc, TaskPlugin=task/none and
# SlurmUser=root, with its spool, state and logs in DIR; munged needs
# /run/munge and its log, lib and etc directories owned by the munge user, and
# is started as that user, before slurmctld, before slurmd.
set -euo pipefail

cmd=${1:?usage: slurm-up.sh start|stop DIR}
dir=${2:?usage: slurm-up.sh start|stop DIR}

stop() {
    for p in slurmd slurmctld munged; do
        if [[ -f "$dir/$p.pid" ]]; then
            pid=$(cat "$dir/$p.pid")
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            rm -f "$dir/$p.pid"
        fi
    done
}

if [[ $cmd == stop ]]; then
    stop
    exit 0
fi
[[ $cmd == start ]] || { echo "usage: slurm-up.sh start|stop DIR" >&2; exit 2; }
for tool in slurmctld slurmd sbatch munged; do
    command -v "$tool" >/dev/null || { echo "slurm-up: $tool is not installed" >&2; exit 3; }
done

mkdir -p "$dir/state" "$dir/spool" /run/munge /var/log/munge /var/lib/munge /etc/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge /etc/munge
chmod 0755 /run/munge
if [[ ! -s /etc/munge/munge.key ]]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 0400 /etc/munge/munge.key

host=$(hostname -s)
cat > "$dir/slurm.conf" <<CONF
ClusterName=gyrotol
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$dir/slurm.conf

runuser -u munge -- munged --pid-file=/run/munge/munged.pid
cp /run/munge/munged.pid "$dir/munged.pid"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do
    if sinfo -h -o %t 2>/dev/null | grep -qx idle; then
        echo "export SLURM_CONF=$SLURM_CONF"
        exit 0
    fi
    sleep 0.2
done
echo "slurm-up: the node did not become idle; see $dir/slurmctld.log and $dir/slurmd.log" >&2
stop
exit 1
