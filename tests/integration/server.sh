#!/usr/bin/env bash
# The real granular-server binary driven by curl, as a user's script would: start on a free
# port, queue runs, poll them, fetch every result, list, cancel, bad input, a kill -9 in the
# middle of a run (the restart finishes it), SIGTERM (exit 0 within seconds, the run queued
# again), and the token. Every loop is bounded; the trap kills what it started.
#   usage: tests/integration/server.sh path/to/granular-server
set -euo pipefail

server_bin=${1:?usage: server.sh path/to/granular-server}
# shellcheck source=tests/lib/server_harness.sh
source "$(dirname "$0")/../lib/server_harness.sh"
harness_init integration
trap harness_cleanup EXIT

# A tiny run (well under a second in a release build), one that takes a second or two, and
# one that does not finish before it is cancelled (2e6 tilt steps, no avalanche below 10 deg).
tiny='{"grains":150,"width":10,"tilt_rate":0.02,"time_step":0.02}'
short='{"grains":20,"width":4,"tilt_rate":0.00003,"theta_max":10,"series_every":100}'
slow='{"grains":20,"width":4,"tilt_rate":0.000005,"theta_max":10,"series_every":1000}'


# http METHOD PATH [curl args...]: the status code; the body is in $work/body, the headers
# in $work/headers.
http() {
  local method=$1 path=$2
  shift 2
  curl -sS --max-time 60 -X "$method" -o "$work/body" -D "$work/headers" -w '%{http_code}' \
    "$@" "$url$path"
}
expect_status() { # expected actual what
  [ "$2" = "$1" ] || fail "$3: status $2, expected $1; body: $(head -c 400 "$work/body")"
}
post_run() { # body -> id
  local status
  status=$(http POST /runs -H 'Content-Type: application/json' -d "$1" "${@:2}")
  expect_status 202 "$status" "POST /runs $1"
  jq -r .id "$work/body"
}
run_field() { # id jq-filter
  curl -sS --max-time 30 "$url/runs/$1" | jq -r "$2"
}
wait_status() { # id status seconds
  local deadline=$((SECONDS + $3)) now
  while [ $SECONDS -lt $deadline ]; do
    now=$(run_field "$1" .status)
    [ "$now" = "$2" ] && return 0
    case "$now" in succeeded | failed | cancelled)
      [ "$now" = "$2" ] || fail "run $1 is $now, expected $2: $(run_field "$1" .error)" ;;
    esac
    sleep 0.05
  done
  fail "run $1 not $2 within $3 s (it is $(run_field "$1" .status))"
}
stop_server() { # signal: waits at most 10 s, returns the exit code in $exit_code
  kill -"$1" "$pid"
  local deadline=$((SECONDS + 10))
  while kill -0 "$pid" 2>/dev/null; do
    [ $SECONDS -lt $deadline ] || fail "the server did not exit within 10 s of SIG$1"
    sleep 0.05
  done
  exit_code=0
  wait "$pid" || exit_code=$?
  pid=""
}

step "--help"
# Into a file: grep -q closing the pipe early would kill the writer of a long text (SIGPIPE).
"$server_bin" --help >"$work/help" || fail "--help exits non-zero"
grep -q -- '--queue-limit' "$work/help" || fail "--help does not list the flags"
if "$server_bin" --port nope >/dev/null 2>&1; then fail "a bad --port was accepted"; fi

step "start on a free port"
start_server "$work/data" --workers 1 --queue-limit 8
status=$(http GET /healthz)
expect_status 200 "$status" "GET /healthz"
[ "$(jq -r .status "$work/body")" = ok ] || fail "healthz: $(cat "$work/body")"

step "a run from queued to succeeded (as in the README: curl -d labels it a form)"
status=$(http POST /runs -d "$tiny")
expect_status 202 "$status" "POST /runs"
id=$(jq -r .id "$work/body")
grep -qi "^location: /runs/$id" "$work/headers" || fail "no Location header"
wait_status "$id" succeeded 300
run_field "$id" '.result.theta_c, .finished_at' | grep -q 'Z$' || fail "no finished_at"

step "texture, ETag and 304"
status=$(http GET "/runs/$id/texture")
expect_status 200 "$status" "GET texture"
[ "$(jq '.xi | length' "$work/body")" = 101 ] || fail "texture: xi has not 101 values"
jq -e 'has("p_xi") and has("fabric") and has("eta_polar") and has("force_pdf")' \
  "$work/body" >/dev/null || fail "texture keys"
etag=$(sed -n 's/^[Ee][Tt][Aa][Gg]: *\(.*\)\r$/\1/p' "$work/headers")
[ -n "$etag" ] || fail "no ETag"
status=$(http GET "/runs/$id/texture" -H "If-None-Match: $etag")
expect_status 304 "$status" "GET texture with If-None-Match"

step "series, network, data.h5"
status=$(http GET "/runs/$id/series?every=5")
expect_status 200 "$status" "GET series"
[ "$(jq .every "$work/body")" = 5 ] || fail "series every"
status=$(http GET "/runs/$id/network")
expect_status 200 "$status" "GET network"
[ "$(jq '.grains.x | length' "$work/body")" -gt 150 ] || fail "network grains"
# A browser accepts brotli: the server's own brotli (not httplib's slowest), said by Vary.
status=$(http GET "/runs/$id/network" -H 'Accept-Encoding: gzip, deflate, br')
grep -qi '^content-encoding: br' "$work/headers" || fail "network not brotli-compressed"
grep -qi '^vary: accept-encoding' "$work/headers" || fail "network without Vary"
[ "$(grep -ci '^content-encoding' "$work/headers")" = 1 ] || fail "network compressed twice"
status=$(http GET "/runs/$id/data.h5")
expect_status 200 "$status" "GET data.h5"
grep -qi '^content-type: application/x-hdf5' "$work/headers" || fail "data.h5 content type"
cp "$work/body" "$work/run.h5"
if command -v h5ls >/dev/null; then
  listing=$(h5ls -r "$work/run.h5")
  for path in /series/theta /series/mean_eta /series/kinetic_energy /series/contacts \
    /series/iterations /series/residual /texture; do
    grep -q "^$path " <<<"$listing" || fail "run file lacks $path"
  done
  grep -Eq '^/snapshots/[0-9]{6}/contact_force ' <<<"$listing" || fail "run file lacks snapshots"
else
  [ "$(head -c 4 "$work/run.h5" | od -An -c | tr -d ' ')" = '211HDF' ] || fail "not HDF5"
fi

step "data.xmf for ParaView, beside data.h5 under the name it gives"
status=$(http GET "/runs/$id/data.xmf")
expect_status 200 "$status" "GET data.xmf"
grep -qi '^content-type: application/xml' "$work/headers" || fail "data.xmf content type"
grep -qi "filename=\"$id.xmf\"" "$work/headers" || fail "data.xmf file name"
mkdir -p "$work/paraview"
cp "$work/body" "$work/paraview/$id.xmf"
cp "$work/run.h5" "$work/paraview/$id.h5"
# Debian's python3 (scripts/setup.sh installs its h5py), not one earlier on the PATH.
python=$(command -v /usr/bin/python3 || command -v python3)
xdmf_status=0
"$python" "$(dirname "$0")/xdmf_check.py" "$work/paraview/$id.xmf" || xdmf_status=$?
[ "$xdmf_status" -eq 0 ] || [ "$xdmf_status" -eq 77 ] || fail "data.xmf does not describe data.h5"

step "series and texture as CSV"
status=$(http GET "/runs/$id/series?every=5&format=csv")
expect_status 200 "$status" "GET series as CSV"
grep -qi '^content-type: text/csv' "$work/headers" || fail "series CSV content type"
head -1 "$work/body" | grep -q '^step,theta,mean_eta,kinetic_energy,' || fail "series CSV header"
rows=$(($(wc -l <"$work/body") - 1))
status=$(http GET "/runs/$id/series?every=5")
[ "$rows" -eq "$(jq '.step | length' "$work/body")" ] || fail "series CSV: $rows rows"
status=$(http GET "/runs/$id/texture?format=csv")
expect_status 200 "$status" "GET texture as CSV"
[ "$(wc -l <"$work/body")" -eq 102 ] || fail "texture CSV: not a header and 101 rows"
head -1 "$work/body" | grep -q '^xi,p_xi,mean_force,fabric_lambda1,' || fail "texture CSV header"
status=$(http GET "/runs/$id/texture?format=xml")
expect_status 422 "$status" "GET texture?format=xml"
[ "$(jq -r '.errors[0].field' "$work/body")" = format ] || fail "422 does not name format"

step "bring your own bed: a bad one is refused, a good one stored"
# Two free grains closer than their radii (0.2 D apart, radius 0.5): the overlap names both.
bad_bed='{"width":4,"grain_position":[[0.5,0],[1.5,0],[2.5,0],[3.5,0],[1,0.87],[1.2,0.87]],
  "grain_radius":[0.5,0.5,0.5,0.5,0.5,0.5],"grain_fixed":[1,1,1,1,0,0]}'
status=$(http POST /beds -H 'Content-Type: application/json' -d "$bad_bed")
expect_status 422 "$status" "POST /beds with overlapping grains"
[ "$(jq -r '.errors[0].field' "$work/body")" = grains ] || fail "422 does not name grains"
jq -r '.errors[0].message' "$work/body" | grep -q 'grains 4 and 5' || fail "422 names not both"
good_bed='{"width":4,"grain_position":[[0.5,0],[1.5,0],[2.5,0],[3.5,0],[1,0.87],[2,0.87]],
  "grain_radius":[0.5,0.5,0.5,0.5,0.5,0.5],"grain_fixed":[1,1,1,1,0,0]}'
status=$(http POST /beds -H 'Content-Type: application/json' -d "$good_bed")
expect_status 201 "$status" "POST /beds"
bed=$(jq -r .id "$work/body")
grep -qi "^location: /beds/$bed" "$work/headers" || fail "no Location header for the bed"
cp "$work/body" "$work/doc-bed.json"
curl -sS --max-time 30 "$url/beds/$bed/data.json" >"$work/doc-bed-document.json"

step "a study of 2 frictions x 2 seeds, its summary and table"
status=$(http POST /studies -d "{\"name\":\"mu\",\"base\":$tiny,\"vary\":{\"friction\":[0.3,0.5],\"seed\":[1,2]}}")
expect_status 202 "$status" "POST /studies"
study=$(jq -r .id "$work/body")
grep -qi "^location: /studies/$study" "$work/headers" || fail "no Location header for the study"
deadline=$((SECONDS + 120))
until [ "$(curl -sS --max-time 30 "$url/studies/$study" | jq -r .status)" = succeeded ]; do
  [ $SECONDS -lt $deadline ] || fail "the study did not succeed within 120 s"
  sleep 0.2
done
curl -sS --max-time 30 "$url/studies/$study" >"$work/doc-study.json"
curl -sS --max-time 30 "$url/studies/$study/summary" >"$work/doc-summary.json"
[ "$(jq '.points | length' "$work/doc-summary.json")" -eq 2 ] || fail "two points in the summary"
[ "$(jq '.points[0].stats.theta_c.n' "$work/doc-summary.json")" -eq 2 ] || fail "two seeds"
[ "$(curl -sS --max-time 30 "$url/studies/$study/runs.csv" | wc -l)" -eq 5 ] || fail "csv rows"
study_run=$(jq -r '.runs[0].id' "$work/doc-study.json")
expect_status 409 "$(http DELETE "/runs/$study_run")" "DELETE a run of a study"
expect_status 422 "$(http POST /studies -d '{"vary":{"friction":[0.3,9]}}')" "a bad axis"
jq -e '.errors[0].field == "vary.friction[1]"' "$work/body" >/dev/null || fail "the bad axis named"

step "the answers validate against api/openapi.yaml"
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
curl -sS --max-time 30 "$url/runs/$id" >"$work/doc-run.json"
curl -sS --max-time 30 "$url/runs/$id/texture" >"$work/doc-texture.json"
curl -sS --max-time 30 "$url/runs/$id/series?every=5" >"$work/doc-series.json"
curl -sS --max-time 30 "$url/runs/$id/network" >"$work/doc-network.json"
curl -sS --max-time 30 "$url/healthz" >"$work/doc-health.json"
curl -sS --max-time 30 -X POST "$url/runs" -d '{"grains":5}' >"$work/doc-problem.json"
/usr/bin/python3 "$here/openapi_check.py" "$here/../../api/openapi.yaml" \
  "Run=$work/doc-run.json" "Texture=$work/doc-texture.json" "Series=$work/doc-series.json" \
  "Network=$work/doc-network.json" "Health=$work/doc-health.json" \
  "Problem=$work/doc-problem.json" "Bed=$work/doc-bed.json" \
  "BedDocument=$work/doc-bed-document.json" "Study=$work/doc-study.json" \
  "StudySummary=$work/doc-summary.json" || fail "an answer does not match api/openapi.yaml"
expect_status 204 "$(http DELETE "/studies/$study")" "DELETE the study"
expect_status 404 "$(http GET "/runs/$study_run")" "the study's run is gone with it"

step "the static page"
status=$(http GET "/?run=$id")
expect_status 200 "$status" "GET /?run="
grep -q 'granular test page' "$work/body" || fail "the page is not index.html"
status=$(http GET /../../etc/passwd --path-as-is)
[ "$status" != 200 ] || fail "path traversal served a file"

step "bad input"
status=$(http POST /runs -H 'Content-Type: application/json' -d '{"grains":')
expect_status 400 "$status" "malformed JSON"
grep -qi '^content-type: application/problem+json' "$work/headers" || fail "problem type"
status=$(http POST /runs -H 'Content-Type: application/json' -d '{"grains":100,"colour":1}')
expect_status 422 "$status" "unknown field"
[ "$(jq -r '.errors[0].field' "$work/body")" = colour ] || fail "422 does not name colour"
status=$(http POST /runs -H 'Content-Type: application/json' -d '{"friction":-1}')
expect_status 422 "$status" "out of range"
[ "$(jq -r '.errors[0].field' "$work/body")" = friction ] || fail "422 does not name friction"
head -c 100000 /dev/zero | tr '\0' ' ' >"$work/big.json"
status=$(http POST /runs -H 'Content-Type: application/json' --data-binary "@$work/big.json")
expect_status 413 "$status" "oversized body"
status=$(http POST /runs -H 'Content-Type: application/json' -H 'Transfer-Encoding: chunked' \
  -d '{}')
expect_status 411 "$status" "chunked body"
status=$(http GET /runs/ffffffffffffffff)
expect_status 404 "$status" "unknown id"
status=$(http POST /healthz)
expect_status 405 "$status" "wrong method"
status=$(http GET '/runs?limit=1000')
expect_status 422 "$status" "bad limit"

step "list: pagination and status filter (and the same run twice gives the same texture)"
second=$(post_run "$tiny")
wait_status "$second" succeeded 300
curl -sS --max-time 30 "$url/runs/$id/texture" >"$work/texture-first.json"
curl -sS --max-time 30 "$url/runs/$second/texture" >"$work/texture-second.json"
cmp -s "$work/texture-first.json" "$work/texture-second.json" ||
  fail "two runs of the same parameters and seed gave different textures"
status=$(http GET '/runs?limit=1')
expect_status 200 "$status" "GET /runs?limit=1"
[ "$(jq -r '.runs[0].id' "$work/body")" = "$second" ] || fail "not newest first"
token=$(jq -r .next_page_token "$work/body")
[ "$token" != null ] || fail "no next_page_token"
status=$(http GET "/runs?limit=1&page_token=$token")
[ "$(jq -r '.runs[0].id' "$work/body")" = "$id" ] || fail "page 2 is not the first run"
[ "$(jq -r .next_page_token "$work/body")" = null ] || fail "a third page"
status=$(http GET '/runs?status=succeeded')
[ "$(jq '.runs | length' "$work/body")" = 2 ] || fail "status filter"
status=$(http GET '/runs?status=queued')
[ "$(jq '.runs | length' "$work/body")" = 0 ] || fail "status filter (queued)"

step "cancel a running run; delete"
cancel_me=$(post_run "$slow")
wait_status "$cancel_me" running 120
status=$(http POST "/runs/$cancel_me/cancel")
expect_status 200 "$status" "cancel"
[ "$(jq -r .status "$work/body")" = cancelled ] || fail "cancel did not cancel"
status=$(http POST "/runs/$cancel_me/cancel")
expect_status 409 "$status" "cancel twice"
status=$(http DELETE "/runs/$cancel_me")
expect_status 204 "$status" "delete the cancelled run"
status=$(http DELETE "/runs/$second")
expect_status 204 "$status" "delete a succeeded run"
[ ! -e "$work/data/runs/$second.h5" ] || fail "delete left the run file"

step "kill -9 during a run; the restart finishes it, and a retry with its key finds it"
crashed=$(post_run "$short" -H 'Idempotency-Key: integration-crash-1')
wait_status "$crashed" running 120
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
pid=""
start_server "$work/data" --workers 1
[ "$(post_run "$short" -H 'Idempotency-Key: integration-crash-1')" = "$crashed" ] ||
  fail "a retry with the key made another run"
grep -qi '^idempotent-replayed: true' "$work/headers" || fail "the retry is not marked replayed"
expect_status 422 "$(http POST /runs -H 'Idempotency-Key: integration-crash-1' -d "$tiny")" \
  "the key with another body"
wait_status "$crashed" succeeded 300
[ "$(run_field "$crashed" .attempts)" -ge 2 ] || fail "the run was not restarted"

step "SIGTERM: exit 0 within seconds, the run queued again"
interrupted=$(post_run "$slow")
wait_status "$interrupted" running 120
stop_server TERM
[ "$exit_code" = 0 ] || fail "SIGTERM exit code $exit_code"

step "token (from GRANULAR_TOKEN); the interrupted run runs again"
GRANULAR_TOKEN=integration-secret start_server "$work/data" --workers 1
[ "$(run_field "$interrupted" .status)" != cancelled ] || fail "SIGTERM cancelled the run"
# Queued again by the SIGTERM, it starts again: a second attempt.
wait_status "$interrupted" running 120
[ "$(run_field "$interrupted" .attempts)" -ge 2 ] || fail "the interrupted run did not run again"
status=$(http POST /runs -H 'Content-Type: application/json' -d "$tiny")
expect_status 401 "$status" "POST without the token"
status=$(http POST "/runs/$interrupted/cancel" -H 'Authorization: Bearer wrong')
expect_status 401 "$status" "cancel with a wrong token"
# Writes are denied by default: every route of the OpenAPI document that is not a read answers
# 401 without the token (a placeholder id in the path; the guard answers before the handler).
writes=$(/usr/bin/python3 -c 'import sys, yaml
for path, operations in yaml.safe_load(open(sys.argv[1]))["paths"].items():
    for method in operations:
        if method in ("post", "put", "patch", "delete"):
            print(method.upper(), path.replace("{id}", "0123456789abcdef"))' "$here/../../api/openapi.yaml")
[ "$(wc -l <<<"$writes")" -ge 7 ] || fail "the OpenAPI document lists too few write routes: $writes"
while read -r method path; do
  status=$(http "$method" "$path" -H 'Content-Type: application/json' -d '{}')
  expect_status 401 "$status" "$method $path without the token"
done <<<"$writes"
status=$(http POST "/runs/$interrupted/cancel" -H 'Authorization: Bearer integration-secret')
expect_status 200 "$status" "cancel with the token"
if grep -q integration-secret "$work/server.log"; then fail "the token is in the log"; fi
stop_server INT
[ "$exit_code" = 0 ] || fail "SIGINT exit code $exit_code"

echo "integration: all passed"
