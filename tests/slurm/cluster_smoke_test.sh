#!/usr/bin/env bash
# Checks the Slurm harness (cluster.sh) and the behaviour of Slurm that the server's Slurm
# executor relies on: how scontrol reports a job that completed, failed or was cancelled, and
# that jobs, ended or running, are still known after slurmctld restarts, including one that
# ended while the controller was down.
# Exit 0 = passed, 77 = skipped (Slurm cannot run here), anything else = failed.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source-path=SCRIPTDIR source=cluster.sh
source "$here/cluster.sh"

dir=$(mktemp -d "${TMPDIR:-/tmp}/slurm-smoke.XXXXXX")
cleanup() {
  slurm_cluster_stop
  if [ -n "${keep:-}" ]; then echo "kept $dir for inspection" >&2; else rm -rf "$dir"; fi
}
trap cleanup EXIT

fail() {
  echo "FAIL: $*" >&2
  local log
  for log in "$dir/slurmctld.log" "$dir/slurmd.log"; do
    if [ -s "$log" ]; then
      echo "--- last lines of ${log##*/}:" >&2
      tail -n 20 "$log" >&2
    fi
  done
  keep=1
  exit 1
}

# EXIT_CODES: the ExitCode (status:signal) expected, or several separated by "|".
expect_job() {
  local id=$1 state=$2 exit_codes=$3 got
  got=$(slurm_job_wait "$id" 30) || fail "job $id did not end in 30 s: $got"
  [ "$got" = "$state" ] || fail "job $id: state $got, expected $state"
  got=$(slurm_job_field "$id" ExitCode) || fail "job $id: no ExitCode"
  case "|$exit_codes|" in
    *"|$got|"*) ;;
    *) fail "job $id: ExitCode $got, expected $exit_codes" ;;
  esac
}

expect_running() {
  slurm_job_wait_state "$1" RUNNING 30 || fail "job $1 not RUNNING: $(slurm_job_state "$1")"
}

submit() {
  sbatch --parsable --chdir "$dir" --output "$dir/job-%j.log" "$@" || fail "sbatch $* failed"
}

start=$SECONDS
# One CPU for each job below, so that all start in the same scheduling pass: the scheduler
# runs about once a second, which would otherwise add up.
export SLURM_CLUSTER_CPUS=4
rc=0
slurm_cluster_start "$dir" || rc=$?
if [ "$rc" -eq 77 ]; then
  echo "skipped: $SLURM_CLUSTER_ERROR"
  exit 77
fi
[ "$rc" -eq 0 ] || fail "cluster did not start: $SLURM_CLUSTER_ERROR"
echo "cluster up in $((SECONDS - start)) s: $(sinfo -h -o '%P %T %N %c CPUs')"

hello=$(submit --wrap 'echo hello > OUT')
failing=$(submit --wrap 'exit 3')
sleeper=$(submit --wrap 'sleep 300')
# Ends when told to, so that it surely ends while the controller is down below.
gated=$(submit --wrap 'echo $$ > gated.pid; while [ ! -e GO ]; do sleep 0.1; done; exit 5')

expect_job "$hello" COMPLETED 0:0
[ "$(cat "$dir/OUT")" = hello ] || fail "OUT holds '$(cat "$dir/OUT" 2>&1)', expected hello"
expect_job "$failing" FAILED 3:0
echo "ok: COMPLETED 0:0 with the job's output, FAILED 3:0"

expect_running "$sleeper"
scancel "$sleeper" || fail "scancel $sleeper failed"
# scancel sends SIGTERM to every process of the job: 0:15 when the batch shell dies of it,
# 143:0 when its sleep dies first and the shell exits with 128+15. Only the state is certain.
expect_job "$sleeper" CANCELLED '0:15|143:0'
sleeper_code=$(slurm_job_field "$sleeper" ExitCode)
echo "ok: scancel gives CANCELLED $sleeper_code"

# The controller goes down while a job runs and that job ends meanwhile: once back, the
# controller knows the jobs from before (its StateSaveLocation) and learns the end from slurmd.
expect_running "$gated"
slurm_ctld_stop
touch "$dir/GO"
ended() { [ -s "$dir/gated.pid" ] && ! kill -0 "$(cat "$dir/gated.pid")" 2>/dev/null; }
tries=100
until ended; do
  tries=$((tries - 1))
  [ "$tries" -gt 0 ] || fail "job $gated did not end with the controller down"
  sleep 0.1
done
slurm_ctld_start || fail "slurmctld did not start again"
for id in "$hello" "$failing" "$sleeper" "$gated"; do
  slurm_job_state "$id" >/dev/null || fail "job $id unknown after the slurmctld restart"
done
expect_job "$hello" COMPLETED 0:0
expect_job "$failing" FAILED 3:0
expect_job "$sleeper" CANCELLED "$sleeper_code"
expect_job "$gated" FAILED 5:0
after=$(submit --wrap 'true')
[ "$after" -gt "$gated" ] || fail "job ids given again: $after after $gated"
expect_job "$after" COMPLETED 0:0
echo "ok: after a slurmctld restart, earlier jobs keep their states and new ones run"

slurm_cluster_stop
left=$(slurm_cluster_pids "$dir")
[ -z "$left" ] || fail "processes left after stop: $(ps -o pid=,args= -p "${left//$'\n'/,}")"
echo "ok: cluster stopped, nothing left"
echo "passed in $((SECONDS - start)) s"
