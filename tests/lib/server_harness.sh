# What the shell tests that drive a real granular-server share (tests/integration/server.sh,
# tests/slurm/executor_test.sh, tests/examples/python_examples.sh): a scratch folder with a
# stand-in page, failing with the server's log, and the server started on a free port.
#   server_bin=...; source tests/lib/server_harness.sh; harness_init NAME; trap harness_cleanup EXIT
# A test with more to undo calls harness_cleanup from its own trap.

pid=""  # the server's, while one runs
url=""  # http://HOST:PORT, once it listens

# A scratch folder $work (granular-NAME.XXXXXX) with $work/web/index.html, and the server's
# log $work/server.log (appended to by every start).
harness_init() { # NAME
  work=$(mktemp -d "${TMPDIR:-/tmp}/granular-$1.XXXXXX")
  mkdir -p "$work/web"
  echo '<!doctype html><title>granular test page</title>' >"$work/web/index.html"
  : >"$work/server.log"
}

harness_stop_server() {
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then kill -9 "$pid" 2>/dev/null || true; fi
}

harness_cleanup() {
  harness_stop_server
  rm -rf "$work"
}

fail() {
  echo "FAIL: $*" >&2
  echo "--- server log (last 40 lines)" >&2
  tail -40 "$work/server.log" >&2 2>/dev/null || true
  exit 1
}

step() { echo "== $*"; }

# Starts $server_bin on a free port with the data folder DATA and the stand-in page, and waits
# for its one line "listening on URL" (SPEC section 6); sets pid and url. Variables given
# before the call (GRANULAR_TOKEN=... start_server ...) reach the server's environment.
start_server() { # DATA [flags...]
  local data=$1
  shift
  : >"$work/out.txt"
  "$server_bin" --port 0 --data "$data" --web "$work/web" "$@" \
    >"$work/out.txt" 2>>"$work/server.log" &
  pid=$!
  for _ in $(seq 1 300); do
    grep -q '^listening on http://' "$work/out.txt" && break
    kill -0 "$pid" 2>/dev/null || fail "the server exited at start-up"
    sleep 0.1
  done
  url=$(sed -n 's/^listening on //p' "$work/out.txt")
  [ -n "$url" ] || fail "no 'listening on' line within 30 s"
  [ "$(wc -l <"$work/out.txt")" -eq 1 ] || fail "more than one line on stdout"
}
