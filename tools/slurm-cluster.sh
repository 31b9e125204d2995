#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, from Debian's packages (slurmctld, slurmd,
# slurm-client, munge; tools/install-deps.sh installs them), for the SLURM tests and for trying
# `cellspread run STUDY --scheduler slurm` without a cluster.
#
#   bash tools/slurm-cluster.sh start FOLDER   # prints: export SLURM_CONF=FOLDER/slurm.conf
#   bash tools/slurm-cluster.sh stop FOLDER
#
# Everything lives under FOLDER: slurm.conf (found by the clients and daemons through
# SLURM_CONF), munge's key, socket and pid file, the daemons' state, spool and logs, and
# FOLDER/pids, the pids of the three daemons this script started. `stop` cancels every job
# first (slurmd's slurmstepd processes otherwise outlive it), waits for them to end, then stops
# exactly those pids; it never looks processes up by name. Needs root (munged and slurmd run as
# root here) and no systemd: the daemons run in the foreground of background shells.
#
# Why the settings below (measured on Debian 12, slurm 22.05, in a container):
#  * proctrack/linuxproc, task/none, jobacct_gather/none: no cgroups needed;
#  * select/cons_tres with CR_Core and RealMemory: the 1 MB default memory refuses any --mem;
#  * batch_sched_delay=0, sched_interval=1, cred_expire=5 (also the wait before a requeued job
#    may start again, 120 s by default) and KillWait=5: submissions and requeues take seconds;
#  * no accounting database (sacct does not work): job states come from `scontrol show job -o`
#    and FOLDER/jobcomp.txt (jobcomp/filetxt, one line per finished job).
set -euo pipefail

usage() {
  echo "usage: $0 start|stop FOLDER" >&2
  exit 2
}
[ $# -eq 2 ] || usage
action=$1
folder=$2
case "$action" in start | stop) ;; *) usage ;; esac

for program in munged slurmctld slurmd scontrol; do
  if ! command -v "$program" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$program" ]; then
    echo "slurm-cluster: $program not found; install slurmctld slurmd slurm-client munge (tools/install-deps.sh)" >&2
    exit 3
  fi
done
export PATH="$PATH:/usr/sbin"

# A TCP port nobody listens on now (the kernel's choice), so that clusters of parallel tests or
# a system SLURM on the default ports 6817/6818 do not collide.
free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

start() {
  mkdir -p "$folder"
  folder=$(cd "$folder" && pwd)
  if [ -s "$folder/pids" ]; then
    echo "slurm-cluster: $folder/pids exists: a cluster was started here; stop it first" >&2
    exit 2
  fi
  mkdir -p "$folder/munge" "$folder/state" "$folder/spool" "$folder/log"
  # munged refuses a socket folder that others can write to, and a key others can read.
  chmod 0755 "$folder" "$folder/munge"
  chmod 0700 "$folder/state" "$folder/spool"
  dd if=/dev/urandom of="$folder/munge/munge.key" bs=1024 count=1 status=none
  chmod 0400 "$folder/munge/munge.key"
  local socket="$folder/munge/munge.socket"
  local cpus memory_mb
  cpus=$(nproc)
  # A little less than the machine has: slurmd drains a node that reports less than configured.
  memory_mb=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
  local controller_port slurmd_port
  controller_port=$(free_port)
  slurmd_port=$(free_port)
  while [ "$slurmd_port" = "$controller_port" ]; do slurmd_port=$(free_port); done
  cat >"$folder/slurm.conf" <<EOF
# Written by tools/slurm-cluster.sh: a one-node test cluster under $folder.
ClusterName=cellspread
SlurmctldHost=localhost
SlurmctldPort=$controller_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket,cred_expire=5
StateSaveLocation=$folder/state
SlurmdSpoolDir=$folder/spool
SlurmctldPidFile=$folder/slurmctld.pid
SlurmdPidFile=$folder/slurmd.pid
SlurmctldLogFile=$folder/log/slurmctld.log
SlurmdLogFile=$folder/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$folder/jobcomp.txt
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_interval=1
KillWait=5
MinJobAge=600
ReturnToService=2
MpiDefault=none
NodeName=localhost CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF="$folder/slurm.conf"
  : >"$folder/pids"
  munged --foreground --force --key-file="$folder/munge/munge.key" --socket="$socket" \
    --pid-file="$folder/munge/munged.pid" --log-file="$folder/log/munged.log" \
    --seed-file="$folder/munge/munged.seed" >>"$folder/log/munged.out" 2>&1 &
  echo "munged $!" >>"$folder/pids"
  local waited=0
  until [ -S "$socket" ]; do
    sleep 0.1
    waited=$((waited + 1))
    if [ $waited -gt 100 ]; then
      echo "slurm-cluster: munged did not start (see $folder/log/munged.log)" >&2
      return 1
    fi
  done
  # -i: ignore state a previous cluster in this folder left (none: the folder is fresh).
  slurmctld -D -i >>"$folder/log/slurmctld.out" 2>&1 &
  echo "slurmctld $!" >>"$folder/pids"
  slurmd -D -N localhost >>"$folder/log/slurmd.out" 2>&1 &
  echo "slurmd $!" >>"$folder/pids"
  waited=0
  until scontrol show node localhost 2>/dev/null | grep -q -E "State=IDLE"; do
    sleep 0.2
    waited=$((waited + 1))
    if [ $waited -gt 150 ]; then
      echo "slurm-cluster: the node did not come up in 30 s (see $folder/log/)" >&2
      scontrol show node localhost >&2 || true
      return 1
    fi
  done
  echo "export SLURM_CONF=$folder/slurm.conf"
}

stop() {
  [ -d "$folder" ] || exit 0
  folder=$(cd "$folder" && pwd)
  [ -f "$folder/pids" ] || exit 0
  export SLURM_CONF="$folder/slurm.conf"
  # Every job of this cluster, then wait (up to 30 s) until none is left running or completing:
  # their slurmstepd processes end with them.
  if scontrol ping >/dev/null 2>&1; then
    local jobs
    jobs=$(squeue -h -o %A 2>/dev/null | sort -u || true)
    [ -n "$jobs" ] && scancel $jobs 2>/dev/null || true
    local waited=0
    while [ -n "$(squeue -h -t all -o %T 2>/dev/null | grep -v -E '^(CANCELLED|COMPLETED|FAILED|TIMEOUT|PREEMPTED|NODE_FAIL|BOOT_FAIL|DEADLINE|OUT_OF_MEMORY)$' || true)" ] &&
      [ $waited -lt 150 ]; do
      sleep 0.2
      waited=$((waited + 1))
    done
  fi
  # slurmd first, then the controller, then munge (the others authenticate through it).
  for daemon in slurmd slurmctld munged; do
    local pid
    pid=$(awk -v name="$daemon" '$1 == name { print $2 }' "$folder/pids")
    [ -n "$pid" ] || continue
    kill -TERM "$pid" 2>/dev/null || continue
    local waited=0
    while kill -0 "$pid" 2>/dev/null && [ $waited -lt 100 ]; do
      sleep 0.1
      waited=$((waited + 1))
    done
    kill -KILL "$pid" 2>/dev/null || true
  done
  rm -f "$folder/pids"
}

"$action"
