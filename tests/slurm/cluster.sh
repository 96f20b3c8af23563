# shellcheck shell=bash
# A real one-node Slurm cluster (munged, slurmctld, slurmd) for tests, started and stopped by
# the tests themselves in a directory of their own, so that code which drives Slurm through
# its commands (sbatch, squeue, scontrol, scancel) is tested against the real thing.
#
# Source it, then:
#   dir=$(mktemp -d)
#   trap 'slurm_cluster_stop; rm -rf "$dir"' EXIT   # before starting: stop runs on any exit
#   slurm_cluster_start "$dir" || exit $?           # 77 = Slurm cannot run here: skip
#   id=$(sbatch --parsable --wrap 'true')           # clients find the cluster via SLURM_CONF
#   slurm_job_wait "$id" 30                         # prints COMPLETED, FAILED, CANCELLED, ...
#   slurm_job_field "$id" ExitCode                  # 0:0 (exit status:signal)
#
# Also: slurm_job_state ID, slurm_job_wait_state ID STATE SECONDS, slurm_ctld_stop,
# slurm_ctld_start and slurm_ctld_restart (the controller alone), slurm_cluster_pids (what is
# left of the cluster; nothing after slurm_cluster_stop).
#
# Everything lives in the directory: munge key and socket, slurm.conf, state, spool, logs. The
# ports are picked free at start, so several clusters can run at once (one per directory, one
# per shell). Accounting is off (no slurmdbd), so job states come from `scontrol show job`,
# which keeps finished jobs for MinJobAge (10 minutes here).
#
# The daemons run in the foreground as children of this shell, so their pids are known exactly
# and nothing but them (and, should a job outlive them, that job's processes) is ever signalled.
# A watchdog stops them if this shell dies without running its EXIT trap (SIGKILL, e.g. from a
# test runner's timeout).
#
# Environment:
#   SLURM_CLUSTER_CPUS       CPUs of the node (default 2): how many one-CPU jobs run at once
#   SLURM_CLUSTER_REQUIRED=1 a cluster that fails to start is a failure (1), not a skip (77)

# For the callers: the cluster's directory and node, and why it did not start.
SLURM_CLUSTER_DIR=""
# shellcheck disable=SC2034
SLURM_CLUSTER_ERROR=""
SLURM_CLUSTER_NODE=""
_slurm_cluster_name=granulartest
_slurm_munged_pid=""
_slurm_ctld_pid=""
_slurm_slurmd_pid=""
_slurm_watchdog_pid=""
_slurm_saved_conf=""
_slurm_saved_conf_set=""

_slurm_log() { echo "slurm cluster: $*" >&2; }

# Prints a log's end, so that a failure in CI explains itself without the directory.
_slurm_log_tail() {
  local file=$1
  if [ -s "$file" ]; then
    echo "--- last lines of ${file##*/}:" >&2
    tail -n 15 "$file" >&2
  fi
}

# Polls a command until it succeeds, for at most SECONDS of wall time (however long each try
# takes), instead of sleeping a fixed time: the daemons are usually ready within a second, and
# a fixed sleep would be either slow or flaky.
_slurm_wait_until() {
  local deadline=$((SECONDS + $1 + 1))
  shift
  while :; do
    if "$@"; then return 0; fi
    [ "$SECONDS" -lt "$deadline" ] || return 1
    sleep 0.1
  done
}

_slurm_alive() { [ -n "$1" ] && kill -0 "$1" 2>/dev/null; }

# Done waiting for a daemon (the variable holding its pid) once the check passes or the daemon
# has died: a daemon that exits on a bad configuration must not cost the whole wait.
_slurm_settled() {
  local pid=${!1}
  shift
  ! _slurm_alive "$pid" || "$@"
}

# The clients retry a controller that does not answer for MessageTimeout and more; a test must
# not hang on that, so every client call made here is bounded.
_slurm_client() { timeout 10 "$@"; }

_slurm_node_idle() {
  local state
  state=$(_slurm_client sinfo -h -o %T 2>/dev/null) || return 1
  [ "$state" = idle ]
}

# Shorter than other calls: a ping is answered at once, and a port squatted by something else
# than slurmctld would accept the connection and say nothing.
_slurm_ctld_answers() { timeout 3 scontrol ping 2>/dev/null | grep -q 'is UP'; }

# Ports below Linux's ephemeral range (32768-60999), so that no outgoing connection of this or
# another test holds one by chance between picking and binding it.
_slurm_free_ports() {
  python3 - <<'EOF'
import random, socket
held = []
while len(held) < 2:
    s = socket.socket()
    try:
        s.bind(("127.0.0.1", random.randint(20000, 32000)))
    except OSError:
        s.close()
        continue
    held.append(s)
print(" ".join(str(s.getsockname()[1]) for s in held))
EOF
}

# Fails with the reason: 77 (skip) unless the caller asked for Slurm to be required.
_slurm_fail() {
  # shellcheck disable=SC2034
  SLURM_CLUSTER_ERROR="$*"
  _slurm_log "cannot start: $*"
  if [ "${SLURM_CLUSTER_REQUIRED:-}" = 1 ]; then return 1; fi
  return 77
}

_slurm_write_conf() {
  local dir=$1 ctld_port=$2 slurmd_port=$3 user=$4
  cat >"$dir/slurm.conf" <<EOF
# Written by tests/slurm/cluster.sh for one test's private cluster.
ClusterName=$_slurm_cluster_name
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
SwitchType=switch/none
# CR_CPU: without memory as a resource, each job would be given the whole node.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
# First come first served without backfill's timer, and no batching of submissions (3 s by
# default): a job starts about a second after its sbatch.
SchedulerType=sched/builtin
SchedulerParameters=batch_sched_delay=0
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
# Finished jobs stay visible to scontrol for 10 minutes: there is no accounting to ask.
MinJobAge=600
# The node is trusted as configured: a test machine's memory or cores must not drain it.
SlurmdParameters=config_overrides
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
PlugStackConfig=$dir/plugstack.conf
MailProg=/bin/true
NodeName=$SLURM_CLUSTER_NODE NodeAddr=127.0.0.1 CPUs=${SLURM_CLUSTER_CPUS:-2} State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  # The system's plugstack.conf (Debian ships one) must not reach into a test's cluster.
  : >"$dir/plugstack.conf"
}

_slurm_start_ctld() {
  local dir=$SLURM_CLUSTER_DIR
  # -D: foreground, so $! is the daemon itself; its log goes to SlurmctldLogFile.
  SLURM_CLUSTER_OWNER=$dir SLURM_CONF=$dir/slurm.conf slurmctld -D -f "$dir/slurm.conf" \
    </dev/null >>"$dir/slurmctld.out" 2>&1 &
  _slurm_ctld_pid=$!
  if ! _slurm_wait_until 15 _slurm_settled _slurm_ctld_pid _slurm_ctld_answers ||
    ! _slurm_alive "$_slurm_ctld_pid"; then
    if _slurm_alive "$_slurm_ctld_pid"; then
      _slurm_log "slurmctld (pid $_slurm_ctld_pid) does not answer"
    else
      _slurm_log "slurmctld exited"
    fi
    _slurm_log_tail "$dir/slurmctld.log"
    _slurm_log_tail "$dir/slurmctld.out"
    return 1
  fi
}

# Starts the cluster in DIR (an empty directory the caller made and later removes) and exports
# SLURM_CONF for the clients. Returns 0 when the node is idle, 77 (or 1, see above) otherwise,
# having stopped whatever it had started, with the reason in SLURM_CLUSTER_ERROR.
slurm_cluster_start() {
  local dir=${1:?usage: slurm_cluster_start DIR}
  local tool user ports ctld_port slurmd_port attempt

  if [ -n "$_slurm_ctld_pid$_slurm_munged_pid" ]; then
    _slurm_log "a cluster is already running in $SLURM_CLUSTER_DIR in this shell"
    return 1
  fi
  for tool in munged slurmctld slurmd sbatch squeue scontrol scancel sinfo python3 timeout; do
    if ! command -v "$tool" >/dev/null 2>&1; then
      _slurm_fail "$tool not found (scripts/setup.sh installs slurmctld slurmd slurm-client munge)"
      return
    fi
  done
  # slurmd starts each job as its owner; only root can do that for others, so as another user
  # the cluster runs as that user and takes only its own jobs. Either works for tests.
  user=$(id -un)
  dir=$(cd "$dir" && pwd) || {
    _slurm_fail "no directory $1"
    return
  }
  SLURM_CLUSTER_DIR=$dir
  SLURM_CLUSTER_NODE=$(hostname -s 2>/dev/null || uname -n)
  SLURM_CLUSTER_NODE=${SLURM_CLUSTER_NODE%%.*}
  mkdir -p "$dir/munge" "$dir/state" "$dir/spool"

  # A key of the cluster's own: no system munge key or daemon is needed or touched.
  if ! dd if=/dev/urandom of="$dir/munge/key" bs=1024 count=1 status=none ||
    ! chmod 0400 "$dir/munge/key"; then
    _slurm_fail "cannot write a munge key in $dir"
    return
  fi
  # -F: foreground, so $! is munged itself. --force: munged insists that the socket's
  # directory be reachable by every user (o+x), which a private mktemp directory is not; only
  # this user's clients and daemons use it.
  SLURM_CLUSTER_OWNER=$dir munged -F --force --key-file="$dir/munge/key" \
    --socket="$dir/munge/socket" --pid-file="$dir/munge/munged.pid" \
    --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/seed" \
    </dev/null >>"$dir/munge/munged.log" 2>&1 &
  _slurm_munged_pid=$!
  _slurm_start_watchdog
  if ! _slurm_wait_until 10 test -S "$dir/munge/socket" ||
    ! _slurm_alive "$_slurm_munged_pid"; then
    _slurm_log_tail "$dir/munge/munged.log"
    slurm_cluster_stop
    _slurm_fail "munged did not start"
    return
  fi

  if [ -z "$_slurm_saved_conf_set" ]; then
    _slurm_saved_conf_set=1
    _slurm_saved_conf=${SLURM_CONF-__unset__}
  fi
  export SLURM_CONF=$dir/slurm.conf

  # A port picked free can still be taken by a concurrent test before the daemon binds it:
  # then pick again.
  for attempt in 1 2 3; do
    if ! ports=$(_slurm_free_ports); then
      slurm_cluster_stop
      _slurm_fail "cannot pick free ports"
      return
    fi
    read -r ctld_port slurmd_port <<<"$ports"
    _slurm_write_conf "$dir" "$ctld_port" "$slurmd_port" "$user"
    if _slurm_start_ctld; then
      # -D: foreground, as above; -N: the node named in slurm.conf, whatever the host's name.
      SLURM_CLUSTER_OWNER=$dir SLURM_CONF=$dir/slurm.conf \
        slurmd -D -f "$dir/slurm.conf" -N "$SLURM_CLUSTER_NODE" \
        </dev/null >>"$dir/slurmd.out" 2>&1 &
      _slurm_slurmd_pid=$!
      if _slurm_wait_until 30 _slurm_settled _slurm_slurmd_pid _slurm_node_idle &&
        _slurm_alive "$_slurm_slurmd_pid"; then
        return 0
      fi
      _slurm_log "the node did not become idle: $(_slurm_client sinfo -h -o '%T %E' 2>&1)"
      _slurm_log_tail "$dir/slurmd.log"
      _slurm_log_tail "$dir/slurmd.out"
    fi
    if ! grep -qs 'Address already in use' "$dir/slurmctld.log" "$dir/slurmd.log" \
      "$dir/slurmctld.out" "$dir/slurmd.out"; then
      break
    fi
    _slurm_log "port taken (attempt $attempt), picking others"
    _slurm_stop_pid _slurm_slurmd_pid
    _slurm_stop_pid _slurm_ctld_pid
    rm -f "$dir"/slurmctld.log "$dir"/slurmd.log "$dir"/*.out
  done
  slurm_cluster_stop
  _slurm_fail "slurmctld/slurmd did not come up (logs above, directory $dir)"
}

# Stops the cluster's daemons (and the jobs they run), only those, and restores SLURM_CONF.
# Safe to call at any time and more than once: callers `trap slurm_cluster_stop EXIT`.
slurm_cluster_stop() {
  local dir=$SLURM_CLUSTER_DIR
  if _slurm_alive "$_slurm_watchdog_pid"; then
    kill "$_slurm_watchdog_pid" 2>/dev/null || true
    wait "$_slurm_watchdog_pid" 2>/dev/null || true
  fi
  _slurm_watchdog_pid=""
  # Jobs first, while the controller can still cancel them: slurmstepd then ends their
  # processes itself. Bounded: a cluster in trouble must not hold up the test's exit.
  if _slurm_alive "$_slurm_ctld_pid" && _slurm_alive "$_slurm_slurmd_pid"; then
    local jobs
    jobs=$(_slurm_client squeue -h -t PD,CF,R,S,CG -o %i 2>/dev/null) || jobs=""
    if [ -n "$jobs" ]; then
      # shellcheck disable=SC2086
      _slurm_client scancel $jobs 2>/dev/null || true
      _slurm_wait_until 10 _slurm_no_active_jobs || true
    fi
  fi
  _slurm_stop_pid _slurm_slurmd_pid
  _slurm_stop_pid _slurm_ctld_pid
  _slurm_stop_pid _slurm_munged_pid
  if [ -n "$dir" ]; then _slurm_kill_marked "$dir"; fi
  if [ -n "$_slurm_saved_conf_set" ]; then
    if [ "$_slurm_saved_conf" = __unset__ ]; then unset SLURM_CONF; else
      export SLURM_CONF=$_slurm_saved_conf
    fi
    _slurm_saved_conf_set=""
  fi
  return 0
}

_slurm_no_active_jobs() {
  local active
  active=$(_slurm_client squeue -h -t PD,CF,R,S,CG -o %i 2>/dev/null) || return 1
  [ -z "$active" ]
}

# SIGTERM (slurmctld saves its state on it), then SIGKILL after 10 s. Takes the variable's
# name and empties it.
_slurm_stop_pid() {
  local var=$1 pid
  pid=${!var}
  printf -v "$var" '%s' ""
  [ -n "$pid" ] || return 0
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    if ! _slurm_wait_until 10 _slurm_gone "$pid"; then
      _slurm_log "pid $pid ignores SIGTERM, killing it"
      kill -KILL "$pid" 2>/dev/null || true
    fi
  fi
  wait "$pid" 2>/dev/null || true
}

_slurm_gone() { ! kill -0 "$1" 2>/dev/null; }

# Every process of this cluster. The daemons carry SLURM_CLUSTER_OWNER=DIR in their environment;
# slurmstepd (one per job step, started by slurmd) does not, since it overwrites its environment
# with its title, but it keeps slurmd's log file open; a job's processes carry this cluster's
# SLURM_CONF together with its SLURM_JOB_ID and SLURM_CLUSTER_NAME. Nothing else matches, not
# even the shell that started the cluster (nor when it runs inside another Slurm's job).
# Prints their pids; empty after slurm_cluster_stop.
slurm_cluster_pids() {
  local dir=${1:-$SLURM_CLUSTER_DIR}
  [ -n "$dir" ] || return 0
  _slurm_marked_pids "$dir"
}

_slurm_marked_pids() {
  local dir=$1 environ
  {
    grep -lzxF "SLURM_CLUSTER_OWNER=$dir" /proc/[0-9]*/environ 2>/dev/null || true
    grep -lzxF "SLURM_CONF=$dir/slurm.conf" /proc/[0-9]*/environ 2>/dev/null |
      while read -r environ; do
        if grep -qz '^SLURM_JOB_ID=' "$environ" 2>/dev/null &&
          grep -qzxF "SLURM_CLUSTER_NAME=$_slurm_cluster_name" "$environ" 2>/dev/null; then
          echo "$environ"
        fi
      done || true
    find /proc/[0-9]*/fd -maxdepth 1 -lname "$dir/slurmd.log*" 2>/dev/null || true
  } | sed -n 's|^/proc/\([0-9]*\)/.*|\1|p' | sort -u
}

# slurmstepd outlives slurmd by design, so a job that could not be cancelled in time would
# leave it and the job's processes behind.
_slurm_kill_marked() {
  local dir=$1 pids
  pids=$(_slurm_marked_pids "$dir" | grep -vxF -e "$$" -e "$BASHPID" || true)
  if [ -n "$pids" ]; then
    _slurm_log "killing leftover processes: ${pids//$'\n'/ }"
    # shellcheck disable=SC2086
    kill -KILL $pids 2>/dev/null || true
  fi
}

# If the shell that started the cluster dies without its EXIT trap, nothing else would stop the
# daemons; this does, within a second. Its output goes nowhere: a test runner waits for every
# holder of a test's stdout to close it.
_slurm_start_watchdog() {
  local owner=$BASHPID dir=$SLURM_CLUSTER_DIR
  (
    trap - EXIT
    while kill -0 "$owner" 2>/dev/null; do sleep 1; done
    _slurm_kill_marked "$dir"
  ) </dev/null >/dev/null 2>&1 &
  _slurm_watchdog_pid=$!
}

# Stopping and starting slurmctld alone, as an upgrade or a crash of the controller would.
# Stopping is SIGTERM, on which slurmctld saves its state (StateSaveLocation); the new one reads
# it back. slurmd and the jobs it runs go on meanwhile, and report to the new controller.
# A SIGKILLed controller instead loses what changed in its last seconds (it saves its state a
# few seconds after each change): jobs submitted then are forgotten and their ids given again,
# jobs that ended then come back PENDING and run a second time.
slurm_ctld_stop() { _slurm_stop_pid _slurm_ctld_pid; }

slurm_ctld_start() {
  if _slurm_alive "$_slurm_ctld_pid"; then return 0; fi
  _slurm_start_ctld
}

slurm_ctld_restart() {
  slurm_ctld_stop
  slurm_ctld_start
}

# One field of `scontrol show job -o JOBID`, e.g. JobState, ExitCode (status:signal), Reason,
# StdOut. Fails when the controller does not know the job (never, or purged after MinJobAge).
slurm_job_field() {
  local id=${1:?usage: slurm_job_field JOBID FIELD} field=${2:?usage: slurm_job_field JOBID FIELD}
  local line
  line=$(_slurm_client scontrol show job -o "$id" 2>/dev/null) || return 1
  # Anchored on a space: DerivedExitCode= also ends in ExitCode=.
  line=" $line"
  case $line in
    *" $field="*) ;;
    *) return 1 ;;
  esac
  line=${line#*" $field="}
  printf '%s\n' "${line%% *}"
}

# The job's state: PENDING, RUNNING, COMPLETING, COMPLETED, FAILED, CANCELLED, TIMEOUT, ...
slurm_job_state() { slurm_job_field "${1:?usage: slurm_job_state JOBID}" JobState; }

_slurm_job_finished() {
  case $(slurm_job_state "$1") in
    COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | PREEMPTED | BOOT_FAIL | DEADLINE | \
      OUT_OF_MEMORY) return 0 ;;
  esac
  return 1
}

# Waits (up to SECONDS) for the job to end and prints its final state; fails on timeout,
# printing the state it is stuck in.
slurm_job_wait() {
  local id=${1:?usage: slurm_job_wait JOBID SECONDS} seconds=${2:-60}
  if _slurm_wait_until "$seconds" _slurm_job_finished "$id"; then
    slurm_job_state "$id"
    return 0
  fi
  echo "TIMEOUT_WAITING($(slurm_job_state "$id" || echo unknown))"
  return 1
}

# Waits (up to SECONDS) for the job to reach STATE, e.g. RUNNING.
slurm_job_wait_state() {
  local id=${1:?usage: slurm_job_wait_state JOBID STATE SECONDS} state=${2:?} seconds=${3:-60}
  _slurm_wait_until "$seconds" _slurm_job_in_state "$id" "$state"
}

_slurm_job_in_state() { [ "$(slurm_job_state "$1")" = "$2" ]; }
