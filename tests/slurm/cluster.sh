#!/usr/bin/env bash
# A one-node Slurm cluster on localhost, for testing deploy/slurm/.
#
#   tests/slurm/cluster.sh start DIR   # install (Debian, root), configure in DIR, start
#   tests/slurm/cluster.sh stop DIR    # stop the daemons this script started
#
# After `start`, commands see the cluster with SLURM_CONF=DIR/slurm.conf.
# Exit status 77 means "cannot run here" (not root, no apt-get, install or
# start-up impossible): the caller reports the test as skipped, with the
# message this script printed on stderr.
set -uo pipefail

cmd=${1:?usage: cluster.sh start|stop DIR}
dir=${2:?usage: cluster.sh start|stop DIR}

skip() { echo "$*" >&2; exit 77; }
fail() { echo "$*" >&2; exit 1; }

# Kills the daemon whose PID is in file $1, and waits for it to go.
stop_pid() {
    local pidfile=$1 pid
    [ -f "$pidfile" ] || return 0
    pid=$(cat "$pidfile")
    if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
        kill "$pid"
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid"
    fi
    rm -f "$pidfile"
}

case $cmd in
stop)
    stop_pid "$dir/slurmd.pid"
    stop_pid "$dir/slurmctld.pid"
    stop_pid "$dir/munged.ours.pid"
    exit 0
    ;;
start) ;;
*) fail "unknown command '$cmd' (start or stop)" ;;
esac

[ "$(id -u)" = 0 ] || skip "Slurm test: needs root to install and start slurm-wlm and munge"

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    command -v apt-get >/dev/null || skip "Slurm test: no apt-get to install slurm-wlm and munge"
    echo "installing slurm-wlm and munge" >&2
    if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge; } >"${TMPDIR:-/tmp}/illume-slurm-apt.log" 2>&1; then
        skip "Slurm test: apt-get install slurm-wlm munge failed (log: ${TMPDIR:-/tmp}/illume-slurm-apt.log)"
    fi
fi

mkdir -p "$dir/state" "$dir/spool"
dir=$(cd "$dir" && pwd)

# munge: a key, and the daemon running as the munge user.
if [ ! -s /etc/munge/munge.key ]; then
    mkdir -p /etc/munge
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
fi
chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/lib/munge /var/log/munge
chown munge:munge /run/munge /var/lib/munge /var/log/munge
if ! munge -n >/dev/null 2>&1; then
    runuser -u munge -- munged || skip "Slurm test: munged does not start"
    for _ in $(seq 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
    # Ours to stop; a munged that was already running is left alone.
    cp /run/munge/munged.pid "$dir/munged.ours.pid"
fi
munge -n | unmunge >/dev/null 2>&1 || fail "munge does not work (see /var/log/munge/munged.log)"

host=$(hostname -s)
# The node as slurmd sees this machine (CPUs, sockets, cores, memory).
node=$(slurmd -C | head -n 1)
[ -n "$node" ] || fail "slurmd -C printed nothing"
cat >"$dir/slurm.conf" <<CONF
# Written by tests/slurm/cluster.sh: one node, this machine.
ClusterName=illumetest
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
$node State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$dir/slurm.conf

# Left over from an earlier run that was not stopped.
stop_pid "$dir/slurmd.pid"
stop_pid "$dir/slurmctld.pid"

slurmctld -c -f "$SLURM_CONF" || fail "slurmctld does not start (see $dir/slurmctld.log)"
slurmd -f "$SLURM_CONF" || fail "slurmd does not start (see $dir/slurmd.log)"

for _ in $(seq 120); do
    state=$(sinfo -h -N -o %T 2>/dev/null | head -n 1)
    case $state in
    idle*|mixed*|allocated*) echo "cluster up: node $host $state (SLURM_CONF=$SLURM_CONF)"; exit 0 ;;
    esac
    sleep 0.5
done
fail "the node did not come up (state '${state:-none}'); logs: $dir/slurmctld.log, $dir/slurmd.log"
