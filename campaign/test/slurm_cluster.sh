#!/usr/bin/env bash
# A one-node Slurm cluster on this machine for the campaign tests (as root):
#   slurm_cluster.sh start DIR   writes DIR/slurm.conf (this host's name, CPUs
#                                and memory from `slurmd -C`), a munge key if
#                                missing, starts munged, slurmctld and slurmd,
#                                waits (bounded) until sinfo shows the node idle
#   slurm_cluster.sh stop DIR    stops the daemons it started (by their pid files)
# Everything (key, sockets, state, spool, logs) lives under DIR; the clients
# find the cluster through SLURM_CONF=DIR/slurm.conf. Packages (Debian):
# slurmctld slurmd slurm-client munge.
set -euo pipefail

cmd="${1:-}"
dir="${2:-}"
if [[ -z "$cmd" || -z "$dir" ]]; then
  echo "usage: $0 start|stop DIR" >&2
  exit 2
fi
if [[ "$(id -u)" -ne 0 ]]; then
  echo "$0: the Slurm test cluster needs root (munged, slurmctld and slurmd run as root); run the slurm tests as root" >&2
  exit 1
fi
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
conf="$dir/slurm.conf"
munge_socket="$dir/munge/munge.socket"

stop_pidfile() {  # stop_pidfile FILE NAME: TERM, then KILL after 10 s
  local f="$1" name="$2" pid
  [[ -f "$f" ]] || return 0
  pid="$(cat "$f" 2>/dev/null || true)"
  if [[ -n "$pid" ]] && kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 100); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.1
    done
    if kill -0 "$pid" 2>/dev/null; then
      echo "$0: $name (pid $pid) did not stop on SIGTERM: SIGKILL" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  fi
  rm -f "$f"
}

case "$cmd" in
  start)
    for b in munged mungekey slurmctld slurmd sinfo sbatch squeue; do
      command -v "$b" >/dev/null 2>&1 || {
        echo "$0: '$b' not found: install Debian's slurmctld slurmd slurm-client munge (build.sh does)" >&2
        exit 1
      }
    done
    # A cluster left by an earlier run of this script in DIR goes first.
    stop_pidfile "$dir/slurmd.pid" slurmd
    stop_pidfile "$dir/slurmctld.pid" slurmctld
    stop_pidfile "$dir/munge/munged.pid" munged
    rm -rf "$dir/state" "$dir/spool"
    mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
    chmod 700 "$dir/munge"
    if [[ ! -s "$dir/munge/munge.key" ]]; then
      mungekey --create --keyfile="$dir/munge/munge.key" --force 2>/dev/null ||
        dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    fi
    chmod 400 "$dir/munge/munge.key"
    munged --force --key-file="$dir/munge/munge.key" --socket="$munge_socket" \
      --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed"

    host="$(hostname -s)"
    # This machine's own hardware line (NodeName, CPUs, sockets, cores, threads, RealMemory).
    node="$(slurmd -C | head -n1)"
    [[ "$node" == NodeName=* ]] || { echo "$0: slurmd -C printed no node line: $node" >&2; exit 1; }
    cat >"$conf" <<EOF
# One-node Slurm cluster of the qcar campaign tests (campaign/test/slurm_cluster.sh).
ClusterName=qcar-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$munge_socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SlurmctldPort=${QCAR_SLURMCTLD_PORT:-6817}
SlurmdPort=${QCAR_SLURMD_PORT:-6818}
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
# Schedule a finished task's successor at once (the default batch_sched_delay waits up to 3 s).
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
MinJobAge=60
$node State=UNKNOWN
PartitionName=campaign Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF="$conf"
    slurmctld -f "$conf"
    slurmd -f "$conf"
    for _ in $(seq 300); do
      state="$(sinfo -h -n "$host" -o %T 2>/dev/null | head -n1 || true)"
      if [[ "$state" == idle* ]]; then
        echo "slurm_cluster: node $host idle (SLURM_CONF=$conf)"
        exit 0
      fi
      sleep 0.2
    done
    echo "$0: node $host not idle after 60 s (state '${state:-none}'); logs in $dir/log:" >&2
    tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" "$dir/log/munged.log" >&2 || true
    exit 1
    ;;
  stop)
    stop_pidfile "$dir/slurmd.pid" slurmd
    stop_pidfile "$dir/slurmctld.pid" slurmctld
    stop_pidfile "$dir/munge/munged.pid" munged
    echo "slurm_cluster: stopped ($dir)"
    ;;
  *)
    echo "usage: $0 start|stop DIR" >&2
    exit 2
    ;;
esac
