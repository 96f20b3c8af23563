#!/usr/bin/env bash
# docker/Dockerfile built and run with podman as a user would run the image: the image builds
# from a Debian bookworm base, its server answers /healthz and its HEALTHCHECK, runs a small
# experiment to the end, serves its texture, runs as a non-root user and keeps its run files
# in the /data volume, where a second container finds them after a graceful stop and
# resumes the run that the stop interrupted. Then docker/compose.yaml is brought up with
# podman-compose on the same image, and a real Prometheus (Debian's, beside it on the host)
# scrapes its /metrics: a PromQL query sees the run counter move after a POST.
#   usage: scripts/container-test.sh        (ctest: container.image, label container)
# Exit 77 (skipped) when containers cannot run here; 1 on any failure. Stages and their wall
# times: base (find or make the base image), build (podman build), run (the checks), compose
# (podman-compose and Prometheus).
#   GRANULAR_CONTAINER_BASE=IMAGE   build from IMAGE instead of the bookworm base found or
#                                   made (the probe still runs on that one)
# The images are left in podman's storage, so a second run reuses the base and the layers;
# the containers and the volume are removed on exit.
set -euo pipefail
cd "$(dirname "$0")/.."

image=localhost/granular-texture:test
local_base=localhost/debian:bookworm
# The small run of tests/integration/server.sh: under a second of computation.
run_params='{"grains":150,"width":10,"tilt_rate":0.02,"time_step":0.02}'
# ... and its run that lasts minutes, stopped in its tilt.
slow_params='{"grains":20,"width":4,"tilt_rate":0.000005,"theta_max":10,"series_every":1000}'

tag="granular-test-$$-$RANDOM"
container="$tag"
container2="$tag-again"
volume="$tag-data"
work=$(mktemp -d "${TMPDIR:-/tmp}/granular-container.XXXXXX")
rootfs=""
runtime_args=()
created_volume=0
declare -A stage_seconds=()
stage_order=()
stage_start=0

begin() { # stage name
  stage_start=$SECONDS
  stage_order+=("$1")
  echo "== $1"
}
end() { stage_seconds[${stage_order[-1]}]=$((SECONDS - stage_start)); }

cleanup() {
  local status=$?
  # A stage cut short by a failure still gets its time.
  if [ ${#stage_order[@]} -gt 0 ] && [ -z "${stage_seconds[${stage_order[-1]}]:-}" ]; then
    end
  fi
  for c in "$container" "$container2"; do
    podman rm -f -t 2 "$c" >/dev/null 2>&1 || true
  done
  if [ -n "${prometheus_pid:-}" ]; then kill "$prometheus_pid" 2>/dev/null || true; fi
  if [ -f "$work/override.yaml" ]; then
    podman-compose -p "$tag" -f docker/compose.yaml -f "$work/override.yaml" down -v \
      >/dev/null 2>&1 || true
  fi
  [ "$created_volume" = 0 ] || podman volume rm -f "$volume" >/dev/null 2>&1 || true
  if [ -n "$rootfs" ]; then
    # debootstrap mounts proc and sys in its target; never delete through a mount left behind.
    for m in proc sys dev/pts; do
      if mountpoint -q "$rootfs/$m" 2>/dev/null; then umount -l "$rootfs/$m" || true; fi
    done
    rm -rf --one-file-system "$rootfs"
  fi
  rm -rf "$work"
  if [ ${#stage_order[@]} -gt 0 ]; then
    echo "== wall time per stage"
    for s in "${stage_order[@]}"; do printf '  %-6s %4d s\n' "$s" "${stage_seconds[$s]}"; done
  fi
  exit "$status"
}
trap cleanup EXIT

skip() {
  echo "SKIP: $*" >&2
  exit 77
}
fail() {
  echo "FAIL: $*" >&2
  if [ -s "$work/podman.err" ]; then
    echo "--- podman's messages" >&2
    tail -20 "$work/podman.err" >&2
  fi
  for c in "$container" "$container2"; do
    if podman container exists "$c" 2>/dev/null; then
      echo "--- podman logs $c (last 40 lines)" >&2
      podman logs --tail 40 "$c" >&2 2>&1 || true
    fi
  done
  exit 1
}

# ---------------------------------------------------------------------------------------
begin base
command -v podman >/dev/null || skip "podman is not installed (scripts/setup.sh installs it)"
podman info >/dev/null 2>"$work/info.err" ||
  skip "podman info fails here: $(tail -1 "$work/info.err")"

# A bookworm image already here (an earlier run's, or Docker Hub's), else one made now: where
# no image registry is reachable, debootstrap makes the same bookworm from Debian's archive.
probe_base=""
for candidate in "$local_base" docker.io/library/debian:bookworm; do
  if podman image exists "$candidate"; then
    probe_base=$candidate
    break
  fi
done
if [ -z "$probe_base" ]; then
  command -v debootstrap >/dev/null ||
    skip "no debian:bookworm image and no debootstrap to make one (scripts/setup.sh installs it)"
  [ "$(id -u)" -eq 0 ] || skip "no debian:bookworm image, and debootstrap needs root to make one"
  echo "no debian:bookworm image: making $local_base with debootstrap"
  rootfs=$(mktemp -d "${TMPDIR:-/tmp}/granular-rootfs.XXXXXX")
  debootstrap --variant=minbase bookworm "$rootfs" http://deb.debian.org/debian \
    >"$work/debootstrap.log" 2>&1 ||
    {
      tail -20 "$work/debootstrap.log" >&2
      fail "debootstrap of bookworm failed (is http://deb.debian.org reachable?)"
    }
  # The sources of Docker Hub's debian:bookworm (updates and security too, not just the
  # release), no package lists, and nothing of this machine (debootstrap copies its
  # hostname and resolver; a container gets its own).
  rm -f "$rootfs/etc/apt/sources.list" "$rootfs/etc/hostname" "$rootfs/etc/resolv.conf"
  cat >"$rootfs/etc/apt/sources.list.d/debian.sources" <<'EOF'
Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://deb.debian.org/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/archives/*.deb
  tar -C "$rootfs" -c . | podman import --change 'CMD ["bash"]' - "$local_base" >/dev/null ||
    fail "podman import of the debootstrap tree failed"
  rm -rf --one-file-system "$rootfs"
  rootfs=""
  probe_base=$local_base
fi
echo "base image: $probe_base"

# Can a container run here at all, and how? podman's defaults first (runc, then podman's
# default runtime), then with resource limits no higher than this shell's: podman asks for
# 1048576 open files and 4194304 processes, which a root without CAP_SYS_RESOURCE (a sandbox,
# some CI) cannot set, and both runc and crun then fail on setrlimit at the container's start.
# The server needs far fewer (a few dozen threads, a file per connection).
nofile=$(ulimit -Hn)
[ "$nofile" = unlimited ] || [ "$nofile" -le 65536 ] || nofile=65536
bounded=(--ulimit "nofile=$nofile:$nofile" --ulimit nproc=4096:4096)
runtime_args=()
run_args=()
found=0
: >"$work/probe.err"
for limits in default bounded; do
  for runtime in runc default; do
    r=()
    [ "$runtime" = default ] || r=(--runtime "$runtime")
    l=()
    [ "$limits" = default ] || l=("${bounded[@]}")
    if podman "${r[@]}" run --rm --network host "${l[@]}" "$probe_base" true \
      >/dev/null 2>>"$work/probe.err"; then
      runtime_args=("${r[@]}")
      run_args=("${l[@]}")
      found=1
      break 2
    fi
  done
done
[ "$found" = 1 ] || skip "containers cannot run here:" \
  "podman run $probe_base true failed: $(tail -1 "$work/probe.err")"
echo "runtime: ${runtime_args[*]:-the default of podman};" \
  "limits: ${run_args[*]:-the defaults of podman}"
end

# ---------------------------------------------------------------------------------------
begin build
base=${GRANULAR_CONTAINER_BASE:-$probe_base}
# chroot isolation: the RUN steps start no OCI runtime, so the build does not depend on one
# starting containers here (see the probe above). --format docker: the OCI image format has
# no HEALTHCHECK, and podman would drop it.
podman build --isolation=chroot --format docker --build-arg BASE="$base" \
  -f docker/Dockerfile -t "$image" . || fail "podman build of docker/Dockerfile from $base failed"
podman image inspect -f '{{.Config.Healthcheck}}' "$image" | grep -q healthz ||
  fail "the image has no HEALTHCHECK on /healthz"
end

# ---------------------------------------------------------------------------------------
begin run
# The host's network, on a free port: no port mapping through a container network, whose
# bridge and firewall rules a sandbox or CI may not allow, and the HEALTHCHECK is seen to
# follow GRANULAR_PORT. The server listens on loopback only: nothing is exposed beyond this
# machine.
port=""
for _ in $(seq 1 50); do
  candidate=$((20000 + RANDOM % 20000))
  if ! (exec 3<>"/dev/tcp/127.0.0.1/$candidate") 2>/dev/null; then
    port=$candidate
    break
  fi
done
[ -n "$port" ] || fail "no free port found"
url="http://127.0.0.1:$port"

podman volume create "$volume" >/dev/null
created_volume=1
start_container() { # name
  # podman's stderr aside: without systemd it logs an error for the health check timer it
  # cannot create (the check is run below by hand); shown if anything fails.
  podman "${runtime_args[@]}" run -d --name "$1" --network host "${run_args[@]}" \
    -e GRANULAR_HOST=127.0.0.1 -e GRANULAR_PORT="$port" -v "$volume:/data" "$image" \
    >/dev/null 2>>"$work/podman.err" || fail "podman run of $image failed"
  local deadline=$((SECONDS + 60))
  until curl -fsS --max-time 2 -o "$work/health.json" "$url/healthz" 2>/dev/null; do
    [ "$(podman container inspect -f '{{.State.Running}}' "$1")" = true ] ||
      fail "the container $1 exited before answering /healthz"
    [ $SECONDS -lt $deadline ] || fail "no answer on $url/healthz within 60 s"
    sleep 0.2
  done
  [ "$(jq -r .status "$work/health.json")" = ok ] || fail "healthz: $(cat "$work/health.json")"
}

start_container "$container"
echo "server answers on $url/healthz"

# The image's own HEALTHCHECK, run now rather than at its first 30 s interval.
podman healthcheck run "$container" >"$work/hc.out" 2>&1 ||
  fail "podman healthcheck run: $(cat "$work/hc.out")"
health=$(podman container inspect -f '{{.State.Health.Status}}' "$container" 2>/dev/null ||
  podman container inspect -f '{{.State.Healthcheck.Status}}' "$container")
[ "$health" = healthy ] || fail "health status '$health', expected healthy"
echo "HEALTHCHECK: $health"

uid=$(podman exec "$container" id -u)
[ "$uid" != 0 ] || fail "podman exec runs as root in the image"
server_uid=$(podman exec "$container" awk '/^Uid:/ {print $2}' /proc/1/status)
[ "$server_uid" != 0 ] || fail "the server (pid 1) runs as root"
echo "user: exec uid $uid, server uid $server_uid"

key=$(cat /proc/sys/kernel/random/uuid)
status=$(curl -sS --max-time 30 -o "$work/post.json" -w '%{http_code}' -X POST \
  -H 'Content-Type: application/json' -H "Idempotency-Key: $key" -d "$run_params" "$url/runs")
[ "$status" = 202 ] || fail "POST /runs: $status $(head -c 400 "$work/post.json")"
id=$(jq -r .id "$work/post.json")
echo "run $id posted: $run_params"

deadline=$((SECONDS + 300))
last_print=-10
while :; do
  curl -fsS --max-time 30 -o "$work/run.json" "$url/runs/$id" || fail "GET /runs/$id failed"
  now=$(jq -r .status "$work/run.json")
  case "$now" in
    succeeded) break ;;
    failed | cancelled) fail "run $id is $now: $(jq -r .error "$work/run.json")" ;;
  esac
  if [ $((SECONDS - last_print)) -ge 2 ]; then
    echo "  $(jq -c '{status, progress}' "$work/run.json")"
    last_print=$SECONDS
  fi
  [ $SECONDS -lt $deadline ] || fail "run $id still $now after 300 s"
  sleep 0.2
done
echo "run $id succeeded"

status=$(curl -sS --max-time 30 -o "$work/texture.json" -w '%{http_code}' "$url/runs/$id/texture")
[ "$status" = 200 ] || fail "GET /runs/$id/texture: $status $(head -c 400 "$work/texture.json")"
jq -e '.theta_c | type == "number"' "$work/texture.json" >/dev/null ||
  fail "the texture has no numeric theta_c: $(head -c 400 "$work/texture.json")"
theta_c=$(jq .theta_c "$work/texture.json")
[ "$(jq .result.theta_c "$work/run.json")" = "$theta_c" ] ||
  fail "the texture's theta_c $theta_c is not the run's $(jq .result.theta_c "$work/run.json")"
echo "texture: theta_c $theta_c"

# A run still tilting when the container is stopped (2e6 steps, no avalanche below 10
# degrees: minutes), to be resumed by the next container.
status=$(curl -sS --max-time 30 -o "$work/post2.json" -w '%{http_code}' -X POST \
  -H 'Content-Type: application/json' -d "$slow_params" "$url/runs")
[ "$status" = 202 ] || fail "POST /runs (slow): $status $(head -c 400 "$work/post2.json")"
slow_id=$(jq -r .id "$work/post2.json")
deadline=$((SECONDS + 60))
until [ "$(curl -fsS --max-time 30 "$url/runs/$slow_id" | jq -r .progress.phase)" = tilt ]; do
  [ $SECONDS -lt $deadline ] || fail "run $slow_id not tilting within 60 s"
  sleep 0.2
done

# SIGTERM (the image's STOPSIGNAL): the server checkpoints the tilting run, queues it again
# and exits 0 of itself, well within podman's 10 s.
podman stop -t 10 "$container" >/dev/null 2>>"$work/podman.err"
code=$(podman container inspect -f '{{.State.ExitCode}}' "$container")
[ "$code" = 0 ] || fail "the server exited $code on podman stop, expected 0"
echo "podman stop: exit code 0, run $slow_id interrupted in its tilt"

# The run file is in the volume, on the host's side of it...
mountpoint=$(podman volume inspect -f '{{.Mountpoint}}' "$volume")
run_file="$mountpoint/runs/$id.h5"
[ -s "$run_file" ] || fail "no runs/$id.h5 in the volume $volume"
[ "$(head -c 4 "$run_file" | od -An -c | tr -d ' ')" = '211HDF' ] ||
  fail "runs/$id.h5 in the volume is not an HDF5 file"
echo "volume: runs/$id.h5, $(stat -c %s "$run_file") bytes"
# ... and a new container on the same volume serves the run again.
start_container "$container2"
[ "$(curl -fsS --max-time 30 "$url/runs/$id" | jq -r .status)" = succeeded ] ||
  fail "a new container on the volume does not find run $id succeeded"
status=$(curl -sS --max-time 30 -o "$work/texture2.json" -w '%{http_code}' "$url/runs/$id/texture")
[ "$status" = 200 ] || fail "the new container's GET /runs/$id/texture: $status"
[ "$(jq .theta_c "$work/texture2.json")" = "$theta_c" ] ||
  fail "the new container's texture of run $id has another theta_c"
echo "a second container on the volume serves run $id"
deadline=$((SECONDS + 60))
until [ "$(curl -fsS --max-time 30 "$url/runs/$slow_id" | jq '.checkpoint.resumes // 0')" -ge 1 ]
do
  [ $SECONDS -lt $deadline ] || fail "run $slow_id not resumed from its checkpoint within 60 s:" \
    "$(curl -sS "$url/runs/$slow_id")"
  sleep 0.2
done
echo "... and resumes run $slow_id from its checkpoint"
end

# ---------------------------------------------------------------------------------------
begin compose
command -v podman-compose >/dev/null || fail "podman-compose is not installed (scripts/setup.sh)"
command -v prometheus >/dev/null || fail "prometheus is not installed (scripts/setup.sh)"
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
compose_port=$(free_port)
# The compose file as a user has it, with this machine's runtime and limits (the probe's) and
# the image just built: podman-compose 1.0.3 merges the second file over the first.
{
  echo "services:"
  echo "  granular:"
  echo "    image: $image"
  if [ ${#run_args[@]} -gt 0 ]; then
    echo "    ulimits:"
    echo "      nofile: {soft: $nofile, hard: $nofile}"
    echo "      nproc: {soft: 4096, hard: 4096}"
  fi
} >"$work/override.yaml"
compose_run=()
[ ${#runtime_args[@]} -eq 0 ] || compose_run=(--podman-run-args "${runtime_args[*]}")
GRANULAR_HOST_PORT=$compose_port podman-compose "${compose_run[@]}" -p "$tag" \
  -f docker/compose.yaml -f "$work/override.yaml" up -d --no-build >"$work/compose.log" 2>&1 ||
  fail "podman-compose up failed: $(tail -3 "$work/compose.log")"
compose_url="http://127.0.0.1:$compose_port"
deadline=$((SECONDS + 60))
until curl -fsS --max-time 2 "$compose_url/healthz" >/dev/null 2>&1; do
  [ $SECONDS -lt $deadline ] || fail "the compose service does not answer on $compose_url"
  sleep 0.2
done
echo "podman-compose: docker/compose.yaml up, serving on $compose_url"

prometheus_port=$(free_port)
cat >"$work/prometheus.yml" <<YAML
global: {scrape_interval: 1s, evaluation_interval: 1s}
scrape_configs:
  - job_name: granular-compose
    static_configs: [{targets: ["127.0.0.1:$compose_port"]}]
YAML
prometheus --config.file="$work/prometheus.yml" --storage.tsdb.path="$work/tsdb" \
  --web.listen-address="127.0.0.1:$prometheus_port" >"$work/prometheus.log" 2>&1 &
prometheus_pid=$!
promql() { # query -> the first result's value, or nothing
  curl -fsS --max-time 5 "http://127.0.0.1:$prometheus_port/api/v1/query" \
    --data-urlencode "query=$1" 2>/dev/null | jq -r '.data.result[0].value[1] // empty'
}
wait_promql() { # query expected-value what
  local deadline=$((SECONDS + 60))
  until [ "$(promql "$1")" = "$2" ]; do
    [ $SECONDS -lt $deadline ] || fail "$3: PromQL $1 gave '$(promql "$1")', expected $2"
    sleep 0.5
  done
}
posts='sum(granular_http_requests_total{route="/runs",method="POST"}) or vector(0)'
wait_promql 'up{job="granular-compose"}' 1 "Prometheus scrapes the compose service"
wait_promql "$posts" 0 "no POST yet"
compose_id=$(curl -fsS --max-time 30 -X POST -H 'Content-Type: application/json' \
  -d "$run_params" "$compose_url/runs" | jq -r .id)
[ -n "$compose_id" ] || fail "POST /runs to the compose service"
wait_promql "$posts" 1 "the POST counted"
wait_promql 'granular_runs_finished_total{status="succeeded"}' 1 "the run finished"
echo "Prometheus: POST /runs counted and run $compose_id finished, seen through PromQL"
end

echo "PASS: $image"
