#!/usr/bin/env bash
# granular-server with --executor slurm against a real one-node Slurm cluster (cluster.sh):
# a study of 2 frictions x 2 seeds goes through sbatch; the server is killed with kill -9 while
# its jobs run and started again; every run must succeed exactly once (one job per run, one
# attempt) with the texture documents the worker pool gives for the same study. Then a cancel
# (scancel); a job requeued (scontrol requeue) while its run is in its tilt, which must resume
# from the run's checkpoint and give the texture of the uninterrupted run; and a partition
# Slurm refuses (the run fails with sbatch's reason).
#   usage: tests/slurm/executor_test.sh path/to/granular-server path/to/granular
# Exit 77 (skipped) when Slurm cannot start on this machine.
set -euo pipefail

server_bin=$(realpath "${1:?usage: executor_test.sh granular-server granular}")
granular_bin=$(realpath "${2:?usage: executor_test.sh granular-server granular}")
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source=tests/slurm/cluster.sh
source "$here/cluster.sh"

# shellcheck source=tests/lib/server_harness.sh
source "$here/../lib/server_harness.sh"
harness_init slurm
cleanup() {
  harness_stop_server
  slurm_cluster_stop
  harness_cleanup
}
trap cleanup EXIT

rc=0
mkdir -p "$work/cluster"
slurm_cluster_start "$work/cluster" || rc=$?
if [ "$rc" -ne 0 ]; then
  [ "$rc" -eq 77 ] && echo "skipped: Slurm cannot start here: $SLURM_CLUSTER_ERROR"
  exit "$rc"
fi

# Runs of a second or two each (long enough to be caught running), 4 of them on 2 CPUs.
run='{"grains":20,"width":4,"tilt_rate":0.00005,"theta_max":12,"series_every":200}'
study="{\"name\":\"mu\",\"base\":$run,\"vary\":{\"friction\":[0.3,0.5],\"seed\":[1,2]}}"

slurm_server() {
  start_server "$work/slurm-data" --executor slurm --slurm-program "$granular_bin" \
    --slurm-poll-ms 200 "$@"
}
get() { curl -sS --max-time 30 "$url$1"; }
wait_run() { # id status, within a minute
  local deadline=$((SECONDS + 60))
  until [ "$(get "/runs/$1" | jq -r .status)" = "$2" ]; do
    [ $SECONDS -lt $deadline ] || fail "run $1 is not $2 within 60 s"
    sleep 0.1
  done
}
wait_study() { # id seconds
  local deadline=$((SECONDS + $2)) status
  while :; do
    status=$(get "/studies/$1" | jq -r .status)
    case "$status" in succeeded) return 0 ;; failed | cancelled) fail "study $1 is $status" ;; esac
    [ $SECONDS -lt $deadline ] || fail "study $1 is still $status after $2 s"
    sleep 0.2
  done
}

step "a study through sbatch; kill -9 of the server while its jobs run; the restart"
slurm_server
curl -sS --max-time 30 -X POST "$url/studies" -d "$study" >"$work/created.json"
id=$(jq -r .id "$work/created.json")
[ "$(jq .runs_total "$work/created.json")" -eq 4 ] || fail "four runs: $(cat "$work/created.json")"
deadline=$((SECONDS + 60))
until [ "$(get "/studies/$id" | jq '.counts.running')" -ge 1 ]; do
  [ $SECONDS -lt $deadline ] || fail "no run of the study started within 60 s"
  sleep 0.1
done
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
pid=""
# The jobs go on without the server; some are still running or pending when it is back.
sleep 0.5
slurm_server
wait_study "$id" 240
get "/studies/$id" >"$work/study.json"

for run_id in $(jq -r '.runs[].id' "$work/study.json"); do
  get "/runs/$run_id" >"$work/run.json"
  [ "$(jq -r .status "$work/run.json")" = succeeded ] || fail "run $run_id: $(cat "$work/run.json")"
  [ "$(jq .attempts "$work/run.json")" -eq 1 ] || fail "run $run_id started more than once"
  jobs=$(scontrol show job -o | grep -c " JobName=granular-$run_id " || true)
  [ "$jobs" -eq 1 ] || fail "run $run_id has $jobs Slurm jobs, not one"
  jq -e '.result.theta_c != null or .result.avalanched == false' "$work/run.json" >/dev/null ||
    fail "run $run_id has no result"
  point=$(jq -c --arg id "$run_id" '.runs[] | select(.id == $id) | .point' "$work/study.json")
  get "/runs/$run_id/texture" >"$work/slurm-$(echo "$point" | md5sum | cut -c1-12).json"
done
get "/studies/$id/summary" | jq -e '.points | length == 2' >/dev/null || fail "summary"

step "the same study on the worker pool gives the same texture documents"
kill "$pid"
wait "$pid" 2>/dev/null || true
start_server "$work/pool-data" --workers 2 --threads-per-run 1
pool_id=$(curl -sS --max-time 30 -X POST "$url/studies" -d "$study" | jq -r .id)
wait_study "$pool_id" 240
get "/studies/$pool_id" >"$work/pool-study.json"
for run_id in $(jq -r '.runs[].id' "$work/pool-study.json"); do
  point=$(jq -c --arg id "$run_id" '.runs[] | select(.id == $id) | .point' "$work/pool-study.json")
  get "/runs/$run_id/texture" >"$work/pool.json"
  cmp -s "$work/pool.json" "$work/slurm-$(echo "$point" | md5sum | cut -c1-12).json" ||
    fail "the texture of $point differs between the pool and Slurm"
done
kill "$pid"
wait "$pid" 2>/dev/null || true

step "cancel: the job is scancelled"
slurm_server
slow='{"grains":20,"width":4,"tilt_rate":0.000005,"theta_max":10,"series_every":1000}'
run_id=$(curl -sS --max-time 30 -X POST "$url/runs" -d "$slow" | jq -r .id)
wait_run "$run_id" running
job=$(scontrol show job -o | sed -n "s/^JobId=\([0-9]*\) JobName=granular-$run_id .*/\1/p")
[ -n "$job" ] || fail "no job for run $run_id"
curl -sS --max-time 30 -X POST "$url/runs/$run_id/cancel" | jq -e '.status == "cancelled"' \
  >/dev/null || fail "cancel"
[ "$(slurm_job_wait "$job" 30)" = CANCELLED ] || fail "job $job was not cancelled"
kill "$pid"
wait "$pid" 2>/dev/null || true

step "scontrol requeue: the job resumes from the run's checkpoint, with the same texture"
slurm_server --checkpoint-interval 1
long='{"grains":200,"width":10,"seed":7,"tilt_rate":0.0015}'
run_id=$(curl -sS --max-time 30 -X POST "$url/runs" -d "$long" | jq -r .id)
wait_run "$run_id" running
checkpoint="$work/slurm-data/runs/$run_id.checkpoint.h5"
deadline=$((SECONDS + 120))
until [ -f "$checkpoint" ]; do
  [ $SECONDS -lt $deadline ] || fail "run $run_id wrote no checkpoint within 120 s"
  sleep 0.1
done
job=$(scontrol show job -o | sed -n "s/^JobId=\([0-9]*\) JobName=granular-$run_id .*/\1/p")
scontrol requeue "$job" || fail "scontrol requeue $job"
# Slurm lets a requeued job start again only two minutes later (its BeginTime), the time its
# first run's credential stays revoked; bring it sooner, but in a later second than the
# revocation: started within the same second, slurmd refused it ("Job credential revoked") and
# the job failed with exit code 1, in one try of three.
slurm_job_wait_state "$job" PENDING 60 >/dev/null || fail "job $job was not requeued"
sleep 2
scontrol update JobId="$job" StartTime=now || fail "scontrol update $job StartTime=now"
deadline=$((SECONDS + 240))
until [ "$(get "/runs/$run_id" | jq -r .status)" = succeeded ]; do
  [ $SECONDS -lt $deadline ] || fail "run $run_id: $(get "/runs/$run_id")"
  sleep 0.2
done
get "/runs/$run_id" >"$work/requeued.json"
jq -e '.checkpoint.resumes >= 1 and .checkpoint.resumed_from_step > 0' "$work/requeued.json" \
  >/dev/null || fail "the requeued job did not resume: $(jq -c .checkpoint "$work/requeued.json")"
[ ! -e "$checkpoint" ] || fail "the checkpoint of run $run_id is still there"
echo "$long" >"$work/long.json"
"$granular_bin" run "$work/long.json" --out "$work/long.h5" --texture "$work/long-texture.json" \
  --bed-cache "$work/cli-beds" --threads 1 2>/dev/null || fail "granular run of the same run"
# The same bytes (the CLI's file ends with a newline, which $(...) drops like the answer's).
[ "$(get "/runs/$run_id/texture")" = "$(cat "$work/long-texture.json")" ] ||
  fail "the resumed job's texture differs from the uninterrupted run's"
echo "requeued at a checkpoint, resumed after tilt step $(jq .checkpoint.resumed_from_step \
  "$work/requeued.json"): the same texture document"
kill "$pid"
wait "$pid" 2>/dev/null || true

step "a partition Slurm refuses: the run fails with sbatch's reason"
slurm_server --slurm-partition no-such-partition
run_id=$(curl -sS --max-time 30 -X POST "$url/runs" -d "$run" | jq -r .id)
wait_run "$run_id" failed
get "/runs/$run_id" | jq -r .error | grep -qi "partition" || fail "the error names the partition"
echo "slurm executor: all passed"
