#!/usr/bin/env bash
# A one-node Slurm on this machine, under a folder of its own: for trying deploy/slurm-batch.sh, and for CI.
#   deploy/slurm-local.sh start           # installs Slurm and munge if missing (apt-get), starts munged, slurmctld
#                                         # and slurmd on localhost, prints the export line below
#   eval "$(deploy/slurm-local.sh env)"   # export SLURM_CONF=…, for sbatch, squeue, sinfo, scontrol, scancel
#   deploy/slurm-local.sh status          # which of its daemons run, and the node's state
#   deploy/slurm-local.sh stop            # cancels its jobs, stops the daemons it started (by their PID files)
# The folder: $LTL_TWIN_SLURM_DIR (default /tmp/ltl-twin-slurm); every folder above it must be world-executable
# (munged refuses a socket under a folder of mode 0700). The ports: $LTL_TWIN_SLURM_PORT (default 6817) for
# slurmctld and the next one for slurmd. `start` wipes the folder's earlier state and logs; `stop` keeps the logs
# (in log/ and munge/); a `start` while its daemons run does nothing but print the export line.
# No systemd and no cgroups are needed: jobs are tracked by process (proctrack/linuxproc), the one way that
# launches jobs in a container.
set -euo pipefail

DIR=${LTL_TWIN_SLURM_DIR:-/tmp/ltl-twin-slurm}
DIR=$(realpath -m -- "$DIR")
PORT=${LTL_TWIN_SLURM_PORT:-6817}
CONF=$DIR/etc/slurm.conf
MARK=$DIR/.ltl-twin-slurm
MUNGE_SOCKET=$DIR/munge/munge.socket.2
PIDS=("munged:$DIR/munge/munged.pid" "slurmctld:$DIR/run/slurmctld.pid" "slurmd:$DIR/run/slurmd.pid")
PACKAGES=(slurmctld slurmd slurm-client munge)

say() { printf 'slurm-local: %s\n' "$*" >&2; }
die() { say "error: $*"; exit 1; }

# True when PID $1 has ended (a zombie counts as ended: PID 1 of a container may not reap).
gone() {
  local state
  state=$(sed -E 's/^.*\) //' "/proc/$1/stat" 2>/dev/null | cut -d ' ' -f 1) || return 0
  [ -z "$state" ] || [ "$state" = Z ]
}

# The PID a daemon's PID file names, if that process is alive and is that daemon; empty otherwise.
live_pid() { # name pidfile
  local pid
  [ -f "$2" ] || return 0
  pid=$(tr -dc '0-9' <"$2")
  [ -n "$pid" ] && ! gone "$pid" && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$1" ] && echo "$pid"
  return 0
}

alive() { [ -n "$(live_pid "$1" "$2")" ]; }

running_count() {
  local n=0 entry
  for entry in "${PIDS[@]}"; do [ -n "$(live_pid "${entry%%:*}" "${entry#*:}")" ] && n=$((n + 1)); done
  echo "$n"
}

print_env() { echo "export SLURM_CONF=$CONF"; }

install_if_missing() {
  local missing=0 cmd
  for cmd in munged slurmctld slurmd sbatch scontrol sinfo squeue scancel; do
    command -v "$cmd" >/dev/null 2>&1 || missing=1
  done
  [ "$missing" -eq 0 ] && return 0
  [ "$(id -u)" -eq 0 ] || die "Slurm is not installed; as root: apt-get install --no-install-recommends ${PACKAGES[*]}"
  say "installing ${PACKAGES[*]} (apt-get)"
  export DEBIAN_FRONTEND=noninteractive
  if ! apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null; then
    say "install failed; apt-get update, then again"
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null
  fi
  for cmd in munged slurmctld slurmd sbatch; do
    command -v "$cmd" >/dev/null 2>&1 || die "$cmd is still missing after installing ${PACKAGES[*]}"
  done
}

# munged refuses a socket, key or log under a folder that others cannot enter.
check_path_executable() {
  local p=$DIR
  while [ "$p" != / ]; do
    p=$(dirname "$p")
    case $(stat -c %A "$p") in
      ?????????[xt]) ;;
      *) die "$p (above $DIR) is not world-executable, which munged refuses: set LTL_TWIN_SLURM_DIR to a folder under one that is (such as /tmp), or chmod o+x $p" ;;
    esac
  done
}

wait_for() { # seconds command...: true once the command is, within that many seconds
  local limit=$1 i
  shift
  for ((i = 0; i < limit * 4; i++)); do
    "$@" && return 0
    sleep 0.25
  done
  return 1
}

# A daemon forks before it binds: it counts as started once its PID file names a live process that stays alive.
started() { # name pidfile log
  if ! wait_for 15 alive "$1" "$2"; then
    say "$1 did not start; the end of $3:"
    tail -n 20 "$3" >&2 2>/dev/null || true
    return 1
  fi
  sleep 0.5
  if ! alive "$1" "$2"; then
    say "$1 exited right after starting; the end of $3:"
    tail -n 20 "$3" >&2 2>/dev/null || true
    return 1
  fi
}

node_state() { SLURM_CONF=$CONF timeout 10 sinfo -h -n localhost -o %T 2>/dev/null | head -n 1; }
node_idle() { [ "$(node_state)" = idle ]; }
no_jobs() { [ -z "$(SLURM_CONF=$CONF timeout 10 squeue -h -o %A 2>/dev/null)" ]; }

start() {
  local n
  n=$(running_count)
  if [ "$n" -eq "${#PIDS[@]}" ]; then
    say "already running under $DIR"
    print_env
    return 0
  fi
  [ "$n" -eq 0 ] || { say "only $n of ${#PIDS[@]} daemons run under $DIR: stopping them first"; stop; }

  install_if_missing
  if [ -e "$DIR" ] && [ ! -e "$MARK" ] && [ -n "$(ls -A "$DIR")" ]; then
    die "$DIR is not empty and was not made by this script: set LTL_TWIN_SLURM_DIR to a new or empty folder"
  fi
  mkdir -p "$DIR"
  check_path_executable
  local port
  for port in "$PORT" $((PORT + 1)); do
    if (: <"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
      die "port $port is in use (another Slurm? sinfo/ss -ltnp tells): set LTL_TWIN_SLURM_PORT to another (it takes that port and the next)"
    fi
  done
  # State survives restarts (jobs, node state): every start begins from nothing.
  chmod 0755 "$DIR"
  rm -rf "${DIR:?}/etc" "${DIR:?}/munge" "${DIR:?}/run" "${DIR:?}/log" "${DIR:?}/state" "${DIR:?}/spool"
  mkdir -m 0755 "$DIR/etc" "$DIR/munge" "$DIR/run" "$DIR/log" "$DIR/state" "$DIR/spool"
  : >"$MARK"

  # munge: a key of our own, a socket of our own.
  (umask 077 && head -c 1024 /dev/urandom >"$DIR/munge/munge.key")
  munged --key-file="$DIR/munge/munge.key" --socket="$MUNGE_SOCKET" --pid-file="$DIR/munge/munged.pid" \
    --log-file="$DIR/munge/munged.log" --seed-file="$DIR/munge/munged.seed" \
    || { tail -n 20 "$DIR/munge/munged.log" >&2 2>/dev/null || true; die "munged did not start"; }
  started munged "$DIR/munge/munged.pid" "$DIR/munge/munged.log" || die "munged did not start"

  # The node's hardware as slurmd sees it (CPUs, sockets, cores, threads, memory), named localhost.
  local hw user
  hw=$(slurmd -C | head -n 1 | sed -E 's/^NodeName=[^ ]+ //')
  [ -n "$hw" ] || die "slurmd -C printed nothing"
  user=$(id -un)
  cat >"$CONF" <<EOF
# Written by deploy/slurm-local.sh: a one-node Slurm on localhost under $DIR.
ClusterName=ltl-twin-local
SlurmctldHost=localhost
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCKET
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
# No cgroups in a container: the cgroup plugins (the defaults) fail every launch and drain the node.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 $hw State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

  SLURM_CONF=$CONF slurmctld -f "$CONF" \
    || { tail -n 20 "$DIR/log/slurmctld.log" >&2 2>/dev/null || true; stop; die "slurmctld did not start"; }
  started slurmctld "$DIR/run/slurmctld.pid" "$DIR/log/slurmctld.log" || { stop; die "slurmctld did not start (is port $PORT taken? set LTL_TWIN_SLURM_PORT)"; }
  SLURM_CONF=$CONF slurmd -f "$CONF" -N localhost \
    || { tail -n 20 "$DIR/log/slurmd.log" >&2 2>/dev/null || true; stop; die "slurmd did not start"; }
  started slurmd "$DIR/run/slurmd.pid" "$DIR/log/slurmd.log" || { stop; die "slurmd did not start (is port $((PORT + 1)) taken? set LTL_TWIN_SLURM_PORT)"; }

  # Ready when the node has registered and is idle.
  if ! wait_for 30 node_idle; then
    say "the node is not idle after 30 s (state: $(node_state || true)); the ends of the logs:"
    tail -n 10 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 2>/dev/null || true
    stop
    die "slurm did not come up"
  fi
  say "running under $DIR: munged $(live_pid munged "$DIR/munge/munged.pid"), slurmctld $(live_pid slurmctld "$DIR/run/slurmctld.pid"), slurmd $(live_pid slurmd "$DIR/run/slurmd.pid"); node localhost idle ($(echo "$hw" | grep -oE 'CPUs=[0-9]+'))"
  print_env
}

# Waits up to $2 seconds for PID $1 to end; then TERM, then KILL.
end_pid() { # pid seconds name
  local pid=$1
  wait_for "$2" gone "$pid" && return 0
  say "$3 ($pid) still runs after $2 s: SIGTERM"
  kill -TERM "$pid" 2>/dev/null || true
  wait_for 5 gone "$pid" && return 0
  say "$3 ($pid) still runs: SIGKILL"
  kill -KILL "$pid" 2>/dev/null || true
  wait_for 5 gone "$pid" || say "$3 ($pid) would not end"
}

stop() {
  # The daemons remove their PID files on exit: read them all first.
  local munged ctld slurmd jobs
  munged=$(live_pid munged "$DIR/munge/munged.pid")
  ctld=$(live_pid slurmctld "$DIR/run/slurmctld.pid")
  slurmd=$(live_pid slurmd "$DIR/run/slurmd.pid")
  if [ -z "$munged$ctld$slurmd" ]; then
    say "no daemon of $DIR runs"
    return 0
  fi
  if [ -n "$ctld" ]; then
    # Jobs first, so that no job step outlives its slurmd.
    jobs=$(SLURM_CONF=$CONF timeout 10 squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ' || true)
    if [ -n "${jobs// /}" ]; then
      say "cancelling jobs $jobs"
      # shellcheck disable=SC2086
      SLURM_CONF=$CONF timeout 10 scancel $jobs 2>/dev/null || true
      wait_for 20 no_jobs \
        || say "jobs still listed after 20 s"
    fi
    SLURM_CONF=$CONF timeout 10 scontrol shutdown >/dev/null 2>&1 || true
    end_pid "$ctld" 15 slurmctld
  fi
  if [ -n "$slurmd" ]; then
    # scontrol shutdown stops slurmd too; without a slurmctld, TERM does.
    [ -n "$ctld" ] || kill -TERM "$slurmd" 2>/dev/null || true
    end_pid "$slurmd" 15 slurmd
  fi
  if [ -n "$munged" ]; then
    kill -TERM "$munged" 2>/dev/null || true
    end_pid "$munged" 10 munged
  fi
  say "stopped$([ -z "$munged" ] || echo " munged $munged")$([ -z "$ctld" ] || echo " slurmctld $ctld")$([ -z "$slurmd" ] || echo " slurmd $slurmd") (logs in $DIR/log)"
}

status() {
  local entry pid
  for entry in "${PIDS[@]}"; do
    pid=$(live_pid "${entry%%:*}" "${entry#*:}")
    printf '%-10s %s\n' "${entry%%:*}" "${pid:-not running}"
  done
  if [ -n "$(live_pid slurmctld "$DIR/run/slurmctld.pid")" ]; then
    SLURM_CONF=$CONF sinfo -N -o '%N %T %C' 2>/dev/null || true
  fi
}

case ${1:-} in
  start) start ;;
  stop) stop ;;
  env)
    [ "$(running_count)" -eq "${#PIDS[@]}" ] || say "warning: the Slurm of $DIR is not running (deploy/slurm-local.sh start)"
    print_env
    ;;
  status) status ;;
  *)
    echo "usage: $0 start|stop|env|status   (folder: \$LTL_TWIN_SLURM_DIR, now $DIR)" >&2
    exit 2
    ;;
esac
